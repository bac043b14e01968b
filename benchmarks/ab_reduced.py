"""Side-by-side timing of the reduced model's RK4 run from two trees, interleaved in one process.

    .venv/bin/python benchmarks/ab_reduced.py /tmp/oldpkg:oldss [--rounds 30] [--t-end 20]

The current tree's `simulate` against another checkout's, imported as ``PKG.model.*`` from PATH (a
tree of the stickslip layout copied under another package name, its imports renamed, so the two
load side by side). Both run v = 1 from the default start on the stick, sgn and tanh laws, without
a trace, alternately (the order swapped every round); the first lines compare the final states.
The machine's speed drifts by tens of percent over minutes, so read the median of the per-round
ratios. Pin it to one core (``taskset -c 1``).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time

import numpy as np

from stickslip.model.description.params import Params
from stickslip.model.integration.simulate import simulate

LAWS = ("stick", "sgn", "tanh")


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("other", help="PATH:PKG, the other tree's package (PKG.model.integration.simulate)")
    ap.add_argument("--rounds", type=int, default=30)
    ap.add_argument("--t-end", type=float, default=20.0)
    args = ap.parse_args()
    path, _, pkg = args.other.rpartition(":")
    sys.path.insert(0, path)
    old_params = importlib.import_module(f"{pkg}.model.description.params").Params
    old_simulate = importlib.import_module(f"{pkg}.model.integration.simulate").simulate
    sides = {"this": (simulate, Params), "other": (old_simulate, old_params)}

    def run(side: str, law: str) -> tuple[float, np.ndarray]:
        sim, params = sides[side]
        t0 = time.perf_counter()
        res = sim(params({"v": 1.0, "friction": law}), t_end=args.t_end, keep_trace=False, sample_every=1000)
        return time.perf_counter() - t0, res.final_state

    for law in LAWS:
        same = np.array_equal(run("this", law)[1], run("other", law)[1])
        print(f"{law}: final states bitwise equal: {same}")
    walls: dict[tuple[str, str], list[float]] = {(s, law): [] for s in sides for law in LAWS}
    for r in range(args.rounds):
        for law in LAWS:
            for side in ("this", "other") if r % 2 == 0 else ("other", "this"):
                walls[side, law].append(run(side, law)[0])
    steps = args.t_end / Params().dt
    print(f"M steps/s, best / median of {args.rounds} rounds; ratio: this / other speed per round")
    for law in LAWS:
        this, other = np.array(walls["this", law]), np.array(walls["other", law])
        print(
            f"  {law:5s} this {steps / this.min() / 1e6:.2f} / {steps / np.median(this) / 1e6:.2f}"
            f"  other {steps / other.min() / 1e6:.2f} / {steps / np.median(other) / 1e6:.2f}"
            f"  ratio median {np.median(other / this):.3f}"
        )


if __name__ == "__main__":
    main()
