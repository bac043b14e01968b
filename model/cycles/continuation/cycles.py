"""The stick-slip limit cycles of the reduced model, continued in the disc speed v (issue 14).

The flow is the project's RK4 on the reduced model (Eqs. 4, 9) with the contact frozen at sigma = 0
(`floquet.frozen_par`: autonomous, as in the linear analysis), run as ensemble lanes
(`ensemble.lanes.run_lanes`). `PeriodMap` restricts it to the pads' symmetric subspace Fix(S)
(`continuation.symmetry`): u -> E^T phi_T(E u), E an orthonormal basis of Fix(S). The generic
shooting and pseudo-arclength continuation of `continuation.shooting` run on that map; the
antisymmetric multipliers come from the full 14 x 14 monodromy at each converged orbit.
`continue_cycles` starts at the Hopf point (and / or from a simulated cycle), follows the branch
round the fold, locates the Hopf, grazing (min v_r of the upper pad = 0) and fold speeds, and
returns a `Diagram`; `cycle_trace` gives one period of an orbit as trace rows.
With an adaptive ``integrator`` (dopri5, dop853) the map is `period_map.EventPeriodMap` instead: the
event-driven flow, the stick law's switches located per lane, so Newton closes the true flow's
orbit; the stick law's monodromy there is built from segments between the orbit's located switches
with saltation matrices (`continuation.segments`, "segments"), the tanh law's is the map's central
differences ("located").
docs/continuation.md says what is continued and what is approximated.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace

import numpy as np

from stickslip.model.cycles.continuation import saltation, segments
from stickslip.model.cycles.continuation import shooting as sh
from stickslip.model.cycles.continuation.diagram import Branch, CyclePoint, Diagram
from stickslip.model.cycles.continuation.hopf import Hopf, hopf_point
from stickslip.model.cycles.continuation.period_map import EventPeriodMap, PeriodMap, make_period_map
from stickslip.model.cycles.continuation.ranges import LAW_INTEGRATOR
from stickslip.model.cycles.continuation.symmetry import from_upper, split
from stickslip.model.description.params import ParamError, Params
from stickslip.model.ensemble.lanes import run_lanes
from stickslip.model.integration.tolerances import SHOOTING_ATOL, SHOOTING_RTOL
from stickslip.model.systems.layout import CH, IX, N_DOF, N_STATE
from stickslip.model.systems.states import equilibrium_state

LAWS = ("tanh", "stick")
STARTS = ("hopf", "simulation", "both")
#: The amplitude (scaled: a share of the grazing cycle's, `scales`) below which a branch coming
#: back down to the Hopf point stops, and a turning point counts as the Hopf point's, not a fold.
HOPF_END = 0.3
T_SETTLE = 100.0
SIM_BELOW_HOPF = 0.95  # the default simulated start: params.v if below this share of the Hopf speed
SCALE_FLOOR = 1e-3  # the smallest scale of an entry, as a share of the pads' x (or x')
_XD_U, _VR_U, _STICK_U, _X_U = CH["xd_u"], CH["vr_u"], CH["stick_u"], CH["x_u"]
SETTINGS = sh.Settings(tol=1e-9, max_newton=8, fd_rel=1e-6, fd_lam=1e-6, ds=0.1, ds_min=1e-5, ds_max=0.6)
#: On the event-driven map the central differences step 1e-5 of each entry's scale: each lane is its
#: own adaptive run, and 10x the step is 10x less of its step-sequence noise (`tolerances.SHOOTING_RTOL`).
EVENT_SETTINGS = replace(SETTINGS, fd_rel=1e-5)
#: How the monodromy is found, by (law, on the RK4 map): the Diagram's meta "approximated".
MONODROMY_HOW = {
    ("tanh", True): "of the RK4 map",
    ("stick", True): "stick law: of segments between located band events, with saltation matrices",
    ("tanh", False): "of the event-driven flow",
    ("stick", False): "of segments in frozen modes between the event-driven flow's located switches, with "
    "saltation matrices",
}


def scales(pmap: PeriodMap, hopf: Hopf) -> np.ndarray:
    """Per-entry scales of Fix(S) coordinates: the Hopf mode's shape with the pads' slip-velocity
    amplitude equal to v (the size of the cycle that grazes); each position at least SCALE_FLOOR
    of x's, each velocity at least SCALE_FLOOR of x''s (y and phi barely move in Fix(S))."""
    q = np.abs(hopf.q)
    n_pos = pmap.e_sym.shape[1] // 2  # bases: positions, then velocities, x first in each
    s = q * (math.sqrt(2.0) * hopf.v / q[n_pos + IX])
    s[:n_pos] = np.maximum(s[:n_pos], SCALE_FLOOR * s[IX])
    s[n_pos:] = np.maximum(s[n_pos:], SCALE_FLOOR * s[n_pos + IX])
    return s


