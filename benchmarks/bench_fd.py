"""Benchmark: the coupled FD model's RK4 (pads + p-node beam) and scipy's solve_ivp on it.

Run:  .venv/bin/python benchmarks/bench_fd.py [--quick]

Prints, measured side by side in one run (best of several repeats: the machine
is shared, take the best):
  * RK4 steps per second on one core at p = 50, 200, 1000 (v = 1, stick-slip), the
    cost per step and per node, and the growth of the cost with p;
  * the wall time of solve_ivp (RK45, DOP853) on the same coupled FD right-hand side
    and time span, on a smooth case (tanh friction, eps = 0.05) where solve_ivp is at
    its best, and the ratio to our RK4 on the same case.
p = 1000 needs dt <= 4e-5 (RK4's limit for the beam's fastest mode, `stickslip.model.systems.fd.check_step`);
it runs at the largest dt below that limit and says so.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from stickslip.model.description.params import Params  # noqa: E402
from stickslip.model.integration.simulate import Simulator  # noqa: E402
from stickslip.model.systems.build import build  # noqa: E402
from stickslip.model.systems.fd import RK4_LIMIT, omega_max, rhs_array, variant  # noqa: E402


def params_at(p: int, **kw: float | str) -> Params:
    """p nodes, the default foundation per unit length, dt within RK4's limit."""
    prm = Params({"p": p, "k": Params().k * 50 / p, **kw})
    limit = RK4_LIMIT / omega_max(prm)
    if prm.dt > limit:
        prm = prm.with_(dt=float(f"{0.95 * limit:.2g}"))
    return prm


def rk4_rate(prm: Params, n_steps: int, repeats: int) -> float:
    sim = Simulator(build(variant(prm)), sample_every=1000)
    sim.advance(1000)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim.advance(n_steps)
        best = min(best, time.perf_counter() - t0)
    return n_steps / best


def rk4_wall(prm: Params, t_end: float, repeats: int) -> tuple[float, np.ndarray]:
    best, final = np.inf, None
    Simulator(build(variant(prm))).advance(10)
    for _ in range(repeats):
        sim = Simulator(build(variant(prm)), sample_every=10**9)
        t0 = time.perf_counter()
        sim.advance(round(t_end / prm.dt))
        best = min(best, time.perf_counter() - t0)
        final = sim.state.copy()
    return best, final


def ivp_wall(prm: Params, t_end: float, method: str, rtol: float) -> tuple[float, np.ndarray, int]:
    from scipy.integrate import solve_ivp

    sim = Simulator(build(variant(prm)))
    par = sim.par
    rhs_array(0.0, sim.state, par)
    t0 = time.perf_counter()
    sol = solve_ivp(
        lambda t, y: rhs_array(t, y, par), (0.0, t_end), sim.state, method=method, rtol=rtol, atol=rtol * 1e-2
    )
    wall = time.perf_counter() - t0
    if not sol.success:
        raise RuntimeError(f"solve_ivp {method} failed: {sol.message}")
    return wall, sol.y[:, -1], sol.nfev


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps and repeats")
    args = ap.parse_args()
    repeats = 2 if args.quick else 4
    print("coupled FD model, RK4 steps per second on one core (v = 1, stick law, best of", repeats, ")")
    rates = {}
    for p in (50, 200, 1000):
        prm = params_at(p, v=1.0)
        n = {50: 400_000, 200: 100_000, 1000: 20_000}[p] // (4 if args.quick else 1)
        rates[p] = rk4_rate(prm, n, repeats)
        print(
            f"  p = {p:5d}  dt = {prm.dt:g}  {rates[p]:12,.0f} steps/s  "
            f"{1e9 / rates[p]:8.0f} ns/step  {1e9 / rates[p] / p:6.1f} ns/step/node"
        )
    print(
        f"  cost ratio p=200/p=50: {rates[50] / rates[200]:.2f} (nodes x4); "
        f"p=1000/p=200: {rates[200] / rates[1000]:.2f} (nodes x5)"
    )

    print("\nsame coupled FD system, smooth friction (tanh, eps = 0.05), v = 2, p = 50:")
    prm = params_at(50, v=2.0, friction="tanh", eps=0.05)
    t_end = 1.0 if args.quick else 4.0
    wall, ours = rk4_wall(prm, t_end, repeats)
    print(f"  numba RK4 dt = {prm.dt:g}: {wall * 1e3:9.1f} ms for t in [0, {t_end:g}]")
    for method, rtol in (("RK45", 1e-6), ("DOP853", 1e-9)):
        w, y, nfev = ivp_wall(prm, t_end, method, rtol)
        err = np.max(np.abs(y - ours) / np.maximum(1.0, np.abs(ours)))
        print(
            f"  solve_ivp {method:6s} rtol={rtol:g}: {w * 1e3:9.1f} ms  ({nfev} evaluations)  "
            f"ratio {w / wall:6.1f}x slower  max rel. difference to RK4 {err:.1e}"
        )


if __name__ == "__main__":
    main()
