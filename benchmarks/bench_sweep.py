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
5. The sweep on an adaptive pair (each point its own event-driven run) against its vector RK4 lanes
   at equal accuracy of the amplitude and the period it reports, and the pair's executors (a thread
   per lane, Dask workers) (``--adaptive`` runs only this part).

Timings on a shared machine move by tens of percent; the ratios are taken within
one run. Nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import math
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


#: Part 5: stick-slip speeds (below the Hopf point, so an independent run from the perturbed start
#: settles on the cycle; two vector blocks, BLOCK = 16), the sweep's window (150 + 100 time units), and
#: what each method is tried at; the reference is the adaptive sweep at REF_RTOL.
ADAPTIVE_SPEEDS = tuple(float(v) for v in np.linspace(0.5, 1.2, 32))
WINDOW = (150.0, 100.0)
LANE_DT = (1e-4, 5e-5, 2.5e-5)
PAIR_RTOL = (1e-6, 1e-8, 1e-10)
REF_RTOL = 1e-12

Row = tuple[str, str, float, float, float]  # method, setting, wall s per point, amplitude err, period err


def adaptive_spec(t_tr: float, t_rec: float, integrator: str = "rk4", dt: float = 1e-4, rtol: float = 1e-8,
                  speeds: tuple[float, ...] = ADAPTIVE_SPEEDS) -> SweepSpec:  # fmt: skip
    """The part-5 sweep: independent points, RK4 lanes at dt or a pair at rtol (atol = rtol / 100)."""
    return SweepSpec(Params({"dt": dt}), speeds, "independent", t_transient=t_tr, t_record=t_rec,
                     integrator=integrator, rtol=rtol, atol=rtol * 1e-2)  # fmt: skip


def measures(res, only: np.ndarray | None = None) -> np.ndarray:  # type: ignore[no-untyped-def]
    """(amplitude, period) of each point (or of the points ``only`` marks), in speed order: the sweep's
    own summary."""
    pts = sorted(res.points, key=lambda p: p.v)
    out = np.array([(p.amplitude, 1.0 / p.dominant_hz if p.dominant_hz else np.nan) for p in pts])
    return out if only is None else out[only]


def adaptive_vs_lanes(quick: bool) -> tuple[list[Row], dict[str, float]]:
    """Rows (method, setting, wall s per point on one thread, worst relative amplitude and period errors
    over ADAPTIVE_SPEEDS against the adaptive sweep at REF_RTOL), all through `run_sweep` (the built
    paths: the RK4 vector lanes and the per-lane adaptive runs); and the walls of the default settings
    on every core (prange: vector blocks / a thread per lane) and on a 2-worker Dask cluster."""
    t_tr, t_rec = (50.0, 30.0) if quick else WINDOW
    n = len(ADAPTIVE_SPEEDS)
    for integrator in ("rk4", "dop853", "dopri5"):  # compiled / loaded before any clock starts
        for ex in ("serial", "prange"):
            run_sweep(adaptive_spec(1.0, 1.0, integrator, speeds=ADAPTIVE_SPEEDS[:16]), ex)
    ref_run = run_sweep(adaptive_spec(t_tr, t_rec, "dop853", rtol=REF_RTOL), "prange")
    cycles = np.array([p.regime == "stick-slip" for p in sorted(ref_run.points, key=lambda p: p.v)])
    print(f"   {cycles.sum()} of {n} points on the stick-slip cycle in the reference: the errors are theirs")
    ref = measures(ref_run, cycles)

    def row(method: str, setting: str, res) -> Row:  # type: ignore[no-untyped-def]
        err = np.nanmax(np.abs(measures(res, cycles) - ref) / ref, axis=0)
        return method, setting, res.wall_s / n, float(err[0]), float(err[1])

    rows = [row("rk4 vector lanes", f"dt={dt:g}", run_sweep(adaptive_spec(t_tr, t_rec, dt=dt), "serial"))
            for dt in (LANE_DT[:2] if quick else LANE_DT)]  # fmt: skip
    for r in PAIR_RTOL:
        rows.append(
            row(
                "dop853 per lane",
                f"rtol={r:g}",
                run_sweep(adaptive_spec(t_tr, t_rec, "dop853", rtol=r), "serial"),
            )
        )
    rows.append(
        row("dopri5 per lane", "rtol=1e-08", run_sweep(adaptive_spec(t_tr, t_rec, "dopri5"), "serial"))
    )
    walls = {
        "rk4 dt=1e-4, prange (2 blocks)": run_sweep(adaptive_spec(t_tr, t_rec), "prange").wall_s,
        "dop853 rtol=1e-8, serial": n
        * next(w for m, s, w, _, _ in rows if (m, s) == ("dop853 per lane", "rtol=1e-08")),
        "dop853 rtol=1e-8, prange (a thread per lane)": run_sweep(
            adaptive_spec(t_tr, t_rec, "dop853"), "prange"
        ).wall_s,
    }
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc:
        with Client(lc) as client:
            client.run(_warm_adaptive)
            walls["dop853 rtol=1e-8, dask (2 workers)"] = run_sweep(
                adaptive_spec(t_tr, t_rec, "dop853"), "dask", client=client
            ).wall_s
    return rows, walls