def range_scales(pmap: PeriodMap, states: np.ndarray) -> np.ndarray:
    """Per-entry scales of Fix(S) coordinates from a traced cycle (rows of Fix(S) states): each
    entry's range, floored as in `scales`."""
    s = np.ptp(states, axis=0)
    n_pos = pmap.e_sym.shape[1] // 2
    s[:n_pos] = np.maximum(s[:n_pos], SCALE_FLOOR * s[IX])
    s[n_pos:] = np.maximum(s[n_pos:], SCALE_FLOOR * s[n_pos + IX])
    return s


@dataclass(frozen=True)
class CycleProblem:
    """The stick-slip shooting problem of one law: the period map on Fix(S), its scales, the Hopf point."""

    params: Params
    pmap: PeriodMap
    hopf: Hopf | None  # None where the problem was set up at one speed (`floquet`)
    problem: sh.Problem  # on Fix(S)
    full: sh.Problem  # on the 14-state (for the antisymmetric multipliers)
    settings: sh.Settings = SETTINGS  # EVENT_SETTINGS on the event-driven map


def cycle_problem(params: Params, law: str, v_min: float, v_max: float, integrator: str = "rk4",
                  rtol: float = SHOOTING_RTOL, atol: float = SHOOTING_ATOL) -> CycleProblem:  # fmt: skip
    """The shooting problem for ``law`` (params' regularisation kept) on [v_min, v_max], on the
    period map of ``integrator`` (`period_map.make_period_map`)."""
    if law not in LAWS:
        raise ParamError(f"law={law!r}: the continuation shoots with one of {', '.join(LAWS)}")
    if not 0.0 < v_min < v_max:
        raise ParamError(f"v_min={v_min:g}, v_max={v_max:g}: need 0 < v_min < v_max")
    if params.model != "reduced":
        raise ParamError(
            f"model={params.model}: the continuation shoots on the reduced model only (Eqs. 4, 9)"
        )
    pmap = make_period_map(params.with_(friction=law, decel=0.0), integrator, rtol, atol)
    hopf = hopf_point(pmap, v_min, v_max)
    return problem_with(pmap, hopf, scales(pmap, hopf))


