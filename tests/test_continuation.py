"""Continuation of the stick-slip cycles (issue 14, docs/continuation.md).

The shooting and pseudo-arclength code is checked on Stuart-Landau oscillators whose cycles are
known in closed form; the mirror symmetry S on the model's right-hand side; then the stick-slip
branch against the linear analysis (Hopf), brute-force simulation (stable branch) and an up sweep
of the same flow (fold).
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from stickslip.model.analysis import stability
from stickslip.model.analysis.regime import Regime
from stickslip.model.cycles.continuation import cycles, hopf, segments, symmetry
from stickslip.model.cycles.continuation import shooting as sh
from stickslip.model.cycles.continuation.diagram import RESIDUAL_MAX, Diagram
from stickslip.model.cycles.floquet import floquet, frozen_par
from stickslip.model.description.params import ParamError, Params
from stickslip.model.ensemble.lanes import run_lanes
from stickslip.model.ensemble.runs import run_jobs
from stickslip.model.ensemble.sweep import SweepSpec, make_jobs
from stickslip.model.systems.layout import IPHI, N_AUX, N_DOF, N_STATE
from stickslip.model.systems.reduced import rhs
from stickslip.model.systems.states import equilibrium_state

OMEGA = 2.0  # the Stuart-Landau frequency
RK4_STEPS = 800  # per period of the test oscillators (RK4 error ~1e-12)
#: How far apart runs may place the grazing and the fold: one fixed section (x' = 0 at x's maximum), so
#: only the Newton and refinement tolerances (measured 3e-9); a section through the last point moved
#: the grazing by 1.2e-3 and the fold by 4.6e-5 from run to run (docs/continuation.md).
SPREAD = 1e-6
#: How far the stick law's trivial and relative-phase multipliers may lie from 1 where no other
#: multiplier is near 1 (issue 23: multipliers good to 1e-6; measured 5.7e-7: docs/continuation.md).
TRIVIAL_TOL = 1e-6
#: Near the fold the fold's multiplier mu_f comes to 1 too, and the projected map's trivial one moves
#: off 1 as a fixed defect over |mu_f - 1| (the same in every construction of the monodromy):
#: |mu_t - 1| |mu_f - 1| <= this (measured 9.4e-8).
DEFECT_MAX = 3e-7


def _trivial_and_next(mu: np.ndarray) -> tuple[float, float]:
    """|mu_t - 1| of the multiplier nearest 1 and |mu - 1| of the next nearest (the fold's, near it)."""
    d = np.sort(np.abs(np.asarray(mu) - 1.0))
    return float(d[0]), float(d[1])


def stuart_landau(cubic: float, quintic: float) -> sh.Problem:
    """dz/dt = (mu + i omega) z + cubic |z|^2 z + quintic |z|^4 z in (Re z, Im z), lam = mu, as a
    flow of many lanes (numpy RK4, dt = T / RK4_STEPS). Cycles: |z|^2 = r2 with mu + cubic r2 +
    quintic r2^2 = 0, period 2 pi / omega; radial multiplier exp(T r2 (2 cubic + 4 quintic r2))."""

    def field(x: np.ndarray, lam: np.ndarray | float) -> np.ndarray:
        a, b = x[..., 0], x[..., 1]
        r2 = a * a + b * b
        g = lam + cubic * r2 + quintic * r2 * r2
        return np.stack([g * a - OMEGA * b, OMEGA * a + g * b], axis=-1)

    def flow(states: np.ndarray, period: float, lams: np.ndarray) -> np.ndarray:
        x, h = states.copy(), period / RK4_STEPS
        for _ in range(RK4_STEPS):
            k1 = field(x, lams)
            k2 = field(x + 0.5 * h * k1, lams)
            k3 = field(x + 0.5 * h * k2, lams)
            k4 = field(x + h * k3, lams)
            x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return x

    return sh.Problem(flow, lambda x, lam: field(x, lam), np.ones(2))


def _branch(problem: sh.Problem, lam_min: float, lam_max: float, n: int) -> list[sh.Step]:
    start, t0, f_ref = sh.hopf_start(np.zeros(2), np.array([1.0, -1j]), OMEGA, 0.0, problem.scale)
    settings = sh.Settings(ds=0.05, ds_max=0.2)
    return list(sh.continue_branch(problem, start, t0, lam_min, lam_max, n, settings, f_ref0=f_ref))[1:]


def test_supercritical_stuart_landau_branch_from_its_hopf_point() -> None:
    """mu + i omega, cubic -1: the cycle |z| = sqrt(mu) for mu > 0, period 2 pi / omega, multiplier
    exp(-2 mu T), out of the Hopf point at mu = 0."""
    steps = _branch(stuart_landau(-1.0, 0.0), -0.5, 0.6, 30)
    assert len(steps) >= 5 and 0.55 < steps[-1].orbit.lam <= 0.6  # the last step ends just inside
    for s in steps:
        o = s.orbit
        r2 = float(o.x @ o.x)
        assert o.residual < 1e-9
        assert o.period == pytest.approx(2.0 * math.pi / OMEGA, rel=1e-9)
        assert r2 == pytest.approx(o.lam, rel=1e-6)  # radius sqrt(mu): the Hopf point is mu = 0
        mu = o.multipliers
        assert abs(mu[0] - 1.0) < 1e-7  # the trivial multiplier
        assert abs(mu[1]) == pytest.approx(math.exp(-2.0 * o.lam * o.period), rel=1e-6)


def test_subcritical_stuart_landau_round_its_fold() -> None:
    """cubic +1, quintic -1: the unstable branch leaves mu = 0 towards mu < 0, folds at mu = -1/4
    (|z|^2 = 1/2) and comes back stable; `refine` finds the fold from the tangent's sign change."""
    problem = stuart_landau(1.0, -1.0)
    steps = _branch(problem, -1.0, 0.3, 40)
    folds = [(a, b) for a, b in itertools.pairwise(steps) if sh.fold_value(a) * sh.fold_value(b) < 0]
    assert len(folds) == 1
    fold = sh.refine(problem, *folds[0], sh.fold_value)
    assert fold.orbit.lam == pytest.approx(-0.25, abs=1e-8)
    assert float(fold.orbit.x @ fold.orbit.x) == pytest.approx(0.5, abs=1e-6)
    for s in steps:
        r2 = float(s.orbit.x @ s.orbit.x)
        radial = abs(s.orbit.multipliers[np.argmax(np.abs(s.orbit.multipliers - 1.0))])
        expected = math.exp(s.orbit.period * r2 * (2.0 - 4.0 * r2))
        assert radial == pytest.approx(expected, rel=1e-5, abs=1e-9)
        assert (radial > 1.0) == (r2 < 0.5)  # unstable below the fold's radius, stable above


def _field(params: Params, v: float):  # type: ignore[no-untyped-def]
    par = frozen_par(params, v)

    def f(x: np.ndarray) -> np.ndarray:
        ds, aux = np.zeros(N_STATE), np.zeros(N_AUX)
        rhs(0.0, x, par, ds, aux)
        return ds

    return f


def test_the_mirror_commutes_with_the_equations_but_for_the_tilt_terms() -> None:
    """S is an involutive signed permutation; f(S x) = S f(x) to rounding wherever the pads do not
    tilt (phi = 0); with tilt the defect sits only in x'' and y'' (Eqs. 4a, b, d, e: P sin phi and
    (x / eta6 - F) sin phi change sign with P, not with phi) and grows linearly with the tilt."""
    s = symmetry.mirror()
    assert np.array_equal(s @ s, np.eye(N_STATE)) and np.array_equal(np.abs(s).sum(axis=0), np.ones(N_STATE))
    e_sym, e_anti = symmetry.bases()
    assert e_sym.shape == (N_STATE, 6) and e_anti.shape == (N_STATE, 8)
    assert np.allclose(s @ e_sym, e_sym) and np.allclose(s @ e_anti, -e_anti)
    x = np.random.default_rng(0).normal(size=N_STATE)
    up = symmetry.from_upper(x)  # the upper pad kept, the lower its mirror image, the disc at rest
    assert np.array_equal(s @ up, up) and np.array_equal(up[::2][:3], x[::2][:3])
    p = Params().with_(friction="tanh")
    f = _field(p, 1.0)
    eq = equilibrium_state(p, 1.0)
    rng = np.random.default_rng(1)
    size = np.r_[0.05, 0.05, 1e-3, 1e-3, 0.0, 0.0, 1e-5, 0.5, 0.5, 1e-2, 1e-2, 0.0, 0.0, 1e-4]
    flat = eq + rng.normal(size=(20, N_STATE)) * size
    flat[:, IPHI : IPHI + 2] = 0.0
    flat[:, N_DOF + IPHI : N_DOF + IPHI + 2] = 0.0
    assert np.max(symmetry.equivariance_defect(f, flat)) < 1e-12
    defects = []
    for tilt in (1e-5, 1e-4):
        tilted = flat.copy()
        tilted[:, IPHI : IPHI + 2] = tilt
        d = symmetry.equivariance_defect(f, tilted)
        rows = np.nonzero(d > 1e-12)[0]
        assert set(rows) <= {N_DOF, N_DOF + 1, N_DOF + 2, N_DOF + 3}  # x_u'', x_l'', y_u'', y_l''
        defects.append(np.max(d))
    assert defects[1] / defects[0] == pytest.approx(10.0, rel=0.05)


def test_the_symmetric_hopf_point_is_the_linear_critical_speed() -> None:
    """The Hopf point of the symmetric subspace agrees with `stickslip eig` to 1e-3, period 2 pi / omega."""
    p = Params()
    pmap = cycles.PeriodMap(p.with_(friction="tanh"))
    h = hopf.hopf_point(pmap, 0.5, 3.0)
    v_c = stability.critical_speed(p)
    assert v_c is not None and h.v == pytest.approx(v_c, abs=1e-3)
    omega = stability.analyse(p, v_c).eigenvalues[0].imag
    assert h.omega == pytest.approx(omega, rel=1e-3)


def test_bad_inputs_fail_with_one_line() -> None:
    with pytest.raises(ParamError, match="law='sgn'"):
        cycles.continue_cycles(Params(), law="sgn")
    with pytest.raises(ParamError, match="start='middle'"):
        cycles.continue_cycles(Params(), start="middle")
    with pytest.raises(ParamError, match="v_min=2, v_max=1"):
        cycles.continue_cycles(Params(), v_min=2.0, v_max=1.0)
    with pytest.raises(ParamError, match="model=fd: the continuation shoots on the reduced model only"):
        cycles.continue_cycles(Params({"model": "fd"}), law="stick")


def test_floquet_converges_at_v1() -> None:
    """`floquet` shoots in Fix(S): at v = 1 the residual is far below RESIDUAL_MAX after 30 time
    units, the trivial and the relative-phase multipliers are 1 and the rest inside the circle."""
    from stickslip.model.cycles.floquet import RESIDUAL_MAX as FLOQUET_MAX

    p = Params({"v": 1.0})
    f = floquet(p, 1.0, equilibrium_state(p, 1.0) + np.r_[0.01, 0.01, np.zeros(N_STATE - 2)])
    assert FLOQUET_MAX <= 1e-8 and f.residual < FLOQUET_MAX
    assert abs(f.trivial - 1.0) < 1e-4 and abs(f.phase - 1.0) < 1e-4
    assert 1.0 / f.period == pytest.approx(3.09, abs=0.03)
    assert 0.9 < f.max_modulus < 1.0 and f.converged and f.verdict is True
    assert len(f.multipliers) == N_STATE


def test_the_stick_laws_multipliers_are_saltated() -> None:
    """A stick-law stick-slip cycle (v = 1) as the continuation reports it: with the saltation
    matrices of `continuation.saltation` the trivial and relative-phase multipliers are 1 (the
    stepped map's derivative put both at 1.0255), and the cycle is stable."""
    cp = cycles.cycle_problem(Params(), "stick", 0.5, 3.0)
    point = cycles.cycle_point(cp, cycles.settle_cycle(cp, 1.0))
    assert point.converged and point.stick_fraction > 0.05
    for mu in (point.multipliers_sym, point.multipliers_anti):
        assert np.min(np.abs(np.asarray(mu) - 1.0)) < 1e-4
    assert point.stable


def _blocks(cp: cycles.CycleProblem, mono: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The multipliers of the Fix(S) and Fix(-S) blocks of a full monodromy (scaled basis)."""
    d = np.diag(cp.full.scale)
    sym, anti, _ = symmetry.split(np.linalg.solve(d, mono @ d))
    return np.linalg.eigvals(sym), np.linalg.eigvals(anti)


def _nearest(a: np.ndarray, b: np.ndarray) -> float:
    """The largest distance from a multiplier of ``a`` to the nearest of ``b``."""
    return float(np.max(np.min(np.abs(a[:, None] - b[None, :]), axis=1)))


def test_the_event_driven_map_closes_the_stick_laws_cycle() -> None:
    """On the event-driven flow (dop853, each lane's switches located) the stick law's v = 1 cycle
    closes to < 1e-9; its monodromy comes from segments between the orbit's located switches (each
    pad enters the band stuck, slips inside it and leaves it; the field jumps only at the entry), with the
    saltation matrix there: the trivial and relative-phase multipliers are 1 to TRIVIAL_TOL, the
    segments' flow ends where the kernel's does, and the event-driven map's own central differences
    (valid here, far from any corner) give the same multipliers. The cycle is stable, and its period
    lies within the stepped RK4 map's first-order error (~1e-6) of that map's."""
    cp = cycles.cycle_problem(Params(), "stick", 0.5, 3.0, integrator="dop853")
    point = cycles.cycle_point(cp, cycles.settle_cycle(cp, 1.0))
    assert point.monodromy == "segments" and point.residual < 1e-9 and point.stable
    assert point.stick_fraction > 0.05
    for mu in (point.multipliers_sym, point.multipliers_anti):
        assert np.min(np.abs(np.asarray(mu) - 1.0)) < TRIVIAL_TOL
    seg = segments.monodromy(cp.pmap, point.state, point.period, 1.0, cp.full.scale)
    kinds = sorted((pad, sw.kind(pad)) for sw in seg.switches for pad in (0, 1) if sw.kind(pad))
    assert kinds == sorted((pad, k) for pad in (0, 1) for k in ("enter", "slip", "exit")), kinds
    assert seg.salt_max > 1e-3  # the entry's saltation matrix: S - I (the field jumps into STUCK)
    assert np.max(np.abs(seg.end - seg.end_kernel) / cp.full.scale) < 1e-9
    fd = cp.full.linearise(point.state, point.period, 1.0, cp.settings).monodromy
    for a, b in zip(_blocks(cp, seg.monodromy), _blocks(cp, fd), strict=True):
        assert _nearest(a, b) < 3e-5 and abs(a[np.argmin(np.abs(a - 1))] - b[np.argmin(np.abs(b - 1))]) < 1e-6
    stepped = cycles.cycle_problem(Params(), "stick", 0.5, 3.0)
    orb = sh.shoot(stepped.problem, stepped.pmap.e_sym.T @ point.state, point.period, 1.0, cycles.SETTINGS)
    assert 1e-8 < abs(orb.period - point.period) < 1e-5


@pytest.fixture(scope="module")
def diagram() -> Diagram:
    return cycles.continue_cycles(Params(), v_min=0.8, v_max=3.0, law="tanh", start="both", max_points=80)


def _points(d: Diagram, start: str):  # type: ignore[no-untyped-def]
    return [p for b in d.branches if b.start == start for p in b.points]


@pytest.mark.slow
def test_the_branch_from_the_hopf_point_round_the_fold(diagram: Diagram) -> None:
    """Subcritical: unstable cycles leave the Hopf point upwards, fold, and come back stable."""
    v_c = stability.critical_speed(Params())
    assert v_c is not None and diagram.hopf_speed == pytest.approx(v_c, abs=1e-3)
    assert diagram.fold_speed is not None and diagram.fold_speed > v_c + 0.5  # pinned to the doc: below
    assert diagram.grazing_speed is not None
    hopf = _points(diagram, "hopf")
    assert min(p.v for p in hopf) < 0.9  # down the stable branch
    stable = [b for b in diagram.branches if b.start == "hopf" and b.stable]
    unstable = [b for b in diagram.branches if b.start == "hopf" and not b.stable]
    assert stable and unstable
    assert all(p.stick_fraction == 0.0 for b in unstable for p in b.points)  # the unstable cycles slip
    # the two halves agree: the fold, and the stable cycle at the simulated start's speed
    sim = diagram.meta["halves"]["simulation"]["fold_speeds"]
    assert sim and max(sim) == pytest.approx(diagram.fold_speed, abs=SPREAD)
    assert Diagram.from_json(diagram.to_json()).fold_speed == diagram.fold_speed


def doc_special_points() -> dict[str, str]:
    """docs/continuation.md's table of special points: the bold speed of each row (Hopf, fold, grazing)."""
    import re

    text = (Path(__file__).resolve().parents[1] / "docs" / "continuation.md").read_text()
    table = text.split("**Special points.**")[1]
    return {
        name: re.search(rf"^\| {re.escape(row)} .*?\*\*([0-9.]+)\*\*", table, re.M).group(1)  # type: ignore[union-attr]
        for name, row in (("hopf", "Hopf (Fix(S))"), ("fold", "fold of cycles"), ("grazing", "grazing"))
    }


@pytest.mark.slow
def test_the_docs_special_points_are_the_continuations(diagram: Diagram) -> None:
    """docs/continuation.md's Hopf, fold and grazing speeds (its table to 6 decimals, its summary to
    4) are this fixture's, to the digits printed (runs agree to 3e-9: a wrong digit fails), so the
    doc and the code cannot drift (as tests/test_docs.py holds docs/model.md)."""
    found = {"hopf": diagram.hopf_speed, "fold": diagram.fold_speed, "grazing": diagram.grazing_speed}
    text = (Path(__file__).resolve().parents[1] / "docs" / "continuation.md").read_text()
    for name, shown in doc_special_points().items():
        value = found[name]
        assert value is not None and f"{value:.{len(shown.split('.')[1])}f}" == shown, (name, shown, value)
    summary = f"Hopf {found['hopf']:.4f}, grazing {found['grazing']:.4f}, fold {found['fold']:.4f}"
    assert summary in " ".join(text.split()), summary


@pytest.mark.slow
def test_every_converged_point_closes_its_orbit(diagram: Diagram) -> None:
    """Re-run each reported orbit once through the period map: it closes to < 1e-8 of its scale."""
    cp = cycles.cycle_problem(Params(), "tanh", 0.8, 3.0)
    points = [p for b in diagram.branches for p in b.points]
    assert sum(p.converged for p in points) >= 0.9 * len(points)
    for p in points[:: max(1, len(points) // 12)]:
        if not p.converged:
            continue
        u = cp.pmap.e_sym.T @ p.state
        end = cp.pmap(u[None, :], p.period, np.array([p.v]))[0]
        assert np.max(np.abs(end - u) / cp.problem.scale) < RESIDUAL_MAX


@pytest.mark.slow
def test_the_stable_branch_is_what_simulation_finds(diagram: Diagram) -> None:
    """Brute force (the full 14-state model, the same frozen contact and tanh law, from the perturbed
    equilibrium, below the Hopf point): frequency and amplitude of x_u agree with the stable branch
    to 0.5 %."""
    stable = [p for b in diagram.branches if b.stable for p in b.points if p.stick_fraction > 0.0]
    p = Params().with_(friction="tanh")
    for target in (0.9, 1.05):
        point = min(stable, key=lambda q: abs(q.v - target))
        x0 = equilibrium_state(p, point.v)
        x0[:2] += p.perturb
        n = round(150.0 / p.dt)
        run = run_lanes(x0[None], frozen_par(p, point.v)[None], p.dt, n - n // 3, n // 3, threads=1)
        s = run.summaries[0]
        assert s.regime == Regime.STICK_SLIP
        assert s.dominant_hz == pytest.approx(1.0 / point.period, rel=5e-3)
        assert s.amplitude == pytest.approx(0.5 * (point.x1_max - point.x1_min), rel=5e-3)


@pytest.mark.slow
def test_the_fold_is_where_an_up_sweep_loses_the_cycle(diagram: Diagram) -> None:
    """Brute force on the same map (tanh, frozen contact, in Fix(S): `PeriodMap.run_symmetric`):
    started on the branch's stable cycle just below the fold, a run keeps it (the branch's amplitude
    to 0.5 %); started on the fold's cycle just above, it decays; and a slow up sweep (v raised by
    RAMP every time unit, the state carried) loses the cycle only past the fold, within the delay of
    a slow passage through a fold (< 0.02)."""
    cp = cycles.cycle_problem(Params(), "tanh", 0.8, 3.0)
    fold = diagram.fold_speed
    assert fold is not None
    stable = sorted((q for b in diagram.branches if b.start == "hopf" and b.stable for q in b.points),
                    key=lambda q: q.v)  # fmt: skip
    near = min(stable, key=lambda q: abs(q.v - (fold - 0.01)))
    _, below = cp.pmap.run_symmetric(near.state, near.v, 60.0, 10.0)
    assert below.amplitude == pytest.approx(0.5 * (near.x1_max - near.x1_min), rel=5e-3)
    top = max(stable, key=lambda q: q.v)
    _, above = cp.pmap.run_symmetric(top.state, fold + 0.01, 60.0, 10.0)
    assert above.regime in (Regime.STEADY, Regime.DECAYING)
    ramp, v = 1e-3, fold - 0.03
    state = min(stable, key=lambda q: abs(q.v - v)).state
    while v < fold + 0.05:
        state, s = cp.pmap.run_symmetric(state, v, 0.0, 1.0)
        if s.amplitude < 0.5 * 0.5 * (top.x1_max - top.x1_min):
            break
        v += ramp
    assert fold <= v < fold + 0.02


@pytest.mark.slow
def test_the_fold_is_the_ramped_up_sweeps_last_stick_slip_within_its_spacing(diagram: Diagram) -> None:
    """The project's up sweep (stick law, moving contact, full model, spacing 0.05, `run_jobs`) with
    v ramped between speeds (`SweepSpec.t_ramp`, quasi-static as on a dyno): stick-slip up to the
    last speed below the fold and lost at the first above it, last <= fold < last + spacing.
    (A jump of v by the spacing loses the cycle at 2.05, below the fold: docs/continuation.md.)"""
    fold = diagram.fold_speed
    assert fold is not None
    spacing = 0.05
    speeds = tuple(round(1.0 + spacing * k, 2) for k in range(26))  # 1.0 (below v_c) to 2.25
    spec = SweepSpec(base=Params(), speeds=speeds, direction="up", t_transient=100.0, t_record=50.0,
                     t_ramp=50.0)  # fmt: skip
    points, _ = run_jobs(make_jobs(spec))
    stick_slip = sorted(p.v for p in points if p.regime == Regime.STICK_SLIP)
    last = stick_slip[-1]
    assert stick_slip == [v for v in speeds if v <= last]  # one band, from below v_c to the last
    assert last <= fold < last + spacing


@pytest.mark.slow
def test_the_grazing_speed_does_not_depend_on_the_run(diagram: Diagram) -> None:
    """Grazing (min v_r = v_stick) and fold from another run (v_min = 0.5, other steps, the Hopf
    half only) and from both halves of the fixture's: one speed each, as the projected period map
    is cut at one fixed section (docs/continuation.md)."""
    other = cycles.continue_cycles(Params(), v_min=0.5, v_max=3.0, law="tanh", start="hopf", max_points=200)
    speeds = [other.grazing_speed, diagram.grazing_speed,
              *(g for h in diagram.meta["halves"].values() for g in h["grazing_speeds"])]  # fmt: skip
    assert None not in speeds and len(speeds) == 4  # one grazing per half, none spurious
    assert max(speeds) - min(speeds) < SPREAD
    fold = diagram.fold_speed
    assert fold is not None and all(fold - 0.03 < g < fold for g in speeds)  # on the stable branch
    # one fold per half, the same in both runs (a run that jumped branches had three turning points)
    halves = [*diagram.meta["halves"].values(), *other.meta["halves"].values()]
    assert all(len(h["fold_speeds"]) == 1 for h in halves)
    assert max(h["fold_speeds"][0] for h in halves) - min(h["fold_speeds"][0] for h in halves) < SPREAD


@pytest.fixture(scope="module")
def stick_diagram() -> Diagram:
    """The stick law on the event-driven flow (dop853, rtol 1e-12): both halves."""
    return cycles.continue_cycles(Params(), v_min=0.8, v_max=3.0, law="stick", start="both", max_points=120,
                                  integrator="dop853")  # fmt: skip


@pytest.mark.slow
def test_the_stick_laws_branches_meet_at_a_fold_past_the_grazing(diagram: Diagram, stick_diagram) -> None:
    """The stick law shot on the event-driven flow (each lane's switches located, so Newton closes
    the true flow; the monodromy from segments between the orbit's located switches, with saltation):
    the unstable slipping cycles grow from the Hopf point until they graze the band, turn at a
    (smooth) fold just past it and come back as the stable stick-slip branch, which the simulated
    start follows up to the same fold. Every point closes to < 1e-8; its trivial and relative-phase
    multipliers are 1 to TRIVIAL_TOL wherever no other multiplier lies within 0.05 of 1, and within
    DEFECT_MAX / |mu_f - 1| of it next to the fold (6.3e-6 at 2.4e-7 below it); both halves put the
    fold at one speed, just above the tanh law's smooth fold."""
    d = stick_diagram
    assert d.fold_speed is not None and d.grazing_speed is not None and diagram.fold_speed is not None
    assert d.meta["fold_kind"] == "smooth"
    assert 0.0 <= d.fold_speed - d.grazing_speed < 1e-4
    assert 0.0 < d.fold_speed - diagram.fold_speed < 0.01
    folds = [f for h in d.meta["halves"].values() for f in h["fold_speeds"]]
    assert len(folds) == 2 and max(folds) - min(folds) < 1e-6, folds  # one per half, none spurious
    points = [p for b in d.branches for p in b.points]
    assert all(p.monodromy == "segments" and p.residual < 1e-8 for p in points)
    for p in points:
        for mu in (p.multipliers_sym, p.multipliers_anti):
            trivial, fold = _trivial_and_next(mu)
            assert trivial * fold < DEFECT_MAX and (fold < 0.05 or trivial < TRIVIAL_TOL), (p.v, mu)
    hopf = _points(d, "hopf")
    unstable = [p for p in hopf if not p.stable]
    assert unstable and all(p.stick_fraction == 0.0 for p in unstable)
    assert max(p.max_modulus for p in unstable) > 1.3
    stable = [p for p in _points(d, "simulation") if p.stable and p.stick_fraction > 0.0]
    assert stable and max(p.v for p in stable) > d.fold_speed - 1e-3  # resolved up to its corner
    assert min(p.v for p in hopf) < 0.9 and hopf[-1].stable  # the Hopf half comes back down stable


@pytest.mark.slow
def test_the_stick_laws_multipliers_are_good_to_1e_6_along_its_branches(stick_diagram: Diagram) -> None:
    """At every point of both halves, the segmented monodromy again with half the difference step
    and half the segments' step moves no multiplier of modulus > 0.1 by 1e-6 (measured 5.1e-7 at
    worst; 4.7e-6 before the lanes ran about their start, `segments.about_rhs`), and a quarter of
    the segments' step none by 1e-6 either (3.6e-7)."""
    cp = cycles.cycle_problem(Params(), "stick", 0.8, 3.0, integrator="dop853")
    worst = 0.0
    for p in (p for b in stick_diagram.branches for p in b.points):
        seg = segments.monodromy(cp.pmap, p.state, p.period, p.v, cp.full.scale)
        for fd_rel, h_seg in (
            (0.5 * segments.FD_REL, 0.5 * segments.H_SEG),
            (segments.FD_REL, 0.25 * segments.H_SEG),
        ):
            other = segments.monodromy(
                cp.pmap, p.state, p.period, p.v, cp.full.scale, fd_rel=fd_rel, h_seg=h_seg
            )
            for a, b in zip(_blocks(cp, seg.monodromy), _blocks(cp, other.monodromy), strict=True):
                worst = max(worst, _nearest(a[np.abs(a) > 0.1], b))
    assert 0.0 < worst < 1e-6, worst


@pytest.mark.slow
def test_the_stick_laws_multipliers_at_its_corner_are_converged(stick_diagram: Diagram) -> None:
    """At the stick law's point nearest its fold (the corner, where the stuck phase is born) the
    segmented monodromy is converged: with half the difference step and half the segments' step no
    multiplier moves by more than 1e-6 (measured 2.2e-7, the differences' rounding), the fold's own
    (1.0074) by less than 1e-6 (the event-driven map's central differences put it 4.5e-5 off: they
    straddle the corner), and it maps the flow f(x) onto f(phi_T(x)) to 3e-6 of its size."""
    d = stick_diagram
    assert d.fold_speed is not None
    point = min((p for b in d.branches for p in b.points), key=lambda p: abs(p.v - d.fold_speed))
    assert abs(point.v - d.fold_speed) < 1e-5
    cp = cycles.cycle_problem(Params(), "stick", 0.8, 3.0, integrator="dop853")
    seg = segments.monodromy(cp.pmap, point.state, point.period, point.v, cp.full.scale)
    other = segments.monodromy(cp.pmap, point.state, point.period, point.v, cp.full.scale,
                               fd_rel=0.5 * segments.FD_REL, h_seg=0.5 * segments.H_SEG)  # fmt: skip
    for a, b in zip(_blocks(cp, seg.monodromy), _blocks(cp, other.monodromy), strict=True):
        assert _nearest(a, b) < 1e-6
        fold_a, fold_b = (m[np.argsort(np.abs(m - 1.0))[1]] for m in (a, b))
        assert abs(fold_a - 1.0) > 1e-3 and abs(fold_a - fold_b) < 1e-6
    f0, f1 = cp.pmap.field_full(point.state, point.v), cp.pmap.field_full(seg.end_kernel, point.v)
    scaled = np.diag(1.0 / cp.full.scale)
    assert np.max(np.abs(scaled @ (seg.monodromy @ f0 - f1))) < 3e-6 * np.max(np.abs(scaled @ f1))