def _warm_adaptive() -> None:
    run_sweep(adaptive_spec(0.5, 0.5, "dop853", speeds=(1.0,)), "serial")


def equal_accuracy(rows: list[Row]) -> list[tuple[str, float, float]]:
    """Per pair row: RK4's wall per point at the pair's amplitude and period accuracy, over the pair's
    wall. RK4's dt for it is extrapolated from its two finest rows by the order they show (err ~ dt^p),
    its wall from the dt = 1e-4 row as 1/dt (the steps; the finer rows' own walls are noisier)."""
    rk = [r for r in rows if r[0].startswith("rk4")]
    w0 = rk[0][2]
    (_, _, _, a1, p1), (_, _, _, a2, p2) = rk[-2:]
    halvings_to_last = len(rk) - 1  # LANE_DT halves dt row by row
    order_a, order_p = math.log2(a1 / a2), math.log2(p1 / p2)
    out = []
    for method, setting, wall, e_a, e_p in rows:
        if method.startswith("rk4"):
            continue
        more = max(math.log2(a2 / e_a) / order_a, math.log2(p2 / e_p) / order_p, 0.0)
        out.append((f"{method} {setting}", w0 * 2.0 ** (halvings_to_last + more), wall))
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
    print(f"\n5. the sweep on an adaptive pair against its vector RK4 lanes: stick law, "
          f"{len(ADAPTIVE_SPEEDS)} independent speeds in [{ADAPTIVE_SPEEDS[0]:g}, {ADAPTIVE_SPEEDS[-1]:g}], "
          f"window {WINDOW[0]:g} + {WINDOW[1]:g}; worst relative error of the amplitude and the period "
          f"(1 / dominant_hz) against dop853 at rtol {REF_RTOL:g}; one thread")  # fmt: skip
    rows, walls = adaptive_vs_lanes(quick)
    for method, setting, wall, e_amp, e_per in rows:
        print(f"   {method:18s} {setting:12s} {wall:8.3f} s/point  amplitude {e_amp:.1e}  period {e_per:.1e}")
    print("   RK4 at the pair's accuracy of both (extrapolated by RK4's measured orders):")
    for name, rk4_wall, wall in equal_accuracy(rows):
        print(
            f"   {name:30s} rk4 would take {rk4_wall:9.3g} s/point, the pair {wall:.3f}: "
            f"x{rk4_wall / wall:.3g}"
        )
    print(f"   the whole {len(ADAPTIVE_SPEEDS)}-point sweep, wall s:")
    for name, wall in walls.items():
        print(f"   {name:46s} {wall:7.2f} s")


if __name__ == "__main__":
    main()
