"""Work-precision of the integrators on the reduced model: error against wall time and evaluations.

Run:  .venv/bin/python benchmarks/work_precision.py [--quick] [--out docs/figures/work-precision.png]

Measured in one run, on one core (best of a few repeats for our kernels, compiled before timing):
RK4 at several dt (on the stick law down to dt = 1e-7, to measure rather than extrapolate how far it
gets), dopri5 and dop853 (`integration.adaptive`) at several tolerances, and scipy's solve_ivp RK45,
DOP853 and LSODA on the same right-hand side; on the stick law with events (`run_scipy_events`: the
field of each pad's frozen mode, terminal events on |v_r| - v_stick and |s_req| - 1 of each pad, the
modes decided past each event, a restart there), which is what scipy can do: it locates a sign
change of an event function only between its steps. Each scipy run has a wall-time budget. Four
cases: tanh v = 1, stick v = 1, smooth sliding v = 2, braking from v = 2 through the disc's stop.
The error of a run is the largest error of the pads' x and x' at t_end, each divided by its peak
over the reference trace (`MOTION`); the reference is dop853 at rtol 1e-13, checked against dopri5
at 1e-13 and against the Richardson extrapolation of RK4 (order 4 on the smooth cases, 1 on the
stick law, which RK4 steps across). Prints the table, the speed-up at equal error (1e-8,
interpolated in log-log), the fitted orders (error against evaluations), the stick law's period at v
= 1 against the dt -> 0 limit of RK4, and writes the figure. `fd_study` (on by default, ``--no-fd``
leaves it out; ``--only fd`` runs it alone) measures the adaptive pairs on the FD disc against RK4 at
several dt and scipy's RK45 and DOP853 on the same FD right-hand side, error against wall time and
evaluations. ``--only tanh-ab`` measures the tanh law's RK4 / dop853 ratio at 1e-8 robustly (`tanh_ab`:
interleaved rounds, best of each; run it pinned, ``taskset -c 1``); ``--only period`` the stick
law's period alone."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from stickslip.model.description.friction import LAW_CODES, STICK  # noqa: E402
from stickslip.model.description.params import Params  # noqa: E402
from stickslip.model.integration.adaptive import frozen_rhs  # noqa: E402
from stickslip.model.integration.modes import (  # noqa: E402
    MODE_L,
    MODE_U,
    STUCK,
    code_mode,
    frozen_derivs,
    frozen_kinematics,
    frozen_pack,
    region,
)
from stickslip.model.integration.sections import crossings  # noqa: E402
from stickslip.model.integration.simulate import simulate  # noqa: E402
from stickslip.model.systems.build import build  # noqa: E402
from stickslip.model.systems.layout import AUX_NAMES, IX, N_DOF, N_STATE  # noqa: E402
from stickslip.model.systems.reduced import DECEL, T_REF, V0  # noqa: E402

T_END = 10.0
CASES = {
    "tanh v = 1": {"friction": "tanh", "v": 1.0},
    "stick v = 1": {"friction": "stick", "v": 1.0},
    "smooth v = 2": {"friction": "stick", "v": 2.0},
    "braking from v = 2": {"friction": "stick", "v": 2.0, "decel": -0.4},  # stops at t = 5
}
RK4_DT = (5e-4, 2.5e-4, 1e-4, 5e-5, 2.5e-5, 1e-5, 5e-6, 2e-6, 1e-6)
#: On the stick law's cases RK4 also runs these (first order there: it never reaches 1e-8 in a
#: reasonable time, 2e9 steps; these measure how far it gets in 1e8).
RK4_DT_STICK = (5e-7, 2e-7, 1e-7)
TOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12)
SCIPY = ("RK45", "DOP853", "LSODA")
SCIPY_BUDGET_S = 20.0
TARGET = 1e-8  # the error at which speed-ups are compared
REF_TOL = 1e-13


def run_ours(params: Params, integrator: str, tol: float | None, repeats: int = 3) -> dict:
    """Best wall time of ``repeats`` runs (no trace kept), its state at t_end and its counts."""
    kwargs = {} if tol is None else {"rtol": tol, "atol": tol * 1e-2}
    best, res = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = simulate(params, integrator=integrator, keep_trace=False, sample_every=1000, **kwargs)
        best = min(best, time.perf_counter() - t0)
    assert res is not None and res.ok, res.message if res else "no run"
    return {"wall": best, "evals": res.stats["rhs_evals"], "state": res.final_state, "stats": res.stats}


_XD = N_DOF + IX  # x_u' (x_l' at _XD + 1)
_S = [len(AUX_NAMES) * pad + AUX_NAMES.index("s") for pad in (0, 1)]  # s (s_req when STUCK) per pad
NUDGE = 1e-10  # past an event, in the old modes (an Euler step: its error 1e-20), before deciding


def run_scipy_events(params: Params, method: str, tol: float) -> dict | None:
    """solve_ivp on the stick law as scipy can do it: the field of each pad's frozen mode
    (`adaptive.frozen_rhs`), terminal events on each pad's |v_r| - v_stick (the band) and
    |s_req| - 1 (stick and slip inside it), the modes decided (`modes.region`) a NUDGE past each
    event, and a restart there; the disc's stop under braking ends a segment. None past the budget."""
    from scipy.integrate import solve_ivp

    system = build(params)
    law = LAW_CODES[params.friction]
    par = frozen_pack(system.par, law)
    stuck = par.copy()
    stuck[MODE_U] = stuck[MODE_L] = STUCK
    v_stick, deadline = params.v_stick, time.perf_counter() + SCIPY_BUDGET_S
    k = np.empty((1, N_STATE))

    def f(t: float, y: np.ndarray) -> np.ndarray:
        if time.perf_counter() > deadline:
            raise TimeoutError
        frozen_rhs(t, y, par, k, 0)
        return k[0].copy()

    def band(pad: int):  # type: ignore[no-untyped-def]
        def g(t: float, y: np.ndarray) -> float:
            return abs(frozen_kinematics(t, par)[0] - y[_XD + pad]) - v_stick

        g.terminal = True  # type: ignore[attr-defined]
        return g

    def clip(pad: int):  # type: ignore[no-untyped-def]
        def g(t: float, y: np.ndarray) -> float:
            return abs(frozen_derivs(tuple(y), stuck, frozen_kinematics(t, stuck))[1][_S[pad]]) - 1.0

        g.terminal = True  # type: ignore[attr-defined]
        return g

    events = [band(0), band(1), clip(0), clip(1)]
    stops = [params.t_end]
    if par[DECEL] < 0.0 and 0.0 < par[T_REF] - par[V0] / par[DECEL] < params.t_end:
        stops.insert(0, par[T_REF] - par[V0] / par[DECEL])
    t, y, nfev, n_events = 0.0, system.initial_state().astype(float), 0, 0
    t0 = time.perf_counter()
    try:
        for t_stop in stops:
            while t < t_stop:
                cu, cl, _ = region(t, y, par, law, v_stick)
                par[MODE_U], par[MODE_L] = code_mode(cu), code_mode(cl)
                sol = solve_ivp(f, (t, t_stop), y, method=method, rtol=tol, atol=tol * 1e-2, events=events)
                nfev += int(sol.nfev)
                t, y = float(sol.t[-1]), sol.y[:, -1].copy()
                if sol.status == 1:  # an event: past it in the old modes; the next segment decides
                    n_events += 1
                    y, t = y + NUDGE * f(t, y), t + NUDGE
                elif sol.status != 0:
                    raise RuntimeError(sol.message)
    except TimeoutError:
        return None
    return {"wall": time.perf_counter() - t0, "evals": nfev, "state": y, "ok": True, "events": n_events}


