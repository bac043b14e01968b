"""Benchmark: `stickslip check` on a large recording: wall time, read rate and peak memory.

Run:  .venv/bin/python benchmarks/bench_check.py [--gb 1.0] [--dir /tmp] [--keep FILE.rrd]

Generates a recording of about ``--gb`` GB with `stickslip run --sample-every 1`
(every RK4 step logged: about 6.3 MB per time unit) into ``--dir``, then times
`stickslip check --json` on it and on a copy cut off mid-message (the torn-tail
path, which reads a trimmed temporary copy), with the peak RSS of each check
process (from wait4). For scale it also times reading the file's bytes once
(`cat > /dev/null`; the file was just written, so both mostly read the page
cache). The files are deleted at the end unless ``--keep`` names one to reuse.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
MB_PER_UNIT = 6.2  # at --sample-every 1 with the default frame rate (measured 6.3; a little low, so >= --gb)


def timed(cmd: list[str]) -> tuple[float, float, int]:
    """Wall seconds, peak RSS (MB) and exit code of a command (its output discarded)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = code = os.waitstatus_to_exitcode(status)
    return time.perf_counter() - t0, usage.ru_maxrss / 1024, code


def report(name: str, wall: float, nbytes: int, rss: float) -> None:
    print(f"  {name:26s}{wall:6.1f} s = {nbytes / 1e6 / wall:7.0f} MB/s, peak RSS {rss:.0f} MB")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gb", type=float, default=1.0, help="size of the generated recording (default 1)")
    ap.add_argument("--dir", type=Path, default=Path(tempfile.gettempdir()), help="where to write it")
    ap.add_argument("--keep", type=Path, default=None, help="reuse (or keep) this recording")
    args = ap.parse_args()
    path = args.keep or args.dir / f"bench_check_{os.getpid()}.rrd"
    torn = path.with_name(path.stem + "_torn.rrd")
    try:
        if not path.exists():
            t_end = args.gb * 1e3 / MB_PER_UNIT
            cmd = [str(BIN / "stickslip"), "run", "--v", "1", "--t-end", f"{t_end:.1f}"]
            cmd += ["--sample-every", "1", "--out", str(path)]
            wall, rss, code = timed(cmd)
            if code != 0:
                raise SystemExit(f"generating the recording failed (exit {code}): {' '.join(cmd)}")
            gb = path.stat().st_size / 1e9
            print(f"generated {path} ({gb:.2f} GB, t_end = {t_end:.0f}) in {wall:.0f} s")
        size = path.stat().st_size
        wall_cat, _, _ = timed(["cat", str(path)])
        check = [str(BIN / "stickslip"), "check", "--json"]
        wall, rss, code = timed([*check, str(path)])
        print(f"recording: {size / 1e9:.2f} GB")
        print(f"  {'reading its bytes (cat)':26s}{wall_cat:6.1f} s = {size / 1e6 / wall_cat:7.0f} MB/s")
        assert code == 0, f"check exited {code}"
        report("stickslip check", wall, size, rss)
        with open(path, "rb") as src, open(torn, "wb") as dst:  # cut off 1000 bytes into a late message
            cut = size - size // 50 + 1000
            while src.tell() < cut:
                dst.write(src.read(min(8 << 20, cut - src.tell())))
        wall, rss, code = timed([*check, str(torn)])
        assert code == 0, f"check of the cut file exited {code}"
        report("check, cut mid-message", wall, cut, rss)
    finally:
        torn.unlink(missing_ok=True)
        if args.keep is None:
            path.unlink(missing_ok=True)


if __name__ == "__main__":
    main()
