"""Side-by-side timing of the FD disc's RK4 chunk from two trees, interleaved in one process.

    .venv/bin/python benchmarks/ab_fd.py /tmp/base [--p 50] [--repeats 40] [--steps 20000]
    .venv/bin/python benchmarks/ab_fd.py /tmp/oldpkg:oldss ...

The current tree's `stickslip.model.systems.fd.chunk` against the chunk of an older checkout
from before issue 12 (``model.fd.rk4_chunk``, imported as ``model.*`` from the path given, so
the two load side by side), or, given as PATH:PKG, the `fd.chunk` of a tree of the stickslip
layout copied under another package name (``PKG.model.systems.fd``, its imports renamed). Both
integrate the same packed coefficients (this tree's `fd_pack`; the layout is unchanged since
before issue 12, and the first line printed compares the final states) on one thread,
alternately, ``--repeats`` rounds of ``--steps`` steps each. The machine's speed drifts by tens
of percent over minutes, so only ratios within one run mean anything: the best and the median
of each side are printed, and the median of the per-round
ratios (each round times both sides back to back). Pin it to one core (``taskset -c 1``).
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from stickslip.model.description.params import Params
from stickslip.model.systems import fd


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("old", help="a tree from before issue 12 (model/fd.py has rk4_chunk), or PATH:PKG")
    ap.add_argument("--p", type=int, default=50)
    ap.add_argument("--repeats", type=int, default=40)
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--only", choices=("new", "old"), help="time one side only (for a profiler)")
    ap.add_argument("--rounds", action="store_true", help="print every round's rate")
    args = ap.parse_args()
    path, _, pkg = args.old.rpartition(":")
    sys.path.insert(0, str(Path(path or args.old).resolve()))
    old = importlib.import_module(f"{pkg}.model.systems.fd" if path else "model.fd")  # the other tree's

    prm = Params({"p": args.p, "k": Params().k * 50 / args.p, "model": "fd"})
    par = fd.fd_pack(prm)
    x = np.arange(args.p) * (prm.l / args.p)
    state0 = fd.from_reduced(np.r_[np.zeros(6), 1e-3, np.zeros(7)], x, prm.l)
    phi = fd.trial_shape(x, prm.l)
    n = state0.size
    out = np.empty((args.steps + 1, 30))
    fields = np.empty((args.steps + 1, 2 * args.p))
    w_old, wd_old = np.empty((args.steps + 1, args.p)), np.empty((args.steps + 1, args.p))
    every = 10**9

    def run_new(state: np.ndarray, steps: int) -> None:
        fd.chunk(state, 0.0, 0, prm.dt, steps, every, par, out, fields, 1e6)

    def run_old(state: np.ndarray, steps: int) -> None:
        if path:  # the chunk's signature since issue 12
            old.chunk(state, 0.0, 0, prm.dt, steps, every, par, out, fields, 1e6)
        else:
            old.rk4_chunk(state, 0.0, 0, prm.dt, steps, every, par, phi, out, w_old, wd_old, 1e6)

    sides = {"new": run_new, "old": run_old}
    if args.only:
        s = state0.copy()
        sides[args.only](s, 2000)
        t0 = time.perf_counter()
        for _ in range(args.repeats):
            sides[args.only](s, args.steps)
        print(f"{args.only}: {args.repeats * args.steps / (time.perf_counter() - t0) / 1e6:.3f} M steps/s")
        return
    finals = {}
    for name, run in sides.items():
        s = state0.copy()
        t0 = time.perf_counter()
        run(s, 2000)
        finals[name] = s
        print(f"warm {name}: {time.perf_counter() - t0:.1f} s", flush=True)
    print(f"max |final new - old| after 2000 steps = {np.max(np.abs(finals['new'] - finals['old'])):.3g}")
    walls: dict[str, list[float]] = {k: [] for k in sides}
    states = {k: state0.copy() for k in sides}
    for _ in range(args.repeats):
        for name, run in sides.items():
            t0 = time.perf_counter()
            run(states[name], args.steps)
            walls[name].append(time.perf_counter() - t0)
    if args.rounds:
        for name, w in walls.items():
            print(name, " ".join(f"{args.steps / x / 1e6:.2f}" for x in w))
    ratios = [o / w for w, o in zip(walls["new"], walls["old"], strict=True)]
    print(f"p = {args.p} ({n} states), M steps/s, best / median of {args.repeats} x {args.steps} steps")
    for name, w in walls.items():
        print(f"  {name}: {args.steps / min(w) / 1e6:.3f} / {args.steps / statistics.median(w) / 1e6:.3f}")
    best = min(walls["old"]) / min(walls["new"])
    print(f"  new / old speed: best {best:.3f}, median ratio {statistics.median(ratios):.3f}")


if __name__ == "__main__":
    main()