def run_scipy(params: Params, method: str, tol: float) -> dict | None:
    """solve_ivp on the system's field (the stick law with events: `run_scipy_events`); None past
    the budget."""
    from scipy.integrate import solve_ivp

    if params.model == "reduced" and LAW_CODES[params.friction] == STICK:
        return run_scipy_events(params, method, tol)
    system = build(params)
    par, deadline = system.par, time.perf_counter() + SCIPY_BUDGET_S

    class Late(Exception):
        pass

    def f(t: float, y: np.ndarray) -> np.ndarray:
        if time.perf_counter() > deadline:
            raise Late
        return system.derivative(t, y, par)

    t0 = time.perf_counter()
    try:
        sol = solve_ivp(
            f, (0.0, params.t_end), system.initial_state(), method=method, rtol=tol, atol=tol * 1e-2
        )
    except Late:
        return None
    return {
        "wall": time.perf_counter() - t0,
        "evals": int(sol.nfev),
        "state": sol.y[:, -1],
        "ok": sol.success,
    }


#: The entries the error is taken over: the pads' tangential motion x and x' (the stick-slip; the
#: fast, lightly loaded y, phi and M modes carry noise at ~1e-9 of their peaks in every method
#: below rtol 1e-10, the two references included, measured: a floor, not the integrators' error).
MOTION = [IX, IX + 1, N_DOF + IX, N_DOF + IX + 1]


