"""Benchmark: the live app's simulation rate and scene update rate with a browser connected.

Run:  .venv/bin/python benchmarks/bench_live.py [--seconds 20] [--rate 1000]

Starts `stickslip live` as a subprocess at the requested rate (simulated time
units per wall second; 1000 asks for more than the machine can give, so the
simulation runs flat out), connects headless Chromium to it, and reads back
how much simulated time passed and how many scene updates were sent.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.browser import (  # noqa: E402
    browser_page,
    free_port,
    wait_port,
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    args = ap.parse_args()
    port = free_port()
    exe = Path(sys.executable).parent / "stickslip"
    proc = subprocess.Popen(
        [
            str(exe),
            "live",
            "--port",
            str(port),
            "--rate",
            str(args.rate),
            "--duration",
            str(args.seconds + 15),
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    wait_port(port, 60)
    with browser_page() as page:
        page.goto(f"http://127.0.0.1:{port}")
        page.wait_for_selector("canvas", timeout=60_000)
        time.sleep(args.seconds + 15)
    out, _ = proc.communicate(timeout=60)
    m = re.search(r"t = ([\d.]+), frames = (\d+) in ([\d.]+) s", out)
    if not m:
        print(out)
        raise SystemExit("no summary from stickslip live")
    t_sim, frames, wall = float(m.group(1)), int(m.group(2)), float(m.group(3))
    print(f"stickslip live at --rate {args.rate:g}, one headless Chromium client, {wall:.1f} s:")
    print(
        f"  simulated {t_sim:.1f} time units = {t_sim / wall:.1f} time units per wall second "
        f"({t_sim / wall / 1e-4 / 1e6:.2f} M RK4 steps/s at dt = 1e-4)"
    )
    print(f"  scene updates sent: {frames} = {frames / wall:.1f} per second (target 30)")


if __name__ == "__main__":
    main()
