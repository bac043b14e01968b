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
5. Per-lane adaptive runs against the vector RK4 lanes at equal accuracy of the amplitude and the
   period a sweep reports (``--adaptive`` runs only this part).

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
from stickslip.model.integration.sections import crossings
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


#: Part 5: stick-slip speeds (below the Hopf point, so an independent run from the perturbed start
#: settles on the cycle), the sweep's window (150 + 100 time units), and what each method is tried at.
ADAPTIVE_SPEEDS = tuple(float(v) for v in np.linspace(0.5, 1.2, 16))  # one vector block (BLOCK = 16)
WINDOW = (150.0, 100.0)
LANE_DT = (1e-4, 5e-5, 2.5e-5)
PAIR_RTOL = (1e-6, 1e-8, 1e-10)
ROW_DT = 1e-3  # the adaptive runs' rows (dense output): the extremes and crossings are found between them


def amplitude_period(trace: np.ndarray, t0: float) -> tuple[float, float]:
    """Half the peak-to-peak of x_u over t >= t0 (each extreme the cubic Hermite's, between rows, through
    x_u and x_u') and the mean period of its downward crossings of the mid-level (`sections.crossings`)."""
    t, x, xd = trace[:, 0], trace[:, 1], trace[:, 8]  # CHANNELS: t, x_u, ..., xd_u
    keep = t >= t0
    t, x, xd = t[keep], x[keep], xd[keep]
    theta = np.linspace(0.0, 1.0, 1001)[:, None]
    ends = []
    for sign in (1.0, -1.0):  # maxima (x' from + to -), minima
        i = np.flatnonzero((sign * xd[:-1] > 0.0) & (sign * xd[1:] <= 0.0))
        h = t[i + 1] - t[i]
        t2, t3 = theta * theta, theta**3
        ends_part = (2 * t3 - 3 * t2 + 1) * x[i] + (3 * t2 - 2 * t3) * x[i + 1]
        cubic = ends_part + (t3 - 2 * t2 + theta) * h * xd[i] + (t3 - t2) * h * xd[i + 1]
        ends.append(float(np.max(sign * cubic)) * sign)
    c = crossings(t, x, xd, 0.5 * (ends[0] + ends[1]))
    return 0.5 * (ends[0] - ends[1]), float(np.mean(np.diff(c)))


def adaptive_vs_lanes(quick: bool) -> dict[str, list[tuple[str, float, float, float]]]:
    """Per point: (setting, wall s per point, amplitude error, period error), errors relative and the
    worst over ADAPTIVE_SPEEDS against dop853 at rtol 1e-12. RK4: the vector lanes' wall (`run_lanes`,
    all speeds in one call, one thread), its accuracy from the same RK4 as single runs (they agree to
    rounding, `run_lanes`); the pairs: one `simulate` per point with rows every ROW_DT (and the kernel
    alone, no rows kept: what a summary built into the kernel would cost)."""
    t_tr, t_rec = (50.0, 30.0) if quick else WINDOW
    t_end = t_tr + t_rec
    pts = [Params({"v": v, "t_end": t_end}) for v in ADAPTIVE_SPEEDS]
    every = round(ROW_DT / Params().dt)

    def measure(p: Params, **kw) -> tuple[float, float]:  # type: ignore[no-untyped-def]
        return amplitude_period(simulate(p, sample_every=every, **kw).trace, t_tr)

    refs = [measure(p, integrator="dop853", rtol=1e-12, atol=1e-14) for p in pts]

    def worst(got: list[tuple[float, float]]) -> tuple[float, float]:
        return (max(abs(g[0] - r[0]) / r[0] for g, r in zip(got, refs, strict=True)),
                max(abs(g[1] - r[1]) / r[1] for g, r in zip(got, refs, strict=True)))  # fmt: skip

    out: dict[str, list[tuple[str, float, float, float]]] = {"rk4 vector lanes": [], "dop853 per lane": [],
                                                             "dop853 kernel only": []}  # fmt: skip
    states = np.array([initial_state(p) for p in pts])
    pars = np.array([pack(p) for p in pts])
    run_lanes(states, pars, 1e-4, 10, 10, threads=1, narrow=False)  # compiled before timing
    for dt in LANE_DT[:2] if quick else LANE_DT:
        n_rec = round(t_rec / dt)
        n_tr = round(t_end / dt) - n_rec

        def lanes_run(dt: float = dt, a: int = n_tr, b: int = n_rec) -> object:
            return run_lanes(states, pars, dt, a, b, threads=1, narrow=False)

        wall = best_of(lanes_run, 1)
        rows = round(ROW_DT / dt)
        got = [amplitude_period(simulate(p.with_(dt=dt), sample_every=rows).trace, t_tr) for p in pts]
        out["rk4 vector lanes"].append((f"dt={dt:g}", wall / len(pts), *worst(got)))
    for rtol in PAIR_RTOL:
        kw = {"integrator": "dop853", "rtol": rtol, "atol": rtol * 1e-2}
        t0 = time.perf_counter()
        got = [measure(p, **kw) for p in pts]
        wall = (time.perf_counter() - t0) / len(pts)
        out["dop853 per lane"].append((f"rtol={rtol:g}", wall, *worst(got)))
        bare = best_of(lambda kw=kw: [simulate(p, keep_trace=False, sample_every=10**6, **kw) for p in pts])
        out["dop853 kernel only"].append((f"rtol={rtol:g}", bare / len(pts), *worst(got)))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short runs (a smoke test of the script)")
    ap.add_argument("--adaptive", action="store_true", help="only part 5 (per-lane adaptive against lanes)")
    args = ap.parse_args()
    print(f"cores: {os.cpu_count()}  load average before: {os.getloadavg()[0]:.2f}")
    if args.adaptive:
        _print_adaptive(args.quick)
        return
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
    _print_adaptive(args.quick)
    print(f"load average after: {os.getloadavg()[0]:.2f}")


def _print_adaptive(quick: bool) -> None:
    print(f"\n5. per-lane adaptive against vector RK4 lanes: stick law, {len(ADAPTIVE_SPEEDS)} speeds in "
          f"[{ADAPTIVE_SPEEDS[0]:g}, {ADAPTIVE_SPEEDS[-1]:g}], window "
          f"{WINDOW[0]:g} + {WINDOW[1]:g}; worst relative error of the amplitude and the period")  # fmt: skip
    for method, rows in adaptive_vs_lanes(quick).items():
        for setting, wall, e_amp, e_per in rows:
            print(f"   {method:20s} {setting:12s} {wall:8.3f} s/point  amplitude {e_amp:.1e}  "
                  f"period {e_per:.1e}")  # fmt: skip


if __name__ == "__main__":
    main()