def error(state: np.ndarray, ref: np.ndarray, scale: np.ndarray) -> float:
    """The largest error of the pads' x and x' at t_end, each relative to its peak over the run."""
    return float(np.max(np.abs(state[MOTION] - ref[MOTION]) / scale[MOTION]))


def extrapolated(points: list[tuple[float, float]], target: float) -> float:
    """The cost at ``target`` from the power law through the three smallest errors (NaN if fewer)."""
    pts = sorted((e, c) for e, c in points if e > 0 and np.isfinite(e))[:3]
    if len(pts) < 2:
        return float("nan")
    slope, icpt = np.polyfit(np.log([p[0] for p in pts]), np.log([p[1] for p in pts]), 1)
    return float(np.exp(icpt + slope * np.log(target)))


def at_error(points: list[tuple[float, float]], target: float) -> float:
    """The cost at ``target`` error, interpolated in log-log over (error, cost) points (NaN outside)."""
    pts = sorted((e, c) for e, c in points if e > 0 and np.isfinite(e))
    if not pts or not pts[0][0] <= target <= pts[-1][0]:
        return float("nan")
    e, c = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    return float(np.exp(np.interp(np.log(target), e, c)))


def fitted_order(points: list[tuple[float, float]], lo: float = 1e-11, hi: float = 1e-4) -> float:
    """-slope of log(error) against log(evaluations) over the points with error in [lo, hi]."""
    pts = [(e, n) for e, n in points if lo <= e <= hi]
    if len(pts) < 3:
        return float("nan")
    slope = np.polyfit(np.log([p[1] for p in pts]), np.log([p[0] for p in pts]), 1)[0]
    return float(-slope)


def study(name: str, values: dict, quick: bool) -> dict:
    base = Params({**values, "t_end": T_END})
    ref_run = simulate(base, integrator="dop853", rtol=REF_TOL, atol=REF_TOL * 1e-2, sample_every=10)
    ref, scale = ref_run.final_state, np.maximum(np.abs(ref_run.trace[:, 1:15]).max(axis=0), 1e-300)
    check5 = simulate(base, integrator="dopri5", rtol=REF_TOL, atol=REF_TOL * 1e-2, keep_trace=False)
    rows: dict[str, list] = {}
    dts = RK4_DT[2:6] if quick else RK4_DT + (RK4_DT_STICK if name.startswith(("stick", "braking")) else ())
    states = {}
    for dt in dts:
        if dt < 1e-6:  # 2e7 .. 1e8 steps (the Params' dt floor is checked there too)
            print(f"  {name}: RK4 dt={dt:g} ({T_END / dt:.2g} steps) ...", flush=True)
        r = run_ours(base.with_(dt=dt), "rk4", None, repeats=1 if dt < 2e-5 else 3)
        rows.setdefault("rk4", []).append(
            (f"dt={dt:g}", error(r["state"], ref, scale), r["wall"], r["evals"])
        )
        states[dt] = r["state"]
    ratio = dts[-2] / dts[-1]
    p = 1 if values["friction"] == "stick" and name.startswith("stick") else 4
    richardson = states[dts[-1]] + (states[dts[-1]] - states[dts[-2]]) / (ratio**p - 1)
    tols = TOLS[::2] if quick else TOLS
    for integ in ("dopri5", "dop853"):
        for tol in tols:
            r = run_ours(base, integ, tol)
            rows.setdefault(integ, []).append(
                (f"rtol={tol:g}", error(r["state"], ref, scale), r["wall"], r["evals"])
            )
    for method in SCIPY:
        for tol in tols[: 5 if quick else None]:
            s = run_scipy(base, method, tol)
            if s is None:
                print(
                    f"  {name}: scipy {method} rtol={tol:g}: over {SCIPY_BUDGET_S:g} s, skipped", flush=True
                )
                break
            rows.setdefault(f"scipy {method}", []).append(
                (f"rtol={tol:g}", error(s["state"], ref, scale), s["wall"], s["evals"])
            )
    return {
        "rows": rows,
        "ref_vs_dopri5": error(check5.final_state, ref, scale),
        "ref_vs_richardson": error(richardson, ref, scale),
        "richardson_order": p,
        "ref_stats": ref_run.stats,
    }


