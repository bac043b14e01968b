"""Side-by-side timing of ensemble kernels from different trees, interleaved in one process.

    .venv/bin/python benchmarks/ab_ensemble.py stickslip.model.ensemble.lanes /tmp/base:model.ensemble

Each argument names a module with a ``run_lanes`` (`stickslip.model.ensemble.lanes.run_lanes`'s
signature), as ``[PATH:]MODULE``: PATH (a checkout of another commit) goes first on sys.path.
Trees from before issue 12 import as ``model.*``, later ones as ``stickslip.model.*``, so an
old and a new tree load side by side without a name clash; two trees of the same era cannot
(copy one to a differently named package). All are warmed (compiled, ~1.5 min each from an
empty cache, or loaded from numba's cache; set NUMBA_CACHE_DIR to keep an old tree's cache
files out of its checkout), then timed alternately: ``--repeats`` rounds of ``--steps`` steps,
64 lanes on one thread and 128 on two. Every variant integrates the same inputs (the current
tree's `pack`, unchanged since before issue 12; the first lines printed compare the final
states). The machine's speed drifts by tens of
percent over minutes, so only the ratios within one run mean anything; best and median are
both printed.
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import sys
import time
from pathlib import Path
from types import ModuleType

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from bench_sweep import lanes

from stickslip.model.description.params import Params


def load(spec: str) -> ModuleType:
    """The module of ``[PATH:]MODULE``."""
    path, _, name = spec.rpartition(":")
    if path:
        sys.path.insert(0, str(Path(path).resolve()))
    return importlib.import_module(name)


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("variants", nargs="+", help="[PATH:]MODULE with a run_lanes")
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--steps", type=int, default=20_000)
    args = ap.parse_args()
    mods = {spec: load(spec) for spec in args.variants}
    dt = Params().dt
    st, pa = lanes(128)
    finals = {}
    for k, m in mods.items():
        t0 = time.perf_counter()
        finals[k] = m.run_lanes(st, pa, dt, 100, 100).final_state
        print(f"warm {k}: {time.perf_counter() - t0:.1f} s", flush=True)
    ref = next(iter(finals.values()))
    for k, f in finals.items():
        print(f"  {k}: max |final - first variant's| = {np.max(np.abs(f - ref)):.3g}")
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
