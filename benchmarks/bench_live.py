"""Benchmark: `stickslip live` with and without `--record`, side by side.

Run:  .venv/bin/python benchmarks/bench_live.py [--seconds 300] [--rates 1,1000] [--browser]

For each rate (simulated time units per wall second; 1 is the default, 1000
asks for more than the machine gives, so the simulation runs flat out) the live
app runs once without recording and once with `--record`, each for
``--seconds`` of wall time (issue 10 asks for >= 5 minutes; a short run
validates the script). Measured from outside, as a user sees it: simulated
time reached (the app's own summary line), the process's resident memory
(RSS, from /proc) 10 s after start and at the end, and the file's size per
unit of simulated time and its message count. ``--browser`` connects headless
Chromium to each run and reports the scene updates sent.
"""

from __future__ import annotations

import argparse
import contextlib
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from stickslip.app.recording.rrd import scan  # noqa: E402
from tests.browser import browser_page, free_port, wait_port  # noqa: E402

WARM_S = 10.0  # RSS is first read this long after start (kernels loaded, first batch written)


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def run_live(rate: float, seconds: float, record: Path | None, browser: bool) -> dict[str, float]:
    port = free_port()
    cmd = [str(Path(sys.executable).parent / "stickslip"), "live", "--port", str(port)]
    cmd += ["--rate", str(rate), "--duration", str(seconds)]
    if record is not None:
        cmd += ["--record", str(record)]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    t0 = time.monotonic()
    wait_port(port, 60)
    page_ctx = browser_page() if browser else contextlib.nullcontext()
    samples: list[tuple[float, float]] = []
    with page_ctx as page:
        if page is not None:
            page.goto(f"http://127.0.0.1:{port}")
        while proc.poll() is None:
            now = time.monotonic() - t0
            with contextlib.suppress(OSError):
                rss = rss_mb(proc.pid)
                if rss == rss:  # not NaN (the process may have just exited)
                    samples.append((now, rss))
            time.sleep(1.0)
    out = proc.communicate(timeout=60)[0]
    m = re.search(r"t = ([\d.]+), frames = (\d+) in ([\d.]+) s", out)
    if not m:
        print(out)
        raise SystemExit("no summary line from stickslip live")
    t_sim, frames, wall = float(m.group(1)), int(m.group(2)), float(m.group(3))
    warm = [r for s, r in samples if s >= WARM_S] or [r for _, r in samples]
    res = {
        "t_sim": t_sim,
        "wall": wall,
        "units_per_s": t_sim / wall if wall > 0 else float("nan"),
        "rss_start": warm[0],
        "rss_end": warm[-1],
        "rss_max": max(warm),
        "frames_per_s": frames / wall if wall > 0 else float("nan"),
    }
    if record is not None:
        size = record.stat().st_size
        res.update(mb=size / 1e6, mb_per_unit=size / 1e6 / max(t_sim, 1e-9), messages=scan(record).messages)
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=300.0, help="wall time of each run (default 300)")
    ap.add_argument("--rates", default="1,1000", help="comma-separated --rate values (default 1,1000)")
    ap.add_argument("--browser", action="store_true", help="connect headless Chromium to each run")
    args = ap.parse_args()
    rates = [float(r) for r in args.rates.split(",")]
    print(
        f"stickslip live, {args.seconds:g} s per run, recorded vs not, "
        f"{'one Chromium client' if args.browser else 'no browser'}:"
    )
    with tempfile.TemporaryDirectory() as tmp:
        for rate in rates:
            bare = run_live(rate, args.seconds, None, args.browser)
            rec = run_live(rate, args.seconds, Path(tmp) / f"live_{rate:g}.rrd", args.browser)
            print(f"--rate {rate:g}")
            for name, r in (("not recorded", bare), ("recorded", rec)):
                line = (
                    f"  {name:13s} {r['units_per_s']:8.2f} time units/s (t = {r['t_sim']:.1f} in "
                    f"{r['wall']:.0f} s); RSS {r['rss_start']:.0f} -> {r['rss_end']:.0f} MB "
                    f"(max {r['rss_max']:.0f}); {r['frames_per_s']:.1f} scene updates/s"
                )
                if "mb" in r:
                    line += (
                        f"; file {r['mb']:.1f} MB = {r['mb_per_unit']:.3f} MB per time unit, "
                        f"{r['messages']:,} messages"
                    )
                print(line)
            print(f"  cost of recording: {bare['units_per_s'] / rec['units_per_s']:.2f} x in time units/s")


if __name__ == "__main__":
    main()