#: The FD disc's study: p = 50 (the default), the tanh law at v = 1 (smooth: a fair field for any
#: method), the pads' x and x' at T_FD (their entries in the FD state: x_u, x_l, xd_u, xd_l).
T_FD = 10.0
FD_MOTION = [0, 1, 6, 7]
FD_DT = (2.5e-4, 1e-4, 5e-5, 2.5e-5, 1.25e-5)
FD_TOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11)
FD_TARGETS = (1e-6, 1e-8)


def fd_study(quick: bool) -> dict:
    """The adaptive pairs on the FD disc (`integration.adaptive.FD`) against RK4 at FD_DT (our
    compiled chunk) and scipy's RK45 and DOP853 on the same FD right-hand side (`system.derivative`):
    error against wall time and evaluations. Reference: RK4's Richardson extrapolation (order 4) from
    its two finest runs, checked against dop853 at rtol 1e-13 and scipy DOP853 at rtol 1e-12."""
    base = Params({"model": "fd", "friction": "tanh", "v": 1.0, "t_end": T_FD})
    trace = simulate(base, sample_every=10).trace
    scale = np.maximum(np.abs(trace[:, 1:15]).max(axis=0), 1e-300)
    scale = np.array([scale[0], scale[1], scale[7], scale[8]])  # x_u, x_l, xd_u, xd_l in CHANNELS
    rows: dict[str, list] = {}
    states = {}
    dts = FD_DT[1:4] if quick else FD_DT
    for dt in dts:
        r = run_ours(base.with_(dt=dt), "rk4", None, repeats=1 if dt < 5e-5 else 3)
        states[dt] = r["state"]
        rows.setdefault("rk4", []).append((f"dt={dt:g}", r["state"], r["wall"], r["evals"]))
    for integ in ("dopri5", "dop853"):
        for tol in FD_TOLS[::2] if quick else FD_TOLS:
            r = run_ours(base, integ, tol)
            rows.setdefault(integ, []).append((f"rtol={tol:g}", r["state"], r["wall"], r["evals"]))
    ref = states[dts[-1]] + (states[dts[-1]] - states[dts[-2]]) / ((dts[-2] / dts[-1]) ** 4 - 1)

    def err(state: np.ndarray) -> float:
        return float(np.max(np.abs(state[FD_MOTION] - ref[FD_MOTION]) / scale))

    rows = {m: [(lab, err(st), w, n) for lab, st, w, n in pts] for m, pts in rows.items()}
    tight = run_ours(base, "dop853", REF_TOL, repeats=1)
    check = run_scipy(base, "DOP853", 1e-12)
    for method in ("RK45", "DOP853"):
        for tol in (1e-4, 1e-6, 1e-8, 1e-10)[: 2 if quick else None]:
            sres = run_scipy(base, method, tol)
            if sres is None:
                print(f"  FD: scipy {method} rtol={tol:g}: over {SCIPY_BUDGET_S:g} s, skipped", flush=True)
                break
            rows.setdefault(f"scipy {method}", []).append((f"rtol={tol:g}", err(sres["state"]), sres["wall"],
                                                            sres["evals"]))  # fmt: skip
    return {
        "rows": rows,
        "ref_vs_dop853": err(tight["state"]),
        "ref_vs_scipy_dop853": err(check["state"]) if check else float("nan"),
        "tight_stats": tight["stats"],
    }


