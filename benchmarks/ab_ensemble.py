"""Side-by-side timing of ensemble-kernel variants, interleaved in one process.

    mkdir -p /tmp/ab && cp model/ensemble.py /tmp/ab/base.py && cp model/ensemble.py /tmp/ab/try1.py
    # ... edit /tmp/ab/try1.py ...
    .venv/bin/python benchmarks/ab_ensemble.py /tmp/ab/base.py /tmp/ab/try1.py

Each argument is a copy of `model/ensemble.py` outside `model/`, imported as a top-level
module named after its file (so the names must differ: numba's cache remembers the module
name, and a copy inside `model/` would share `stickslip.model.ensemble.lanes`'s cache files). All are
warmed (compiled, ~1.5 min each the first time, or loaded from numba's cache), then timed
alternately, 30 repetitions of 20 000 steps, 64 lanes on one thread and 128 on all cores.
The machine's speed drifts by tens of percent over minutes, so only the ratios within one
run mean anything; best and median are both printed.
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from bench_sweep import lanes
from stickslip.model.description.params import Params


def load(path: Path):
    path = path.resolve()
    if path.parent == Path(__file__).resolve().parents[1] / "model":
        raise SystemExit(f"{path}: copy it out of model/ first (see the docstring)")
    sys.path.insert(0, str(path.parent))
    return importlib.import_module(path.stem)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("variants", nargs="+", type=Path)
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--steps", type=int, default=20_000)
    args = ap.parse_args()
    if len({p.stem for p in args.variants}) != len(args.variants):
        raise SystemExit("the variants' file names must differ")
    mods = {str(p): load(p) for p in args.variants}
    dt = Params().dt
    st, pa = lanes(128)
    for m in mods.values():
        m.run_lanes(st, pa, dt, 10, 10)
    sizes = ((1, 64), (2, 128))
    walls: dict[tuple[str, int], list[float]] = {(k, th): [] for k in mods for th, _ in sizes}
    for _ in range(args.repeats):
        for k, m in mods.items():
            for th, n_lanes in sizes:
                t0 = time.perf_counter()
                m.run_lanes(st[:n_lanes], pa[:n_lanes], dt, 0, args.steps, threads=th)
                walls[(k, th)].append(time.perf_counter() - t0)
    print("M run-steps/s, best / median")
    for k in mods:
        cells = []
        for th, n_lanes in sizes:
            w = walls[(k, th)]
            rate = n_lanes * args.steps / 1e6
            cells.append(f"{th} thread(s) {rate / min(w):5.1f} / {rate / statistics.median(w):5.1f}")
        print(f"  {k:40s} " + "   ".join(cells))


if __name__ == "__main__":
    main()
