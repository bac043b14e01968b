"""Sweep benchmarks, measured side by side in one run (see docs/sweeps.md for the figures).

    .venv/bin/python benchmarks/bench_sweep.py [--quick]

1. Throughput in (runs x RK4 steps) per second: the ensemble kernel (vector blocks,
   all cores), the single-run kernel (`simulate`), and a Python loop over scipy's
   `solve_ivp` (RK45 on the smooth tanh law; its figure counts the dt = 1e-4 steps
   of the time it covers).
2. A 64-speed ``independent`` sweep at 2.5 million steps per speed (wall time).
3. Continuation: the down and up chains side by side (narrow lanes), and a 2-D
   continuation with one down and one up chain per preload value (vector lanes).
4. Scaling from 1 to 2 workers: numba threads (prange) and Dask worker processes.

Timings on a shared machine move by tens of percent; the ratios are taken within
one run. Nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from stickslip.app.options import parse_range
from stickslip.app.sweep.cluster import run_sweep
from stickslip.model.description.params import Params
from stickslip.model.ensemble.lanes import run_lanes
from stickslip.model.ensemble.sweep import SweepSpec
from stickslip.model.integration.simulate import simulate
from stickslip.model.systems.reduced import pack, rhs
from stickslip.model.systems.states import initial_state


def lanes(n: int) -> tuple[np.ndarray, np.ndarray]:
    pts = [Params({"v": float(v), "init": "equilibrium"}) for v in np.linspace(0.6, 2.0, n)]
    return np.array([initial_state(p) for p in pts]), np.array([pack(p) for p in pts])


def walls_of(fn, repeat: int) -> list[float]:
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        walls.append(time.perf_counter() - t0)
    return walls


def best_of(fn, repeat: int = 3) -> float:
    return min(walls_of(fn, repeat))


def throughput(quick: bool) -> dict[str, float]:
    dt = Params().dt
    n_steps = 100_000 if quick else 300_000
    out = {}
    for n_lanes, threads in ((64, 1), (128, None)):
        st, pa = lanes(n_lanes)
        run_lanes(st, pa, dt, 10, 10)  # compile / load the cache
        walls = walls_of(lambda st=st, pa=pa, th=threads: run_lanes(st, pa, dt, 0, n_steps, threads=th), 5)
        name = f"ensemble, {n_lanes} lanes, {'all cores' if threads is None else '1 thread'}"
        out[name] = n_lanes * n_steps / min(walls)  # best of 5: the machine is shared
        out[name + " (median of 5)"] = n_lanes * n_steps / float(np.median(walls))
    q = Params({"v": 1.0})
    simulate(q, t_end=0.01, keep_trace=False)
    wall = best_of(lambda: simulate(q, t_end=n_steps * dt, sample_every=1000, keep_trace=False))
    out["single-run kernel (simulate), 1 run"] = n_steps / wall
    from scipy.integrate import solve_ivp

    qt = Params({"v": 1.0, "friction": "tanh"})
    par = pack(qt)
    ds, aux = np.zeros(14), np.zeros(13)

    def f(t: float, s: np.ndarray) -> np.ndarray:
        rhs(t, s, par, ds, aux)
        return ds.copy()

    t_span = 0.2 if quick else 0.5
    runs = 2
    wall = best_of(
        lambda: [solve_ivp(f, (0.0, t_span), initial_state(qt), rtol=1e-8, atol=1e-11) for _ in range(runs)],
        repeat=1,
    )
    out["Python loop over solve_ivp (RK45, tanh law)"] = runs * t_span / dt / wall
    return out


def independent_64(quick: bool) -> tuple[float, int]:
    t_tr, t_rec = (15.0, 10.0) if quick else (150.0, 100.0)
    spec = SweepSpec(Params(), parse_range("2:0.5:64"), "independent", t_transient=t_tr, t_record=t_rec)
    res = run_sweep(spec, "prange")
    return res.wall_s, spec.run_steps


def continuation(quick: bool) -> list[tuple[str, float, int]]:
    t_tr, t_rec = (15.0, 10.0) if quick else (150.0, 100.0)
    out = []
    spec = SweepSpec(Params(), parse_range("2:0.5:64" if not quick else "2:0.5:16"), "both",
                     t_transient=t_tr, t_record=t_rec)  # fmt: skip
    res = run_sweep(spec, "prange")
    out.append(
        (f"both (down + up chains, {len(spec.speeds)} speeds, narrow lanes)", res.wall_s, spec.run_steps)
    )
    deltas = tuple(np.linspace(10.0, 20.0, 16))
    spec2 = SweepSpec(Params(), parse_range("1.8:0.8:11"), "both", "delta", deltas,
                      t_transient=t_tr / 2.5, t_record=t_rec / 2.5)  # fmt: skip
    res2 = run_sweep(spec2, "prange")
    out.append(
        (
            f"both x 16 preloads (32 chains, {len(spec2.speeds)} speeds, vector lanes)",
            res2.wall_s,
            spec2.run_steps,
        )
    )
    return out


def warm_up() -> None:
    st, pa = lanes(16)
    run_lanes(st, pa, Params().dt, 1, 1)


def scaling(quick: bool) -> dict[str, float]:
    spec = SweepSpec(Params(), parse_range("2:0.5:64"), "independent", t_transient=10.0 if quick else 30.0,
                     t_record=10.0 if quick else 20.0)  # fmt: skip
    out = {}
    st, pa = lanes(64)
    n = spec.n_transient + spec.n_record
    for threads in (1, 2):
        out[f"prange, {threads} thread(s)"] = best_of(
            lambda th=threads: run_lanes(st, pa, spec.base.dt, 0, n, threads=th), 3
        )
    from dask.distributed import Client, LocalCluster

    for workers in (1, 2):
        with LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        ) as lc:
            with Client(lc) as client:
                client.run(warm_up)  # each worker loads the cached kernels before the clock starts
                out[f"dask, {workers} worker(s)"] = run_sweep(
                    spec, "dask", client=client, chunk_lanes=16
                ).wall_s
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short runs (a smoke test of the script)")
    args = ap.parse_args()
    print(f"cores: {os.cpu_count()}  load average before: {os.getloadavg()[0]:.2f}")
    print("\n1. throughput, (runs x RK4 steps) / s")
    tp = throughput(args.quick)
    ref = tp["single-run kernel (simulate), 1 run"]
    for name, rate in tp.items():
        print(f"   {name:48s} {rate / 1e6:8.2f} M/s   x{rate / ref:6.2f} vs single-run")
    wall, steps = independent_64(args.quick)
    print(
        f"\n2. 64-speed independent sweep, {steps // 64:,} steps per speed: {wall:.1f} s "
        f"({steps / wall / 1e6:.1f} M/s)"
    )
    print("\n3. continuation sweeps")
    for name, wall, steps in continuation(args.quick):
        print(f"   {name:64s} {wall:7.1f} s  ({steps / wall / 1e6:.1f} M/s)")
    print("\n4. scaling, 64 independent points (wall s)")
    sc = scaling(args.quick)
    for name, wall in sc.items():
        print(f"   {name:24s} {wall:7.2f} s")
    print(f"   prange 1 -> 2 threads: x{sc['prange, 1 thread(s)'] / sc['prange, 2 thread(s)']:.2f};"
          f"  dask 1 -> 2 workers: x{sc['dask, 1 worker(s)'] / sc['dask, 2 worker(s)']:.2f}")  # fmt: skip
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