def print_rows(rows: dict) -> None:
    """One line per method and setting: its error, wall seconds and right-hand-side evaluations."""
    for method, pts in rows.items():
        for label, err, wall, evals in pts:
            print(f"  {method:14s} {label:12s} {err:9.2e} {wall:9.4f} {evals:10,d}")


def fd_report(fd: dict) -> None:
    """Print the FD study's reference check, its table and, at each of FD_TARGETS, every method's
    wall and evaluations (interpolated in log-log) and their ratio to dop853's."""
    print(f"  reference (RK4 Richardson) - dop853 rtol {REF_TOL:g}: {fd['ref_vs_dop853']:.2e}, "
          f"- scipy DOP853 rtol 1e-12: {fd['ref_vs_scipy_dop853']:.2e}")  # fmt: skip
    print(f"  dop853 at rtol {REF_TOL:g}: {fd['tight_stats']}")
    print_rows(fd["rows"])
    for target in FD_TARGETS:
        wall = {m: at_error([(p[1], p[2]) for p in pts], target) for m, pts in fd["rows"].items()}
        ev = {m: at_error([(p[1], p[3]) for p in pts], target) for m, pts in fd["rows"].items()}
        print(f"  at error {target:g}:")
        for m in fd["rows"]:
            print(f"    {m:14s} wall {wall[m]:9.4f} s ({wall[m] / wall['dop853']:6.3g}x dop853's), "
                  f"evaluations {ev[m]:11,.0f} ({ev[m] / ev['dop853']:6.3g}x)")  # fmt: skip


PERIOD_EVERY = 10  # dt per row of the period's timed runs


def stick_period(quick: bool) -> dict:
    """The stick law's period at v = 1 on its cycle (t in [60, 65]) by dop853 against rtol, and its
    wall time; the section is the downward crossing of x_u through its mid-range, located on the
    cubic Hermite between rows (`sections.crossings`). The timed runs write a row every 1e-3
    (`PERIOD_EVERY` dt): their crossings are good to ~1e-12 (the reference's own period from rows
    every 1e-3 and every 1e-4 agree to 2e-13); rows every 1e-4 put 0.3-0.5 s of row writing into
    each 65-unit run."""
    base = Params({"friction": "stick", "v": 1.0, "t_end": 65.0})
    out: dict = {"rows": []}
    ref = simulate(base, integrator="dop853", rtol=REF_TOL, atol=REF_TOL * 1e-2, sample_every=1)
    late = ref["t"] > 60.0
    level = 0.5 * (ref["x_u"][late].max() + ref["x_u"][late].min())

    def per(res) -> float:  # type: ignore[no-untyped-def]
        c = crossings(res["t"], res["x_u"], res["xd_u"], level)
        return float(c[-1] - c[-2])

    out["reference"] = per(ref)
    for tol in TOLS[::2] if quick else TOLS:
        t0 = time.perf_counter()
        r = simulate(base, integrator="dop853", rtol=tol, atol=tol * 1e-2, sample_every=PERIOD_EVERY)
        wall = time.perf_counter() - t0
        out["rows"].append((tol, per(r), abs(per(r) - out["reference"]), wall, r.stats["rhs_evals"]))
    return out


def period_report(per: dict) -> None:
    print(f"\n== stick law's period at v = 1 (t in [60, 65]), dop853, a row every {PERIOD_EVERY} dt;"
          f" reference {per['reference']:.12f}")  # fmt: skip
    print("   (RK4's dt -> 0 limit from the issue: about 0.3236785)")
    for tol, p, err, wall, evals in per["rows"]:
        print(f"  rtol {tol:8.0e}: period {p:.12f}  error {err:.1e}  wall {wall:.3f} s  evals {evals:,}")


