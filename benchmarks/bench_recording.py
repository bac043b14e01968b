"""Benchmark: the cost of recording a run, and the size of the .rrd per unit of time.

Run:  .venv/bin/python benchmarks/bench_recording.py [--t-end 100] [--repeats 3]

The same run (v = 1, stick-slip, default sample rates: scalars every 50 steps,
10 mesh frames and 0.1 spectra per time unit) is timed without any observer and
with the Rerun logger, alternately, best of N each; the ratio is the cost of
recording. The logger works on its own thread while the numba kernel (which
releases the GIL) integrates, so on two idle cores most of its cost overlaps.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from stickslip.app.recording.recorder import FRAME_RATE, RerunLogger  # noqa: E402
from stickslip.model.description.params import Params  # noqa: E402
from stickslip.model.integration.simulate import simulate  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=100.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sample-every", type=int, default=50)
    ap.add_argument("--frame-rate", type=float, default=FRAME_RATE)
    args = ap.parse_args()
    p = Params({"v": 1.0})
    simulate(p, t_end=1.0, keep_trace=False)  # compile / load the kernels
    bare, recorded, size = [], [], 0
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeats):
            t0 = time.perf_counter()
            simulate(p, t_end=args.t_end, sample_every=args.sample_every, keep_trace=False)
            bare.append(time.perf_counter() - t0)
            out = Path(tmp) / f"r{i}.rrd"
            t0 = time.perf_counter()
            simulate(
                p,
                t_end=args.t_end,
                sample_every=args.sample_every,
                keep_trace=False,
                observers=(RerunLogger(out, frame_rate=args.frame_rate),),
            )
            recorded.append(time.perf_counter() - t0)
            size = out.stat().st_size
    b, r = min(bare), min(recorded)
    print(
        f"run of {args.t_end:g} time units at v = 1 (sample every {args.sample_every} steps, "
        f"{args.frame_rate:g} frames per time unit), best of {args.repeats}:"
    )
    print(f"  without logging  {b:.3f} s")
    print(f"  recorded         {r:.3f} s   = {r / b:.2f} x")
    print(f"  .rrd size        {size / 1e6:.1f} MB = {size / 1e6 / args.t_end:.2f} MB per time unit")


if __name__ == "__main__":
    main()
