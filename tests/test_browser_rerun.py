"""A recording opened in the Rerun web viewer (headless Chromium) shows the disc and a pad."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from stickslip.app import geometry as geo
from tests.browser import (
    browser_page,
    colour_fraction,
    free_port,
    require_browser,
    save_screenshot,
    wait_port,
)

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_recording_in_the_rerun_web_viewer(tmp_path: Path) -> None:
    require_browser()
    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    rec = tmp_path / "web.rrd"
    run = subprocess.run(
        [str(BIN / "stickslip"), "run", "--v", "1", "--t-end", "20", "--out", str(rec)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    web, grpc = free_port(), free_port()
    server = subprocess.Popen(
        [
            str(BIN / "rerun"),
            "--serve-web",
            "--bind",
            "127.0.0.1",
            "--web-viewer-port",
            str(web),
            "--port",
            str(grpc),
            str(rec),
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        wait_port(web)
        url = f"http://127.0.0.1:{web}?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy"
        with browser_page() as page:
            page.goto(url)
            deadline = time.time() + 180
            disc = pad = 0.0
            # software WebGL: the viewer takes 12-25 s, and more than 60 s on a loaded machine (a
            # clean-clone CI beside other browser tests: "90 s latency", only t = 0 drawn at 60 s)
            while time.time() < deadline:
                time.sleep(5)
                path, rgb = save_screenshot(page, "rerun_web_viewer")
                disc = colour_fraction(rgb, geo.DISC_RGB, tol=25)
                pad = max(colour_fraction(rgb, c, tol=25) for c in (geo.SLIP_RGB, geo.STICK_RGB))
                if disc > 0.005 and pad > 0.0005:
                    break
        assert disc > 0.005, f"no disc in {path}"
        assert pad > 0.0005, f"no pad in {path}"
    finally:
        os.killpg(server.pid, signal.SIGTERM)  # the rerun shim may leave the binary running
        server.wait(timeout=30)