AB_RK4_DT = (8e-5, 6.25e-5, 5e-5, 4e-5)  # each divides T_END (else RK4 ends off t = 10)
AB_TOLS = (3e-8, 1e-8, 3e-9, 1e-9, 3e-10)


def tanh_ab(rounds: int) -> dict:
    """The tanh law at v = 1 near error TARGET, RK4 against dop853, measured robustly: each setting
    run once per round, the rounds interleaved (RK4, dop853, RK4, ... so a drift of the machine's
    speed hits both sides), the best of the rounds kept; the walls at TARGET interpolated in log-log
    between the settings that bracket it. Each dop853 setting is also timed as its kernel alone
    (`AdaptiveStepper.run` on prepared arrays: the cost of `simulate`'s Python around it is the
    difference) and without any trace row (the cost of the dense-output sampling)."""
    from stickslip.model.integration.adaptive import AdaptiveStepper

    base = Params({"friction": "tanh", "v": 1.0, "t_end": T_END})
    ref_run = simulate(base, integrator="dop853", rtol=REF_TOL, atol=REF_TOL * 1e-2, sample_every=10)
    ref, scale = ref_run.final_state, np.maximum(np.abs(ref_run.trace[:, 1:15]).max(axis=0), 1e-300)
    system = build(base)
    sample_t = np.arange(1, 101) * 0.1  # simulate's rows at sample_every = 1000
    none_t = np.empty(0)

    def kernel_run(tol: float, times: np.ndarray) -> float:
        stepper = AdaptiveStepper(system, "dop853", tol, tol * 1e-2)
        state, par = system.initial_state(), system.with_speed_law(base.v, base.decel, 0.0, 0.0)
        t0 = time.perf_counter()
        stepper.run(state, par, base.friction, 0.0, T_END, times)
        return time.perf_counter() - t0

    settings = [("rk4", dt) for dt in AB_RK4_DT] + [("dop853", tol) for tol in AB_TOLS]
    best: dict = {k: np.inf for k in settings}
    best_kernel: dict = {tol: np.inf for tol in AB_TOLS}
    best_bare: dict = {tol: np.inf for tol in AB_TOLS}
    errs, evals = {}, {}
    load0 = os.getloadavg()
    for _ in range(rounds):
        for method, x in settings:
            params, kw = (base.with_(dt=x), {}) if method == "rk4" else (base, {"rtol": x, "atol": x * 1e-2})
            t0 = time.perf_counter()
            r = simulate(params, integrator=method, keep_trace=False, sample_every=1000, **kw)
            best[method, x] = min(best[method, x], time.perf_counter() - t0)
            errs[method, x], evals[method, x] = error(r.final_state, ref, scale), r.stats["rhs_evals"]
            if method == "dop853":
                best_kernel[x] = min(best_kernel[x], kernel_run(x, sample_t))
                best_bare[x] = min(best_bare[x], kernel_run(x, none_t))
    load1 = os.getloadavg()

    def at(method: str, costs: dict) -> float:
        return at_error([(errs[method, x], costs[x]) for m, x in settings if m == method], TARGET)

    walls = {m: at(m, {x: best[m, x] for mm, x in settings if mm == m}) for m in ("rk4", "dop853")}
    kernel = at("dop853", best_kernel)
    bare = at("dop853", best_bare)
    ev = {m: at(m, {x: evals[m, x] for mm, x in settings if mm == m}) for m in ("rk4", "dop853")}
    return {"settings": settings, "best": best, "errs": errs, "evals": evals, "walls": walls,
            "kernel": kernel, "bare": bare, "best_kernel": best_kernel, "best_bare": best_bare,
            "ev": ev, "load": (load0, load1), "rounds": rounds}  # fmt: skip


