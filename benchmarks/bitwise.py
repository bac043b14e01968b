"""The adaptive pairs' exact numbers, saved or compared: a refactor that claims "the same numbers"
checks them bit for bit.

    python benchmarks/bitwise.py save before.npz     # on the tree before (a worktree, see below)
    python benchmarks/bitwise.py check before.npz    # on the tree after: exit 1 if any differ

The runs: the reduced model (tanh and stick law, v = 1 to t = 12, the first stick-slip cycles
included) with dopri5 and dop853 at rtol 1e-6 and 1e-10; the FD disc (p = 10, v = 1 to t = 6, 30
switches under the stick law) with both pairs at rtol 1e-8; braking from v = 2 under the stick law.
Each run's final state, its trace and its counters (evaluations, accepted and rejected steps,
events) are compared. To run the tree before in the same environment, check it out as a worktree
and put a directory holding a ``stickslip`` link to it first on PYTHONPATH, from outside the
repository (docs/architecture.md, "Session 13").
"""

from __future__ import annotations

import sys

import numpy as np

from stickslip.model.description.params import Params
from stickslip.model.integration.simulate import simulate


def _numbers(params: Params, pair: str, rtol: float) -> list[np.ndarray]:
    r = simulate(params, integrator=pair, rtol=rtol, atol=rtol * 1e-2, sample_every=10)
    s = r.stats
    steps = s["steps"]
    assert isinstance(steps, dict)
    counts = [s["rhs_evals"], steps["accepted"], steps["rejected"], s["events"]]
    return [r.final_state, r.trace, np.array(counts, dtype=float)]


def runs() -> dict[str, np.ndarray]:
    """Every run's arrays, by name."""
    out: dict[str, list[np.ndarray]] = {}
    for law in ("tanh", "stick"):
        for pair in ("dopri5", "dop853"):
            for rtol in (1e-6, 1e-10):
                out[f"reduced-{law}-{pair}-{rtol:g}"] = _numbers(
                    Params(friction=law, v=1.0, t_end=12.0), pair, rtol
                )
            out[f"fd-{law}-{pair}"] = _numbers(
                Params(friction=law, v=1.0, t_end=6.0, model="fd", p=10), pair, 1e-8
            )
    out["braking-stick-dop853"] = _numbers(
        Params(friction="stick", v=2.0, decel=-0.5, t_end=5.0), "dop853", 1e-9
    )
    return {f"{name}:{i}": a for name, arrays in out.items() for i, a in enumerate(arrays)}


def main() -> None:
    if len(sys.argv) != 3 or sys.argv[1] not in ("save", "check"):
        raise SystemExit("usage: bitwise.py save|check FILE.npz")
    now = runs()
    if sys.argv[1] == "save":
        np.savez(sys.argv[2], **now)  # type: ignore[arg-type]
        print(f"saved {len(now)} arrays to {sys.argv[2]}")
        return
    before = np.load(sys.argv[2])
    differ = [k for k in now if k not in before or not np.array_equal(now[k], before[k], equal_nan=True)]
    for k in (k for k in now if k.endswith(":2")):
        print(f"{k[:-2]:28s} evaluations, accepted, rejected, events: {now[k].astype(int).tolist()}")
    print(f"{len(now)} arrays compared, {len(differ)} differ{': ' + ', '.join(differ) if differ else ''}")
    if differ:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
