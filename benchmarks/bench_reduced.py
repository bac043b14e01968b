"""Benchmark: the numba RK4 on the reduced model against scipy's solve_ivp.

Run:  .venv/bin/python benchmarks/bench_reduced.py [--quick]

Prints, measured side by side in one run (best of several repeats; the machine
is shared, so take the best, not the mean):
  * compile time of the kernels (a cold cache in a fresh process) and the load
    time from the cache (a second process),
  * RK4 steps per second on one core for the friction laws and regimes,
  * wall time of solve_ivp (RK45, DOP853, LSODA) on the same right-hand side and
    time span, and the ratio to our RK4; on the discontinuous (stick) case
    solve_ivp crawls, so it gets a wall-clock budget and is reported as such.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

COMPILE_SNIPPET = """
import time
t0 = time.perf_counter()
from stickslip.model.description.params import Params
from stickslip.model.systems.build import build
from stickslip.model.integration.simulate import Simulator
sim = Simulator(build(Params()))
sim.advance(10)
print(time.perf_counter() - t0)
"""


def compile_times() -> tuple[float, float]:
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "PYTHONPATH": str(ROOT)}
        run = [sys.executable, "-c", COMPILE_SNIPPET]
        cold = float(subprocess.run(run, env=env, capture_output=True, text=True, check=True).stdout)
        warm = float(subprocess.run(run, env=env, capture_output=True, text=True, check=True).stdout)
    return cold, warm


def rk4_rate(values: dict, n_steps: int, repeats: int) -> float:
    from stickslip.model.description.params import Params
    from stickslip.model.integration.simulate import Simulator
    from stickslip.model.systems.build import build

    sim = Simulator(build(Params(values)), sample_every=100)
    sim.advance(1000)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim.advance(n_steps)
        best = min(best, time.perf_counter() - t0)
    return n_steps / best


def on_the_attractor(values: dict) -> np.ndarray:
    """The state after 60 time units: on the limit cycle (or at rest)."""
    from stickslip.model.description.params import Params
    from stickslip.model.integration.simulate import simulate

    return simulate(Params(values), t_end=60.0, keep_trace=False).final_state


def rk4_wall(values: dict, t_end: float, state: np.ndarray) -> float:
    from stickslip.model.description.params import Params
    from stickslip.model.integration.simulate import Simulator
    from stickslip.model.systems.build import build

    p = Params(values)
    Simulator(build(p)).advance(10)
    best = np.inf
    for _ in range(3):
        sim = Simulator(build(p), state=state, sample_every=100)
        t0 = time.perf_counter()
        sim.advance(round(t_end / p.dt))
        best = min(best, time.perf_counter() - t0)
    return best


def scipy_wall(
    values: dict, t_end: float, state: np.ndarray, method: str, budget_s: float
) -> tuple[float, str]:
    from scipy.integrate import solve_ivp

    from stickslip.model.description.params import Params
    from stickslip.model.systems.reduced import N_AUX, N_STATE, pack, rhs

    p = Params(values)
    par = pack(p)
    ds, aux = np.zeros(N_STATE), np.zeros(N_AUX)
    deadline = time.perf_counter() + budget_s

    class OutOfTime(Exception):
        pass

    def f(t: float, s: np.ndarray) -> np.ndarray:
        if time.perf_counter() > deadline:
            raise OutOfTime
        rhs(t, s, par, ds, aux)
        return ds.copy()

    f(0.0, state)
    t0 = time.perf_counter()
    try:
        sol = solve_ivp(f, (0.0, t_end), state, method=method, rtol=1e-8, atol=1e-10)
    except OutOfTime:
        return budget_s, f"did not finish within {budget_s:.0f} s"
    wall = time.perf_counter() - t0
    return wall, ("ok" if sol.success else f"failed: {sol.message}") + f", {sol.nfev} evaluations"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats, shorter spans")
    args = ap.parse_args()
    repeats = 3 if args.quick else 7
    n_steps = 1_000_000 if args.quick else 3_000_000

    cold, warm = compile_times()
    print(f"compile: {cold:.1f} s cold (empty cache), {warm:.2f} s from the cache (second process)")

    print(f"\nRK4 steps per second, one core (best of {repeats}, {n_steps:,} steps, dt = 1e-4):")
    cases = {
        "v=1 stick-slip, stick law": {"v": 1.0, "init": "equilibrium"},
        "v=1 stick-slip, sgn law": {"v": 1.0, "friction": "sgn", "init": "equilibrium"},
        "v=1 stick-slip, tanh law": {"v": 1.0, "friction": "tanh", "init": "equilibrium"},
        "v=2 steady, stick law": {"v": 2.0, "init": "equilibrium"},
    }
    for name, values in cases.items():
        print(f"  {name:28s} {rk4_rate(values, n_steps, repeats) / 1e6:6.2f} M steps/s")

    t_end = 2.0 if args.quick else 5.0
    budget = 30.0 if args.quick else 120.0
    print(
        f"\nsolve_ivp (rtol 1e-8, atol 1e-10) against RK4 (dt 1e-4) over {t_end:g} time units,"
        " from a state on the attractor (60 time units in):"
    )
    for name, values in {
        "smooth: v=2, tanh eps=0.05": {"v": 2.0, "friction": "tanh", "eps": 0.05},
        "stick-slip: v=1, stick law": {"v": 1.0},
        "stick-slip: v=1, sgn law": {"v": 1.0, "friction": "sgn"},
    }.items():
        state = on_the_attractor(values)
        ours = rk4_wall(values, t_end, state)
        print(f"  {name}: RK4 {ours * 1e3:.1f} ms")
        for method in ("RK45", "DOP853", "LSODA"):
            wall, note = scipy_wall(values, t_end, state, method, budget)
            print(f"    {method:6s} {wall:8.2f} s  = {wall / ours:8.0f} x RK4   ({note})")


if __name__ == "__main__":
    main()