def tanh_ab_report(ab: dict) -> None:
    (l0, l1) = ab["load"]
    print(f"\n== tanh v = 1, state at t = {T_END:g}: RK4 against dop853 near error {TARGET:g}, best of "
          f"{ab['rounds']} interleaved rounds; load average {l0[0]:.1f} / {l0[1]:.1f} before, "
          f"{l1[0]:.1f} / {l1[1]:.1f} after (1 / 5 min); CPUs {sorted(os.sched_getaffinity(0))}")  # fmt: skip
    for method, x in ab["settings"]:
        extra, key = "", (method, x)
        if method == "dop853":
            kern, bare = ab["best_kernel"][x] * 1e3, ab["best_bare"][x] * 1e3
            extra = f"  kernel {kern:7.3f} ms, no rows {bare:7.3f} ms"
        print(f"  {method:7s} {x:8.1e}  error {ab['errs'][key]:9.2e}  wall {ab['best'][key] * 1e3:8.3f} ms"
              f"  evals {ab['evals'][key]:9,d}{extra}")  # fmt: skip
    w, ev = ab["walls"], ab["ev"]
    print(f"  at {TARGET:g}: RK4 {w['rk4'] * 1e3:.2f} ms, dop853 {w['dop853'] * 1e3:.3f} ms (simulate), "
          f"{ab['kernel'] * 1e3:.3f} ms (its kernel), "
          f"{ab['bare'] * 1e3:.3f} ms (the kernel, no rows)")  # fmt: skip
    print(f"  RK4 / dop853: wall {w['rk4'] / w['dop853']:.1f}x (simulate against simulate), "
          f"{w['rk4'] / ab['kernel']:.1f}x against the kernel alone; "
          f"evaluations {ev['rk4'] / ev['dop853']:.1f}x")  # fmt: skip


