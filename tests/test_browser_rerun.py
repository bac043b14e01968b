"""A recording opened in the real Rerun web viewer (headless Chromium): the brake at the contact,
both unit tabs, and the viewer on the physical-time timeline."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from tests.browser import (
    ARTIFACTS,
    browser_page,
    colour_masks,
    free_port,
    require_browser,
    save_screenshot,
    wait_port,
)

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[1]
VIEWPORT = (1600, 1000)
#: The blueprint's layout on that viewport (app/recording/layout.py: 3:2 columns, 3:2 rows under the
#: tab bar, the time panel below): the 3-D view's drawing area, whose centre is the camera's target,
#: the contact. Measured on the screenshots; a window of a fifth of the view around it is "at the contact".
VIEW_3D = (0, 85, 960, 530)
#: The physical tab's button in the tab bar (after the paper tab's name, which gives the time factor).
PHYSICAL_TAB = (600, 50)


#: A tick label of the time panel as Tesseract reads it: '+0s', '+10 ms', '+1m' (not the cursor's
#: '+0.013 848 087s').
TICK = re.compile(r"\+\d+ ?(?:ms|s|m)\b")


def time_axis_text(rgb: np.ndarray) -> str | None:
    """The time panel's tick labels as drawn, read back by Tesseract OCR (None where it is not
    installed: .ci/run installs Debian's tesseract-ocr; '' where no strip reads as ticks). The
    viewer sizes its time panel differently from run to run (its tick row was at 0.885 of the
    height in one CI run and 0.79 in the next), so strips right of the tree, grey-scaled and
    enlarged 3x, are read from the bottom up: the first that holds a tick (`TICK`) is the time
    panel's, below every plot (the plots' own time axes, higher up, read '+0s +10 ms' too). One
    run read '+0s +10 ms' and the cursor's '+0.013 848 087s' (a dimensionless-as-seconds axis
    read '+1m 40s')."""
    if shutil.which("tesseract") is None:
        warnings.warn("tesseract is not installed: the time axis's tick text was not read", stacklevel=2)
        return None
    from PIL import Image

    h, w = rgb.shape[:2]
    png = ARTIFACTS / "rerun-time-axis.png"
    for top in np.arange(0.90, 0.59, -0.03):
        rows = rgb[int(top * h) : int((top + 0.07) * h), int(0.1 * w) :]
        strip = Image.fromarray(rows).convert("L")
        strip = strip.resize((strip.width * 3, strip.height * 3), Image.LANCZOS)
        strip.save(png)
        out = subprocess.run(
            ["tesseract", str(png), "-", "--psm", "6"], capture_output=True, text=True, timeout=60
        )
        text = " ".join(out.stdout.split())
        if TICK.search(text):
            return text
    return ""


def _strings(buf: bytes) -> Iterator[str]:
    """Every UTF-8 string field of a protobuf message (its wire format, no schema), depth first."""
    i = 0

    def varint() -> int:
        nonlocal i
        shift = value = 0
        while True:
            byte = buf[i]
            i += 1
            value |= (byte & 0x7F) << shift
            shift += 7
            if not byte & 0x80:
                return value

    out: list[str] = []
    try:
        while i < len(buf):
            key = varint()
            wire = key & 7
            if wire == 0:
                varint()
            elif wire in (1, 5):
                i += 8 if wire == 1 else 4
            elif wire == 2:
                n = varint()
                sub, i = buf[i : i + n], i + n
                inner = list(_strings(sub)) if sub else []
                if inner:
                    out += inner
                else:
                    try:
                        out.append(sub.decode())
                    except UnicodeDecodeError:
                        pass
            else:
                return iter(())
    except IndexError:
        return iter(())
    return iter(out)


def _pads_at_contact(rgb: np.ndarray) -> float:
    """The share of the window around the 3-D view's centre (the contact) in the pads' colours."""
    x0, y0, x1, y1 = VIEW_3D
    cx, cy, hw, hh = (x0 + x1) // 2, (y0 + y1) // 2, (x1 - x0) // 5, (y1 - y0) // 5
    m = colour_masks(rgb[cy - hh : cy + hh, cx - hw : cx + hw])
    return float((m["stick"] | m["slip"]).mean())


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
        with browser_page(*VIEWPORT) as page:
            page.goto(url)
            # software WebGL: the viewer takes 12-25 s, and more than 60 s on a loaded machine (a
            # clean-clone CI beside other browser tests: "90 s latency", only t = 0 drawn at 60 s)
            deadline, pads = time.time() + 240, 0.0
            while time.time() < deadline:
                time.sleep(5)
                path, rgb = save_screenshot(page, "rerun_web_viewer")
                pads = _pads_at_contact(rgb)
                if pads > 0.05:
                    break
            assert pads > 0.05, f"the pads' colours are not at the contact (3-D view's centre): {path}"
            time.sleep(20)  # let the last data arrive before the picture for the docs
            _, paper = save_screenshot(page, "rerun-paper-units")
            # what the viewer itself says it shows (the Viewer Control API's state): the timeline
            # in physical seconds is the active one, and there is no dimensionless-as-seconds one
            state = bytes(page.evaluate("Array.from(window._handle.viewer_state())"))
            strings = set(_strings(state))
            assert "time" in strings, sorted(strings)[:40]
            assert "t" not in strings
            ticks = time_axis_text(paper)  # the ticks as drawn (egui paints them into the canvas)
            if ticks is not None:
                assert re.search(r"\+\d+ ms", ticks), f"no '+N ms' tick on the time axis: {ticks!r}"
                assert not re.search(r"\d+m \d+s|\+\d+m\b", ticks), f"minutes on the time axis: {ticks!r}"
            page.mouse.click(*PHYSICAL_TAB)
            deadline, bars = time.time() + 120, 0.0
            while time.time() < deadline:
                time.sleep(5)
                path, rgb = save_screenshot(page, "rerun-physical-units")
                x0, _, x1, y1 = VIEW_3D  # the physical tab's spectrum (kHz) sits under the 3-D view
                bars = float(colour_masks(rgb[y1 + 40 : y1 + 300, x0:x1])["slip"].mean())
                # the right column: other panels (X in mm, W in µm, mu) than the paper tab's
                changed = float(np.abs(rgb[:, x1:].astype(int) - paper[:, x1:].astype(int)).mean())
                if bars > 0.002 and changed > 2.0 and _pads_at_contact(rgb) > 0.05:
                    break
            assert changed > 2.0, f"the physical tab did not open: {path}"
            assert bars > 0.002, f"no spectrum of X1 in kHz on the physical tab: {path}"
            assert _pads_at_contact(rgb) > 0.05, f"no pads at the contact on the physical tab: {path}"
    finally:
        os.killpg(server.pid, signal.SIGTERM)  # the rerun shim may leave the binary running
        server.wait(timeout=30)
    assert (ARTIFACTS / "rerun-physical-units.png").exists()