def problem_with(pmap: PeriodMap, hopf: Hopf | None, scale: np.ndarray) -> CycleProblem:
    """The shooting problems on Fix(S) and on the 14-state for these Fix(S) scales."""
    full_scale = np.abs(pmap.e_sym) @ scale / math.sqrt(2.0)
    disc = full_scale == 0.0
    full_scale[disc] = 1e-3 * np.max(full_scale[IX : IX + 2])  # the disc: not in Fix(S); a small scale
    problem = sh.Problem(pmap, pmap.field, scale, section=pmap.e_sym.shape[1] // 2 + IX)  # x' = 0
    full = sh.Problem(pmap.full, pmap.field_full, full_scale)
    settings = EVENT_SETTINGS if isinstance(pmap, EventPeriodMap) else SETTINGS
    return CycleProblem(pmap.params, pmap, hopf, problem, full, settings)


def hopf_of(cp: CycleProblem) -> Hopf:
    """The problem's Hopf point (one set up by `cycle_problem` has one)."""
    if cp.hopf is None:
        raise ValueError("this cycle problem was set up at one speed: it has no Hopf point")
    return cp.hopf


def cycle_trace(params: Params, point: CyclePoint, law: str = "tanh", samples: int = 400,
                integrator: str = "rk4", rtol: float = SHOOTING_RTOL,
                atol: float = SHOOTING_ATOL) -> np.ndarray:  # fmt: skip
    """One period of the orbit through ``point.state`` as trace rows (`layout.CHANNELS`, t from 0):
    samples + 1 rows of the frozen-contact reduced model under ``law``, by the map the point was
    shot on (`period_map.make_period_map`)."""
    if samples < 2:
        raise ParamError(f"samples={samples}: need at least 2 per period")
    p = params.with_(friction=law, decel=0.0)
    return make_period_map(p, integrator, rtol, atol).trace(point.state, point.period, point.v, samples)


def _measure(cp: CycleProblem, orb: sh.Orbit) -> tuple[np.ndarray, np.ndarray]:
    """The full state on the section and a fine trace of its period (a row every RK4 step)."""
    x = cp.pmap.e_sym @ orb.x
    n = cp.pmap.steps(orb.period)
    return x, cp.pmap.trace(x, orb.period, orb.lam, n)


def graze_value(cp: CycleProblem, step: sh.Step) -> float:
    """min over the cycle of the upper pad's slip speed v_r = v - x_u', less v_stick: zero where the
    cycle grazes the stick band (where the stick law starts to stick and the stick fraction to count)."""
    return float(np.min(_measure(cp, step.orbit)[1][:, _VR_U])) - cp.params.v_stick


def _ordered(m: np.ndarray) -> np.ndarray:
    """Eigenvalues of m, largest modulus first."""
    mu = np.linalg.eigvals(m)
    return mu[np.argsort(-np.abs(mu))]


def split_multipliers(
    cp: CycleProblem, x: np.ndarray, orb: sh.Orbit
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, str]:
    """The full monodromy at the symmetric orbit through x (central differences, 14-state; for the
    stick law on the RK4 map the saltated one of `saltation.monodromy`: the stepped map's derivative
    misses the band's events; on the event-driven map its own central differences, "located", and
    for the stick law there the segments between its located switches, `segments.monodromy`: the
    differences of the whole map straddle the corner where the stuck phase is born) and
    its multipliers split by symmetry: (phi_T(x) - x of the map, the Fix(S) block's multipliers, the
    Fix(-S) block's, how far the full monodromy's own multipliers lie from those of the two blocks,
    how the monodromy was found: `CyclePoint.monodromy`)."""
    mono, how, closure = None, "located" if isinstance(cp.pmap, EventPeriodMap) else "fd", None
    if cp.params.friction == "stick" and isinstance(cp.pmap, EventPeriodMap):
        try:
            seg = segments.monodromy(cp.pmap, x, orb.period, orb.lam, cp.full.scale)
            mono, how, closure = seg.monodromy, "segments", seg.end_kernel - x
        except RuntimeError:  # a switch off the band's edge where the field jumps: the map's differences
            pass
    elif cp.params.friction == "stick":
        try:
            mono = saltation.monodromy(cp.pmap, x, orb.period, orb.lam, cp.full.scale).monodromy
            how = "saltated"
        except RuntimeError:  # an event the stepped trace shows but the located flow does not bracket
            how = "fd-unsaltated"
    if mono is None:
        lin = cp.full.linearise(x, orb.period, orb.lam, cp.settings)
        mono, closure = lin.monodromy, lin.closure
    elif closure is None:  # the stepped map's closure alone (the central differences would be thrown away)
        closure = cp.full.flow(x[None], orb.period, np.array([orb.lam]))[0] - x
    d = np.diag(cp.full.scale)
    sym_block, anti_block, _ = split(np.linalg.solve(d, mono @ d))
    blocks = np.concatenate([np.linalg.eigvals(sym_block), np.linalg.eigvals(anti_block)])
    full = np.linalg.eigvals(mono)
    shift = float(np.max(np.min(np.abs(full[:, None] - blocks[None, :]), axis=1)))
    return closure, _ordered(sym_block), _ordered(anti_block), shift, how


def cycle_point(cp: CycleProblem, orb: sh.Orbit) -> CyclePoint:
    """The reported numbers of one orbit: amplitude, stick fraction, multipliers split by symmetry
    (`split_multipliers`; where that is the plain central difference, "fd" or "located", the
    symmetric ones from the Fix(S) shooting's own monodromy), the residual and the symmetry leak
    (the antisymmetric part of phi_T(x) over the pads' x or x' scale)."""
    x, tr = _measure(cp, orb)
    closure, sym_mu, anti_mu, shift, how = split_multipliers(cp, x, orb)
    if how in ("fd", "located"):  # the Fix(S) shooting's own monodromy (no events to salt, or located)
        sym_mu = _ordered(orb.monodromy)
    kind = np.where(np.arange(N_STATE) < N_DOF, cp.full.scale[IX], cp.full.scale[N_DOF + IX])
    leak = float(np.max(np.abs(cp.pmap.e_anti.T @ closure) / (np.abs(cp.pmap.e_anti.T) @ kind)))
    return CyclePoint(
        v=orb.lam, period=orb.period, x1_min=float(tr[:, _X_U].min()), x1_max=float(tr[:, _X_U].max()),
        stick_fraction=float(np.mean(tr[1:, _STICK_U])), multipliers_sym=sym_mu,
        multipliers_anti=anti_mu, residual=orb.residual, state=x,
        min_slip=float(tr[:, _VR_U].min()), symmetry_leak=leak, coupling=shift, monodromy=how,
    )  # fmt: skip


def settle_cycle(cp: CycleProblem, v: float, t_settle: float = T_SETTLE) -> sh.Orbit:
    """A stick-slip cycle found by simulation at v: the full frozen-contact model run from the
    perturbed equilibrium for t_settle, then one period traced, its maximum of x_u taken as the
    section point, carried onto Fix(S) (`symmetry.from_upper`) and closed by Newton shooting there."""
    pmap = cp.pmap
    x0 = equilibrium_state(cp.params, v)
    x0[IX : IX + 2] += cp.params.perturb
    n = math.ceil(t_settle / pmap.dt_max)
    run = run_lanes(x0[None], pmap.par(v)[None], pmap.dt_max, n // 2, n - n // 2, threads=1)
    hz = run.summaries[0].dominant_hz
    if not hz or run.summaries[0].stick_fraction <= 0.0:
        raise ParamError(f"v={v:g}: the simulation finds no stick-slip cycle to start from (try a lower v)")
    tr = pmap.trace(run.final_state[0], 1.0 / hz, v, pmap.steps(1.0 / hz))
    x = from_upper(tr[int(np.argmax(tr[:, _X_U])), 1 : 1 + N_STATE])  # the pads may drift apart in phase
    return sh.shoot(cp.problem, pmap.e_sym.T @ x, 1.0 / hz, v, cp.settings)


def _split_branches(points: list[CyclePoint], law: str, start: str) -> list[Branch]:
    """Runs of one stability (a point where it changes ends one run and starts the next)."""
    out: list[Branch] = []
    run: list[CyclePoint] = []
    for p in points:
        if run and p.stable != run[-1].stable:
            out.append(Branch(run[-1].stable, tuple(run), law, start))
            run = []
        run.append(p)
    if run:
        out.append(Branch(run[-1].stable, tuple(run), law, start))
    return out


def _follow(cp: CycleProblem, first: sh.Orbit, t0: np.ndarray, f_ref0: np.ndarray | None, v_min: float,
            v_max: float, max_points: int, progress: Callable[[CyclePoint], None] | None,
            stop: Callable[[sh.Step], bool] | None,
            skip_first: bool) -> tuple[list[sh.Step], list[CyclePoint]]:  # fmt: skip
    """Continue from ``first`` along t0; each point measured (`cycle_point`) and passed to progress."""
    steps: list[sh.Step] = []
    points: list[CyclePoint] = []
    for k, step in enumerate(sh.continue_branch(cp.problem, first, t0, v_min, v_max, max_points, cp.settings,
                                                f_ref0=f_ref0, stop=stop)):  # fmt: skip
        if k == 0 and skip_first:
            continue
        if not v_min <= step.orbit.lam <= v_max:
            break
        steps.append(step)
        points.append(cycle_point(cp, step.orbit))
        if progress is not None:
            progress(points[-1])
    return steps, points


def _locate(cp: CycleProblem, steps: list[sh.Step], value: Callable[[sh.Step], float],
            within: bool = False) -> list[sh.Step]:  # fmt: skip
    """Every sign change of ``value`` between successive steps, refined (`shooting.refine`). With
    ``within`` the refined point must lie between the two steps in v (not so at a fold), else (as
    where the refinement fails) the step with the smaller |value| stands for it."""
    found = []
    vals = [value(s) for s in steps]
    for a, b, fa, fb in zip(steps, steps[1:], vals, vals[1:], strict=False):
        if fa * fb < 0.0:
            nearer = a if abs(fa) < abs(fb) else b
            try:
                r = sh.refine(cp.problem, a, b, value, cp.settings, tol=1e-10)
            except (sh.ShootingError, np.linalg.LinAlgError):
                r = nearer
            lo, hi = sorted((a.orbit.lam, b.orbit.lam))
            found.append(nearer if within and not lo <= r.orbit.lam <= hi else r)
    return found


def _amplitude(cp: CycleProblem, step: sh.Step, u_eq: np.ndarray) -> float:
    """The cycle's distance from the symmetric equilibrium, in the scaled Fix(S) coordinates."""
    return float(np.max(np.abs(step.orbit.x - u_eq) / cp.problem.scale))


@dataclass(frozen=True)
class Half:
    """One continuation run: its steps, its points and its special points."""

    start: str
    steps: list[sh.Step]
    points: list[CyclePoint]
    folds: list[sh.Step]
    grazings: list[sh.Step]


def _half(cp: CycleProblem, start: str, v_min: float, v_max: float, v_sim: float, max_points: int,
          progress: Callable[[CyclePoint], None] | None) -> Half:  # fmt: skip
    """The Hopf half (from the Hopf cycle up the unstable branch, round the fold, down to v_min) or
    the simulation half (from a simulated cycle at v_sim up round the fold, back towards the Hopf)."""
    h = hopf_of(cp)
    if start == "hopf":
        first, t0, f_ref = sh.hopf_start(h.u_eq, h.q, h.omega, h.v, cp.problem.scale, cp.problem.section)
        stop = None
        skip = True
    else:
        first = settle_cycle(cp, v_sim)
        up = np.r_[np.zeros(first.x.size + 1), 1.0]
        t0 = sh.tangent(cp.problem, first, cp.problem.phase_normal(first.x, first.lam), up)
        f_ref, skip = None, False

        turned: list[bool] = []  # the branch has come round its fold and heads down in v

        def stop(step: sh.Step) -> bool:  # back at the Hopf point: the cycle has shrunk away
            if step.tangent[-1] < 0.0:
                turned.append(True)
            # once turned, a small cycle ends it on either side of the Hopf point: a step that lands
            # past it (the amplitude through zero, v rising again) must not climb the branch twice
            return bool(turned) and _amplitude(cp, step, h.u_eq) < HOPF_END

    steps, points = _follow(cp, first, t0, f_ref, v_min, v_max, max_points, progress, stop, skip)
    folds = [f for f in _locate(cp, steps, sh.fold_value) if _amplitude(cp, f, h.u_eq) > HOPF_END]
    grazings = _locate(cp, steps, lambda s: graze_value(cp, s), within=True)
    return Half(start, steps, points, folds, grazings)


def continue_cycles(params: Params, v_min: float = 0.5, v_max: float = 3.0, law: str = "tanh",
                    start: str = "both", max_points: int = 200,
                    progress: Callable[[CyclePoint], None] | None = None,
                    v_sim: float | None = None, integrator: str | None = None, rtol: float = SHOOTING_RTOL,
                    atol: float = SHOOTING_ATOL) -> Diagram:  # fmt: skip
    """The branches of symmetric stick-slip cycles on [v_min, v_max] (module docstring).

    ``start``: "hopf" (from the Hopf point's eigenvector up the unstable branch, round the fold, down
    the stable branch to v_min), "simulation" (from a cycle simulated at ``v_sim``, default
    params.v if that lies below 0.95 v_Hopf, else midway between v_min and v_Hopf; up round the
    fold and back down the unstable branch to the Hopf point) or "both".
    ``max_points`` bounds each half. ``progress`` hears every point as it is found.
    ``integrator``: the period map shot (`period_map.make_period_map`): "rk4" (the stepped map) or an
    adaptive pair on the event-driven flow at (rtol, atol); None: the law's (`ranges.LAW_INTEGRATOR`:
    rk4 for tanh, dop853 for the stick law).
    """
    if start not in STARTS:
        raise ParamError(f"start={start!r}: must be one of {', '.join(STARTS)}")
    if max_points < 2:
        raise ParamError(f"max_points={max_points}: need at least 2")
    t_start = time.perf_counter()
    integrator = LAW_INTEGRATOR.get(law, "rk4") if integrator is None else integrator
    cp = cycle_problem(params, law, v_min, v_max, integrator, rtol, atol)
    hopf = hopf_of(cp)
    if v_sim is None:  # params.v where it lies below the Hopf point, else between v_min and it
        v_sim = params.v if v_min <= params.v < SIM_BELOW_HOPF * hopf.v else 0.5 * (v_min + hopf.v)
    if start != "hopf" and not v_min <= v_sim < hopf.v:
        raise ParamError(f"v_sim={v_sim:g}: the simulated start must lie in [v_min, v_Hopf) = "
                         f"[{v_min:g}, {hopf.v:.4g})")  # fmt: skip
    halves = [_half(cp, s, v_min, v_max, v_sim, max_points, progress)
              for s in (("hopf", "simulation") if start == "both" else (start,))]  # fmt: skip
    branches = [b for h in halves for b in _split_branches(h.points, law, h.start)]
    main = halves[0]
    fold = max((f.orbit.lam for f in main.folds), default=None)
    graze = main.grazings[0].orbit.lam if main.grazings else None  # the first along the branch
    fold_kind = "smooth" if fold is not None else None
    meta = {
        "law": law,
        "eps": cp.params.eps if law == "tanh" else None,
        "v_stick": cp.params.v_stick,
        "stick_tau": cp.params.stick_tau if law == "stick" else None,
        "dt_max": cp.pmap.dt_max,
        "integrator": integrator,
        "rtol": rtol if integrator != "rk4" else None,
        "atol": atol if integrator != "rk4" else None,
        "hopf_speed_eig": hopf.v_eig,
        "hopf_omega": hopf.omega,
        "fold_kind": fold_kind,
        "settings": asdict(cp.settings),
        "halves": {
            h.start: {
                "points": len(h.points),
                "fold_speeds": [f.orbit.lam for f in h.folds],
                "grazing_speeds": [g.orbit.lam for g in h.grazings],
                "fold_periods": [f.orbit.period for f in h.folds],
            }
            for h in halves
        },
        "continued": "symmetric cycles (x_u = x_l, y_u = -y_l, phi_u = phi_l, M = 0) of the reduced model "
        "with the contact frozen at sigma = 0, shot on E^T phi_T E in Fix(S)",
        "approximated": "the contact frozen (autonomous); the symmetry-breaking tilt terms' leak out of "
        "Fix(S) projected away (symmetry_leak per point); monodromy by central differences ("
        + MONODROMY_HOW[(law, integrator == "rk4")]
        + ")",
        "wall_s": time.perf_counter() - t_start,
    }
    return Diagram(hopf.v, graze, fold, tuple(branches), meta)