def figure(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(results), figsize=(4.2 * len(results), 7.5), squeeze=False)
    style = {"rk4": "k-o", "dopri5": "C0-s", "dop853": "C3-D", "scipy RK45": "C0:^", "scipy DOP853": "C3:v",
             "scipy LSODA": "C2:x"}  # fmt: skip
    for col, (name, res) in enumerate(results.items()):
        for method, pts in res["rows"].items():
            err = np.array([p[1] for p in pts])
            for row, k in ((0, 2), (1, 3)):
                axes[row, col].loglog([p[k] for p in pts], err, style[method], ms=4, label=method)
        axes[0, col].set_title(f"{name}, state at t = {T_END:g}")
        axes[0, col].set_xlabel("wall time of the run [s]")
        axes[1, col].set_xlabel("right-hand-side evaluations")
        for row in (0, 1):
            axes[row, col].set_ylabel("error of x, x' at t_end (relative to peak)")
            axes[row, col].axhline(TARGET, color="0.6", lw=0.8, ls="--")
            axes[row, col].grid(True, which="major", alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Work-precision, reduced model (benchmarks/work_precision.py); dashed: 1e-8")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer points (a smoke test)")
    ap.add_argument("--out", type=Path, default=ROOT / "docs/figures/work-precision.png")
    ap.add_argument("--json", type=Path, default=None, help="also write the numbers as JSON")
    ap.add_argument("--no-fd", action="store_true", help="leave out the FD disc's study")
    ap.add_argument("--only", choices=("fd", "tanh-ab", "period"), help="run one study alone")
    ap.add_argument("--rounds", type=int, default=15, help="rounds of the tanh A/B (--only tanh-ab)")
    args = ap.parse_args()
    for integ in ("rk4", "dopri5", "dop853"):  # compile (or load) before anything is timed
        simulate(Params({"t_end": 0.01}), integrator=integ)
        if args.only not in ("tanh-ab", "period") and not args.no_fd:
            simulate(Params({"t_end": 0.01, "model": "fd", "friction": "tanh"}), integrator=integ)
    if args.only == "tanh-ab":
        tanh_ab_report(tanh_ab(args.rounds))
        return
    if args.only == "period":
        period_report(stick_period(args.quick))
        return
    if args.only == "fd":
        run_scipy(Params({"t_end": 0.01, "model": "fd", "friction": "tanh"}), "RK45", 1e-6)
        t0 = time.perf_counter()
        fd = fd_study(args.quick)
        print(f"== FD disc, p = 50, tanh law, v = 1, state at t = {T_FD:g} (measured in "
              f"{time.perf_counter() - t0:.0f} s, load average {os.getloadavg()[0]:.1f} after)")  # fmt: skip
        fd_report(fd)
        return
    for friction in ("tanh", "stick"):  # scipy's paths too: the frozen field and events compile on first call
        run_scipy(Params({"t_end": 0.01, "friction": friction}), "RK45", 1e-6)
    run_scipy(Params({"t_end": 0.01, "model": "fd", "friction": "tanh"}), "RK45", 1e-6)
    results = {}
    for name, values in CASES.items():
        t0 = time.perf_counter()
        res = results[name] = study(name, values, args.quick)
        print(f"\n== {name} (t_end = {T_END:g}; measured in {time.perf_counter() - t0:.0f} s)")
        print(f"  reference dop853 rtol {REF_TOL:g}: {res['ref_stats']}")
        print(f"  reference - dopri5 rtol {REF_TOL:g}: {res['ref_vs_dopri5']:.2e}; reference - Richardson "
              f"of RK4 (order {res['richardson_order']}): {res['ref_vs_richardson']:.2e}")  # fmt: skip
        print(f"  {'method':14s} {'setting':12s} {'error':>9s} {'wall s':>9s} {'evals':>10s}")
        print_rows(res["rows"])
        walls = {m: at_error([(p[1], p[2]) for p in pts], TARGET) for m, pts in res["rows"].items()}
        evals = {m: at_error([(p[1], p[3]) for p in pts], TARGET) for m, pts in res["rows"].items()}
        for m, pts in res["rows"].items():
            how = "measured"
            if not np.isfinite(walls[m]):  # RK4 on the stick law never gets there: its power law
                walls[m] = extrapolated([(p[1], p[2]) for p in pts], TARGET)
                evals[m] = extrapolated([(p[1], p[3]) for p in pts], TARGET)
                how = "EXTRAPOLATED from its three best points"
            if m != "dop853":
                print(f"  at error {TARGET:g}: {m} / dop853 wall {walls[m] / walls['dop853']:.3g}x, "
                      f"evals {evals[m] / evals['dop853']:.3g}x ({how})")  # fmt: skip
        rk4_best = min(res["rows"]["rk4"], key=lambda p: p[1])  # measured: RK4's best, and dop853 there
        at_best = at_error([(p[1], p[2]) for p in res["rows"]["dop853"]], rk4_best[1])
        res["rk4_best"] = {"setting": rk4_best[0], "error": rk4_best[1], "wall": rk4_best[2],
                           "dop853_wall_there": at_best}  # fmt: skip
        print(f"  RK4's best, {rk4_best[0]}: error {rk4_best[1]:.2e} in {rk4_best[2]:.3g} s; dop853 at that "
              f"error {at_best:.3g} s: {rk4_best[2] / at_best:.3g}x (both measured)")  # fmt: skip
        orders = {m: fitted_order([(p[1], p[3]) for p in pts]) for m, pts in res["rows"].items()}
        print("  fitted order (error vs evaluations, errors in [1e-11, 1e-4]): "
              + ", ".join(f"{m} {o:.2f}" for m, o in orders.items()))  # fmt: skip
        res["speedup_wall"], res["speedup_evals"], res["orders"] = walls, evals, orders
    per = stick_period(args.quick)
    period_report(per)
    fd = None
    if not args.no_fd:
        t0 = time.perf_counter()
        fd = fd_study(args.quick)
        print(f"\n== FD disc, p = 50, tanh law, v = 1, state at t = {T_FD:g} (measured in "
              f"{time.perf_counter() - t0:.0f} s)")  # fmt: skip
        fd_report(fd)
    figure(results, args.out)
    print(f"\nfigure: {args.out}")
    if args.json:
        clean = {k: {kk: vv for kk, vv in v.items() if kk != "ref_stats"} for k, v in results.items()}
        args.json.write_text(json.dumps({"cases": clean, "period": per, "fd": fd}, indent=1, default=str))


if __name__ == "__main__":
    main()
