"""The finite-difference disc of Section 2.1: load splitting, Eq. (9) as its projection,
convergence in space and time, the pads against the reduced model, the modal view,
and the paper's first-mode claim as it comes out (docs/fd.md)."""

from __future__ import annotations

import functools
import itertools
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from stickslip.model.analysis import modal
from stickslip.model.analysis.regime import summarize
from stickslip.model.description.params import ParamError, Params
from stickslip.model.integration.simulate import Simulator, simulate
from stickslip.model.systems import reduced
from stickslip.model.systems.build import build
from stickslip.model.systems.fd import (
    B_CONTACT,
    B_FRIC,
    B_HALF,
    B_NWIN,
    W0,
    check_step,
    fd_pack,
    from_reduced,
    rhs_array,
    trial_shape,
    variant,
)
from stickslip.model.systems.fd_grid import load_weights, window_start, window_weight
from stickslip.model.systems.layout import CH
from stickslip.model.systems.states import initial_state
from tests.conftest import cached_run


def fd_sim(
    prm: Params,
    sample_every: int = 100,
    state: np.ndarray | None = None,
    frame: str | None = None,
    stencil: str | None = None,
    contact: str | None = None,
    coupled: bool = True,
    load: float = 0.0,
) -> Simulator:
    """A Simulator of the FD System of ``prm`` with the variant of Eq. (5) given (None: prm's)."""
    system = build(variant(prm, frame, stencil, contact), coupled=coupled, load=load)
    return Simulator(system, state=state, sample_every=sample_every)


P0 = 50  # the paper's grid
K0 = Params().k
#: The earlier study (docs/fd.md, "In the paper frame"): Eq. (5) as printed at the calibration
#: fitted inside that frame (k = 5.7e7 at v = 2, Delta = 14.5). Kept for comparison.
PAPER_STUDY: dict[str, float | str] = {"frame": "paper", "k": 5.7e7, "delta": 14.5}


def refined(p: int, **kw: float | str) -> Params:
    """Params on p nodes with the same foundation per unit length p k / L as the default grid
    (``k`` in kw is the p = 50 value)."""
    k = float(kw.pop("k", K0))
    return Params({"p": p, **kw, "k": k * P0 / p})


def paper_study(p: int = P0, **kw: float | str) -> Params:
    """`refined` at the earlier study's parameters (`PAPER_STUDY`)."""
    return refined(p, **{**PAPER_STUDY, **kw})


def state14() -> np.ndarray:
    """A generic reduced state (pads off equilibrium, disc mode deflected and moving)."""
    return np.array([0.03, 0.028, -7.2, 7.3, 1e-3, 1.1e-3, 0.5, 0.2, 0.21, 0.1, -0.1, 0.01, 0.02, 0.3])


# --- Sec. 2.1: the moving load on the grid -----------------------------------------
@pytest.mark.parametrize("sigma", [0.0, 0.013, 0.5, 0.987, 1.0, 3.4567, -0.2])
def test_load_splitting_conserves_force_and_moment(sigma: float) -> None:
    p, dx = 50, 0.02
    e, th = load_weights(sigma, dx, p)
    assert 0 <= e < p and 0.0 <= th < 1.0
    weights = np.array([1.0 - th, th])
    assert weights.sum() == pytest.approx(1.0, abs=1e-15)
    # the first moment of the node forces is the load's position (mod L)
    assert weights @ (np.array([e, e + 1]) * dx) == pytest.approx(sigma % 1.0, abs=1e-12)


def test_linear_weights_reduce_to_case_1() -> None:
    """C dx = v dt: the load jumps C nodes a step and sits on a node (weights (1, 0))."""
    p, dx, big_c = 50, 0.02, 3
    v = 0.6
    dt = big_c * dx / v
    for n in range(40):
        e, th = load_weights(v * n * dt, dx, p)
        node = e + th  # th is 0 up to rounding (or 1 - eps on the node below)
        assert node == pytest.approx(round(node), abs=1e-9)
        assert round(node) % p == (n * big_c) % p


def test_linear_weights_reduce_to_case_2() -> None:
    """dx = C v dt: at the i-th sub-point the load splits (1 - i/C, i/C) between e and e+1."""
    p, dx, big_c, v = 50, 0.02, 8, 1.0
    dt = dx / (big_c * v)
    for n in range(3 * big_c * p // 10):
        e, th = load_weights(v * n * dt, dx, p)
        i = n % big_c
        e_paper = (n // big_c) % p
        if abs(th - 1.0) < 1e-9:  # rounding put it at the end of the previous interval
            e, th = (e + 1) % p, 0.0
        assert e == e_paper
        assert th == pytest.approx(i / big_c, abs=1e-9)


@pytest.mark.parametrize("sigma", [0.0, 0.013, 0.5, 0.987, 3.4567, -0.2])
@pytest.mark.parametrize("b", [0.10, 0.037])
def test_distributed_contact_conserves_force_and_moment(sigma: float, b: float) -> None:
    """Eq. (2)'s P = int (K_en/L) alpha db: the load spread uniformly over the pad length b,
    each element split by Fig. 3's rule. Weights sum to 1, first moment sigma, span b + 2 dx."""
    prm = Params({"b": b})
    par = fd_pack(variant(prm, contact="distributed"))
    dx, half = prm.l / prm.p, par[B_HALF]
    j0, u0 = window_start(sigma, dx, prm.p, half)
    w = np.array([window_weight(u0 - i * dx, half, dx) for i in range(int(par[B_NWIN]))])
    x = (sigma - u0) + np.arange(w.size) * dx  # the nodes' unwrapped positions
    assert w.sum() == pytest.approx(1.0, abs=1e-14)
    assert w @ x == pytest.approx(sigma, abs=1e-12)
    assert np.all(w >= 0.0) and np.all(w[np.abs(x - sigma) >= half + dx] == 0.0)
    assert w.max() <= dx / b + 1e-12  # uniform: the interior nodes carry dx / b each
    assert (round((sigma - u0) / dx) - j0) % prm.p == 0


@pytest.mark.parametrize("sigma", [0.0, 0.013, 0.987])
def test_distributed_contact_tends_to_the_point_split(sigma: float) -> None:
    p, dx, half = 50, 0.02, 1e-6
    e, th = load_weights(sigma, dx, p)
    j0, u0 = window_start(sigma, dx, p, half)
    w = {(j0 + i) % p: window_weight(u0 - i * dx, half, dx) for i in range(3)}
    # the hat's curvature over the pad: O(b / dx) away from the point split
    assert w.get(e, 0.0) == pytest.approx(1.0 - th, abs=half / dx)
    assert w.get((e + 1) % p, 0.0) == pytest.approx(th, abs=half / dx)


def test_fd_contact_is_a_params_key_through_the_one_entry_point() -> None:
    sim = Simulator(build(Params({"model": "fd", "fd_contact": "distributed"})))
    assert sim.system.par[B_CONTACT] == 1.0
    assert build(Params({"model": "fd"})).par[B_CONTACT] == 0.0  # the default: Sec. 2.1's split
    with pytest.raises(ParamError, match="fd_contact"):
        Params({"fd_contact": "line"})
    # same pads and a flat disc: the distributed contact changes nothing but where the load goes
    prm = Params({"v": 1.0})
    flat = fd_sim(prm).state
    flat[W0 : W0 + prm.p] = -0.01
    d_pt = rhs_array(0.3, flat, fd_pack(prm))
    d_ds = rhs_array(0.3, flat, fd_pack(variant(prm, contact="distributed")))
    assert np.allclose(d_pt[:12], d_ds[:12], rtol=1e-12, atol=1e-12)
    assert d_pt[W0 + prm.p :].sum() == pytest.approx(d_ds[W0 + prm.p :].sum(), rel=1e-9)


# --- Eq. (9) is the FD beam projected onto Eq. (8) ----------------------------------
def projected_rhs(p: int, frame: str = "material") -> tuple[float, float, np.ndarray, np.ndarray]:
    """(M'' of Eq. 9, M'' of the projected FD beam, pads' accelerations of both) for W = M phi."""
    prm = paper_study(p, v=1.0) if frame == "paper" else refined(p, v=1.0)
    t = 0.337  # sigma between nodes
    s14 = state14()
    ds14, aux = np.zeros(14), np.zeros(13)
    reduced.rhs(t, s14, reduced.pack(prm), ds14, aux)
    x = np.arange(p) * prm.l / p
    s = from_reduced(s14, x, prm.l)
    ds = np.zeros_like(s)
    ds = rhs_array(t, s, fd_pack(prm))
    mdd = (2.0 / prm.l) * (prm.l / p) * trial_shape(x, prm.l) @ ds[W0 + p :]
    return ds14[13], mdd, ds14[[7, 8, 9, 10, 11, 12]], ds[6:12]


@pytest.mark.parametrize("frame", ["material", "paper"])
def test_fd_beam_projected_on_the_trial_function_is_eq9(frame: str) -> None:
    """Same state, W = M phi: the Galerkin projection of the FD equation is Eq. (9) in the same
    frame, to O(dx^2) (in the material frame the error is smaller and its order 1.7-2)."""
    errs = []
    for p in (50, 100, 200):
        m_red, m_fd, pads_red, pads_fd = projected_rhs(p, frame)
        errs.append(abs(m_fd - m_red) / abs(m_red))
        assert np.allclose(pads_fd, pads_red, rtol=0.01, atol=0.0)
    assert errs[0] < 2e-3
    for coarse, fine in itertools.pairwise(errs):
        assert math.log2(coarse / fine) == pytest.approx(2.0, abs=0.2 if frame == "paper" else 0.4)


# --- the beam's spectrum -------------------------------------------------------------
def test_beam_matrix_eigenvalues_are_the_stencil_symbols() -> None:
    """The operator's eigenfrequencies are the grid dispersion relation, mode by mode."""
    prm = Params({"c": 0.0})
    for frame in ("paper", "material"):
        modes = modal.natural_frequencies(variant(prm, frame), 2.0)
        for n in (1, 2, 3, 10):
            for f in modal.grid_frequencies(variant(prm, frame), 2.0, n):
                assert np.min(np.abs(modes.hz - f)) < 1e-9 * max(1.0, f)


def test_beam_frequencies_converge_at_second_order() -> None:
    for frame in ("paper", "material"):
        for n in (1, 2, 3):
            exact = np.array(modal.continuum_frequencies(variant(Params(), frame), 1.0, n))
            err = [
                np.max(np.abs(np.array(modal.grid_frequencies(variant(refined(p), frame), 1.0, n)) - exact))
                for p in (50, 100, 200)
            ]
            assert math.log2(err[0] / err[1]) == pytest.approx(2.0, abs=0.1)
            assert math.log2(err[1] / err[2]) == pytest.approx(2.0, abs=0.1)


def test_eq9_frequency_is_the_geometric_mean_of_the_fd_pair() -> None:
    """The paper's 1.25 Hz at v = 2 (Eq. 9) vs the FD beam: its n = 1 pair is split by the
    gyroscopic 2 v W_xt term (which the single trial function drops), and
    (Omega - v k)(Omega + v k) = Omega^2 - v^2 k^2 is Eq. (9)'s stiffness."""
    prm = paper_study(400)
    f_red = modal.reduced_frequency(paper_study(), 2.0)
    assert f_red == pytest.approx(1.25, abs=0.01)
    lo, hi = modal.grid_frequencies(variant(prm, "paper"), 2.0, 1)
    assert math.sqrt(lo * hi) == pytest.approx(f_red, rel=1e-3)
    assert lo < 0.5 < 4.0 < hi  # neither is 1.25 or 2.50 Hz
    om1 = modal.grid_frequencies(variant(prm, "material"), 2.0, 1)
    assert om1[0] == pytest.approx(om1[1]) == pytest.approx(2.36, abs=0.01)


def test_material_frame_first_mode_is_the_papers_frequency_at_every_speed() -> None:
    """The default (material frame, fitted k): the bare ring's n = 1 is 1.244 Hz at any v (the
    contact springs bring the reduced disc to 1.25), n = 2 is 1.30 Hz, not the paper's 2.50."""
    for v in (0.5, 1.0, 2.0):
        assert modal.grid_frequencies(refined(400), v, 1) == pytest.approx((1.244, 1.244), abs=0.002)
    assert modal.grid_frequencies(refined(400), 1.0, 2)[0] == pytest.approx(1.30, abs=0.01)


def test_compact_axial_stencil_diverges_on_the_grid_at_v2() -> None:
    """The 3-point W_xx makes (d/dt + v d/dx)^2 indefinite near the grid's Nyquist mode."""
    prm = Params()
    compact = modal.natural_frequencies(variant(prm, "paper", "compact"), 2.0)
    consistent = modal.natural_frequencies(variant(prm, "paper", "consistent"), 2.0)
    b, dx = (prm.h / prm.l) ** 2, prm.l / prm.p
    rate = math.sqrt(4.0 * 4.0 / dx**2 - (b * 16.0 / dx**4 + prm.groups.kappa))
    assert compact.growth.max() == pytest.approx(rate, rel=0.01)
    assert compact.mode[np.argmax(compact.growth)] == prm.p // 2
    assert consistent.growth.max() < 0.05


def test_supercritical_modes_grow_by_the_unconvected_damping() -> None:
    """Paper frame: eta1 W_t in the frame of the axial terms feeds modes with v k > Omega."""
    prm = Params()
    modes = modal.natural_frequencies(variant(prm, "paper"), 2.0)
    g = prm.groups
    for n in (3, 5):
        lam = modal.stiffness_eigenvalues(prm)[n]
        vk = 2.0 * math.sin(2 * math.pi * n / prm.p) * prm.p / prm.l
        expect = g.eta1 * (vk - math.sqrt(lam)) / (2.0 * math.sqrt(lam))
        assert np.min(np.abs(modes.growth[modes.mode == n] - expect)) < 0.1 * expect
    assert modal.natural_frequencies(variant(prm, "material"), 2.0).growth.max() < 0.0


# --- the modal view ------------------------------------------------------------------
def test_modal_energy_is_the_beam_energy() -> None:
    prm = Params()
    rng = np.random.default_rng(1)
    w, wd = rng.normal(size=(3, prm.p)), rng.normal(size=(3, prm.p))
    a = modal.beam_matrix(variant(prm.with_(c=0.0), "material"), 0.0)
    k_mat = -a[prm.p :, : prm.p]
    direct = 0.5 * (prm.l / prm.p) * (np.sum(wd**2, axis=1) + np.einsum("ij,jk,ik->i", w, k_mat, w))
    assert np.allclose(modal.modal_energy(w, wd, prm).sum(axis=1), direct, rtol=1e-12)


def test_trial_function_field_is_all_first_mode() -> None:
    prm = Params()
    x = np.arange(prm.p) * prm.l / prm.p
    m = np.array([[0.3], [-1.2]])
    w = m * trial_shape(x, prm.l)
    shares = modal.energy_shares(w, 0.5 * w, prm)
    assert shares[1] == pytest.approx(1.0, abs=1e-12)
    assert modal.trial_capture(w, x, prm.l) == pytest.approx(1.0, abs=1e-12)
    assert np.allclose(modal.trial_projection(w, x, prm.l), m[:, 0])
    # the other half of the n = 1 pair is mode 1 but not the trial function
    w_orth = np.cos(2 * np.pi * x / prm.l + np.pi / 4)[None, :]
    assert modal.energy_shares(w_orth, w_orth, prm)[1] == pytest.approx(1.0)
    assert modal.trial_capture(w_orth, x, prm.l) == pytest.approx(0.0, abs=1e-12)


# --- time integration ------------------------------------------------------------------
def smooth(**kw: float | str) -> Params:
    return Params({"friction": "tanh", "eps": 0.05, "v": 1.0, **kw})


def run_fd(prm: Params, t_end: float, **kw: object) -> Simulator:
    sim = fd_sim(prm, sample_every=10**9, **kw)  # type: ignore[arg-type]
    sim.advance(round(t_end / prm.dt))
    return sim


def test_rk4_is_fourth_order_on_the_fd_system() -> None:
    t_end = 0.4
    finals = [run_fd(smooth(dt=dt), t_end).state for dt in (2e-3, 1e-3, 5e-4, 2.5e-4)]  # 4e-3: pre-asymptotic
    err = [np.max(np.abs(a - finals[-1])) for a in finals[:-1]]
    slopes = [math.log2(err[i] / err[i + 1]) for i in range(len(err) - 1)]
    # the Richardson estimate against the finest run: 2^4 (1 - 1/16) / (1 - 1/16 ...) ~ 4
    assert slopes[0] == pytest.approx(4.0, abs=0.35)


def test_rk4_agrees_with_solve_ivp() -> None:
    prm = smooth()
    sim = run_fd(prm, 0.5)
    ref = solve_ivp(
        lambda t, y: rhs_array(t, y, sim.par),
        (0.0, 0.5),
        fd_sim(prm).state,
        method="DOP853",
        rtol=1e-11,
        atol=1e-12,
    )
    assert ref.success
    scale = np.maximum(1.0, np.abs(ref.y[:, -1]))
    assert np.max(np.abs(sim.state - ref.y[:, -1]) / scale) < 1e-8


def test_dt_beyond_the_rk4_limit_fails_loudly() -> None:
    with pytest.raises(ParamError, match=r"dt=0\.0001 is too large for the FD disc at p=1000"):
        check_step(Params({"p": 1000}))
    check_step(Params({"p": 1000, "dt": 3.5e-5}))


# --- the simulator -----------------------------------------------------------------------
def test_simulate_takes_the_fd_model_through_the_same_entry_point() -> None:
    r = simulate(Params({"model": "fd", "v": 1.0}), t_end=0.5, sample_every=50)
    assert r.ok and r.trace.shape == (101, 30)
    assert r["t"][-1] == pytest.approx(0.5)


def test_fd_chunk_rows_and_whole_field_agree() -> None:
    prm = Params({"v": 1.0})
    sim = fd_sim(prm, sample_every=100)
    sim.advance(2000)
    ch = sim.advance(3000)
    assert set(ch.fields) == set(sim.system.fields) == {"w", "wd"}
    assert ch.fields["w"].shape == ch.fields["wd"].shape == (30, prm.p)
    assert np.allclose(
        ch["M"], modal.trial_projection(ch.fields["w"], sim.system.x_nodes, prm.l), rtol=1e-12, atol=1e-15
    )
    e, th = np.array([load_weights(s, prm.l / prm.p, prm.p) for s in ch["sigma"]]).T
    e = e.astype(int)
    under = (1 - th) * ch.fields["w"][np.arange(30), e] + th * ch.fields["w"][np.arange(30), (e + 1) % prm.p]
    assert np.allclose(ch["w"], under, rtol=1e-12, atol=1e-15)
    assert np.allclose(sim.row(), ch.rows[-1], rtol=1e-12, atol=1e-15)


def test_state_layout_and_regridding() -> None:
    prm = Params()
    sim = fd_sim(prm, state=state14())
    assert sim.state.shape == (12 + 2 * prm.p,)
    assert sim.row()[CH["M"]] == pytest.approx(0.5)  # M of W = 0.5 phi
    sim.set_params(refined(80))
    assert sim.state.shape == (12 + 160,) and sim.system.x_nodes.shape == (80,)
    assert sim.row()[CH["M"]] == pytest.approx(0.5, rel=1e-12)
    with pytest.raises(ValueError, match="needs 112"):
        fd_sim(prm, state=np.zeros(20))


def test_a_refused_dt_leaves_the_running_simulator_as_it_was() -> None:
    """set_params with a dt RK4 refuses on the grid (p = 1000 needs dt <= 4.1e-5) raises ParamError
    before anything changes: the clock, the step count, dt and the state go on as before."""
    sim = fd_sim(refined(1000).with_(dt=2e-5), sample_every=5)
    sim.advance(10)
    t, steps, state = sim.t, sim.steps, sim.state.copy()
    with pytest.raises(ParamError, match=r"dt=0\.0001 is too large for the FD disc at p=1000"):
        sim.set_params(sim.params.with_(dt=1e-4))
    assert (sim.t, sim.steps, sim.params.dt) == (t, steps, 2e-5)
    assert np.array_equal(sim.state, state)
    sim.advance(10)
    assert sim.t == pytest.approx(20 * 2e-5, rel=1e-12)


# --- the pads against the reduced model ----------------------------------------------------
@functools.cache
def fd_run(
    v: float,
    p: int = P0,
    t_end: float = 100.0,
    frame: str | None = None,
    friction_term: bool = True,
    contact: str = "point",
    study: bool = False,
):
    """An FD run at speed v, sampled every 10 steps (rows) and every 100 steps (field); frame None
    is the default (material); ``study`` runs at the earlier study's k and Delta (`PAPER_STUDY`)."""
    prm = paper_study(p, v=v) if study else refined(p, v=v)
    sim = fd_sim(prm, sample_every=10, frame=frame, contact=contact)
    if not friction_term:
        sim.par[B_FRIC] = 0.0
    rows, fields, dfields = [], [], []
    for _ in range(round(t_end / prm.dt) // 100_000):
        ch = sim.advance(100_000)
        rows.append(ch.rows)
        fields.append(ch.fields["w"][::10])
        dfields.append(ch.fields["wd"][::10])
    return np.concatenate(rows), np.concatenate(fields), np.concatenate(dfields), sim


def summary(rows: np.ndarray, t_start: float):
    from stickslip.model.systems.layout import CH

    return summarize(rows[:, CH["t"]], rows[:, CH["x_u"]], rows[:, CH["stick_u"]], t_start=t_start)


@pytest.mark.parametrize("contact", ["point", "distributed"])
def test_fd_limit_cycle_at_v1_matches_the_reduced_model(contact: str) -> None:
    """Frequency, amplitude of x1 and stick fraction within 2 % over t in [50, 100]."""
    fd = summary(fd_run(1.0, contact=contact)[0], 50.0)
    r = cached_run(1.0)
    red = summarize(r["t"], r["x_u"], r["stick_u"], t_start=50.0)
    assert fd.regime == red.regime == "stick-slip"
    assert fd.dominant_hz == pytest.approx(red.dominant_hz, rel=0.02)
    assert fd.amplitude == pytest.approx(red.amplitude, rel=0.02)
    assert fd.stick_fraction == pytest.approx(red.stick_fraction, rel=0.02)


@pytest.mark.slow
def test_halving_dx_moves_the_limit_cycle_frequency_by_under_half_a_percent() -> None:
    coarse = summary(fd_run(1.0)[0], 50.0)
    fine = summary(fd_run(1.0, p=2 * P0)[0], 50.0)
    assert fine.dominant_hz == pytest.approx(coarse.dominant_hz, rel=0.005)


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="material frame, v = 2: the pads' vertical mode meets the disc's n = 2 backward wave (amplitude "
    "rate ~0.8), on top of the friction-slope follower flutter (~0.11), with a point or a distributed "
    "contact; the disc shakes the pads and the run diverges by t ~ 60-85 (docs/fd.md)",
)
@pytest.mark.parametrize("contact", ["point", "distributed"])
def test_fd_pads_settle_at_v2_like_the_reduced_model(contact: str) -> None:
    assert summary(fd_run(2.0, contact=contact)[0], 50.0).regime == "steady"


@pytest.mark.slow
def test_at_v2_the_fd_pads_are_driven_by_the_growing_disc() -> None:
    """What happens instead: the disc's flutter grows out of round-off and shakes the pads
    (no sticking), far above the reduced model's settled state, and growing (until the disc
    diverges at t ~ 60)."""
    rows = fd_run(2.0, t_end=50.0)[0]
    early = summary(rows[rows[:, 0] <= 15.0], 10.0)
    late = summary(rows, 20.0)
    r = cached_run(2.0)
    red = summarize(r["t"], r["x_u"], r["stick_u"], t_start=50.0)
    assert late.stick_fraction == 0.0 and early.stick_fraction == 0.0
    assert late.amplitude > 2.0 * early.amplitude > 1e4 * red.amplitude
    assert late.dominant_hz == pytest.approx(2.6, abs=0.1)  # not the pads' x mode (3.12 Hz)


# --- the paper's claim: only the first mode is excited ---------------------------------------
def shares_of(
    v: float, frame: str, coupled: bool, t_end: float = 60.0, study: bool = False
) -> modal.ModalReport:
    prm = paper_study(v=v) if study else Params({"v": v})
    f0 = prm.groups.eta5 * prm.k_en * prm.y_static
    sim = fd_sim(prm, sample_every=100, frame=frame, coupled=coupled, load=0.0 if coupled else f0)
    chunks = [sim.advance(100_000) for _ in range(round(t_end / prm.dt) // 100_000)]
    t = np.concatenate([c["t"] for c in chunks])
    w = np.concatenate([c.fields["w"] for c in chunks])
    wd = np.concatenate([c.fields["wd"] for c in chunks])
    keep = t >= t_end / 2
    return modal.modal_report(t[keep], w[keep], wd[keep], sim.system.x_nodes, prm)


def test_moving_load_alone_at_v2_in_the_material_frame_is_first_mode() -> None:
    """At the fitted k the n = 1 wave speed Omega_1/k_1 = 1.244 is below v = 2: the load is past
    its resonance, and n = 1 holds about 0.63 of the energy (0.90 at the earlier k = 5.7e7)."""
    rep = shares_of(2.0, "material", coupled=False)
    assert rep.dominant_mode == 1 and rep.first_mode_share > 0.5


@pytest.mark.slow
@pytest.mark.parametrize(("v", "frame"), [(1.0, "paper"), (2.0, "paper"), (1.0, "material")])
def test_moving_load_alone_elsewhere_is_not_first_mode(v: float, frame: str) -> None:
    """Paper frame (load fixed on a resting beam, in effect; the earlier study's k) and material
    frame at v = 1 (the load at the wave speed of n = 12 on the p = 50 grid): not first mode."""
    rep = shares_of(v, frame, coupled=False, study=frame == "paper")
    assert rep.first_mode_share < 0.15 and rep.dominant_mode >= 2


@pytest.mark.slow
@pytest.mark.parametrize(("v", "t_end", "t_from"), [(1.0, 100.0, 50.0), (2.0, 50.0, 10.0)])
def test_coupled_fd_disc_is_not_first_mode_dominated(v: float, t_end: float, t_from: float) -> None:
    """Material frame: n = 4 at v = 1, n = 2-3 at v = 2 (which diverges at t ~ 60)."""
    rows, w, wd, sim = fd_run(v, t_end=t_end)
    t = rows[::10, 0]
    keep = t >= t_from
    rep = modal.modal_report(t[keep], w[keep], wd[keep], sim.system.x_nodes, sim.params)
    assert rep.first_mode_share < 0.05
    # the docstring's modes (measured: 4 at v = 1, 3 at v = 2, where it says n = 2-3), not "2 to 8"
    assert (rep.dominant_mode == 4) if v == 1.0 else (rep.dominant_mode in (2, 3))
    # flutter at the rate of the frozen-contact follower load (0.1 to 0.35 from p = 25 to 200,
    # test_point_contact_frozen_growth_is_bounded_under_refinement): measured 0.234 and 0.235
    assert 0.1 < rep.energy_growth_rate < 0.35


@pytest.mark.parametrize("v", [1.0, 2.0])
def test_the_friction_slope_load_makes_the_disc_flutter(v: float) -> None:
    """Eq. (5)'s eta6 sum F s W_x delta is a follower load: with it a beam mode of the coupled
    system (contact frozen, as the paper's eigen analysis, pad-fixed: the earlier study) has
    Re > 0.1; without it < 0.035."""
    prm = paper_study(v=v)
    with_term = modal.coupled_modes(prm, v, 0.0)
    without = modal.coupled_modes(prm, v, 0.0, friction_term=False)
    beam = with_term.beam_fraction > 0.9
    assert with_term.eigenvalues[beam].real.max() > 0.1
    assert without.eigenvalues[without.beam_fraction > 0.9].real.max() < 0.035


# --- material frame: what makes the disc grow (docs/fd.md, "Findings") ----------------------------
def seeded_growth(
    v: float,
    friction_term: bool,
    springs: bool,
    t_end: float = 100.0,
    t_from: float | None = None,
    **kw: float,
) -> modal.ModalReport:
    """Coupled run from the preload with W seeded at 1e-6 (the pads' own W is 0 without springs);
    the report over [t_from, t_end] (default the second half). ``springs=False`` drops the
    contact's normal force on the disc."""
    from stickslip.model.systems.fd import B_LOAD

    prm = Params({"v": v, **kw})
    state = from_reduced(initial_state(prm), np.arange(prm.p) * prm.l / prm.p, prm.l)
    state[W0 : W0 + prm.p] += 1e-6 * np.random.default_rng(0).standard_normal(prm.p)
    sim = fd_sim(prm, sample_every=100, state=state)
    sim.par[B_FRIC] = sim.par[B_FRIC] if friction_term else 0.0
    sim.par[B_LOAD] = sim.par[B_LOAD] if springs else 0.0
    chunks = [sim.advance(100_000) for _ in range(round(t_end / prm.dt) // 100_000)]
    t = np.concatenate([c["t"] for c in chunks])
    keep = t >= (t_end / 2 if t_from is None else t_from)
    w = np.concatenate([c.fields["w"] for c in chunks])[keep]
    wd = np.concatenate([c.fields["wd"] for c in chunks])[keep]
    return modal.modal_report(t[keep], w, wd, sim.system.x_nodes, prm)


@pytest.mark.parametrize("v", [1.0, 2.0])
def test_material_frame_follower_load_alone_flutters_where_bending_meets_the_foundation(v: float) -> None:
    """No contact springs, only Eq. (5)'s friction-slope term: the disc grows (amplitude rate
    0.11-0.14) in n = 3-4, next to n* = (kappa/b)^(1/4) L / 2 pi = 3.5; without the term too it
    decays at -eta1/2 in every mode."""
    rep = seeded_growth(v, friction_term=True, springs=False)
    assert 0.08 < rep.energy_growth_rate / 2 < 0.2 and rep.dominant_mode in (3, 4)
    calm = seeded_growth(v, friction_term=False, springs=False)
    assert calm.energy_growth_rate / 2 == pytest.approx(-Params().groups.eta1 / 2, rel=0.01)


@pytest.mark.parametrize("v", [0.3, 0.45])
def test_material_frame_moving_springs_alone_do_not_destabilise_below_the_critical_speed(v: float) -> None:
    """Without the friction-slope term, below the ring's lowest wave speed min Omega_n/k_n = 0.50
    the moving contact springs leave the disc (weakly) damped."""
    assert seeded_growth(v, friction_term=False, springs=True).energy_growth_rate < 0.0


def test_material_frame_at_v2_the_pads_vertical_mode_meets_the_n2_backward_wave() -> None:
    """v = 2 without the friction-slope term: seen from the pads, the n = 2 backward wave has the
    frequency v k_2 - Omega_2 = 16.9 /t (2.69 Hz), the pads' vertical mode Omega_y = 2.70 Hz. It
    carries negative energy (v > Omega_2 / k_2 = 0.65), so the two grow together (a moving
    oscillator's anomalous-Doppler instability) at ~0.8 per unit time in amplitude. Detuned by
    v = 1.8 or by a stiffer pad (K_y x 3, Omega_y = 3.8 Hz), it all but goes."""
    res = seeded_growth(2.0, friction_term=False, springs=True, t_end=10.0, t_from=2.0)
    assert res.dominant_mode == 2 and res.energy_growth_rate / 2 > 0.6
    off = seeded_growth(1.8, friction_term=False, springs=True, t_end=10.0, t_from=2.0)
    stiff = seeded_growth(2.0, friction_term=False, springs=True, t_end=10.0, t_from=2.0, k_y=9e7)
    assert off.energy_growth_rate / 2 < 0.15 and stiff.energy_growth_rate / 2 < 0.05
    prm = Params()
    k2 = 4.0 * math.pi / prm.l
    backward = 2.0 * k2 - math.sqrt(modal.stiffness_eigenvalues(prm)[2])
    assert backward / (2 * math.pi) == pytest.approx(2.70, abs=0.03)


# --- why the coupled disc grows, pinned down (docs/fd.md) -------------------------------------
def test_follower_load_growth_is_first_order_mode_by_mode() -> None:
    """Beam + f W_x(sigma) delta(x - sigma) alone, no damping: each mode of the split pair grows at
    f s_n |w_n|^2 / (2 L Omega_n) (`modal.follower_rates`), for a point and a distributed contact."""
    prm = paper_study(100, v=2.0, c=0.0)  # the gyroscopic term splits the pairs
    f = 1e-3
    for contact in ("point", "distributed"):
        ev, vec = np.linalg.eig(modal.follower_matrix(variant(prm, contact=contact), 2.0, f))
        n = modal.dominant_ring_mode(vec[: prm.p, :])
        rates = modal.follower_rates(variant(prm, contact=contact), f)
        for m in range(1, 9):
            assert ev[n == m].real.max() == pytest.approx(rates[m], rel=1e-3)


def test_point_follower_rates_converge_and_peak_where_bending_meets_the_foundation() -> None:
    """The point load is not ill-posed: s_n / Omega_n is bounded, largest where b k^4 = kappa,
    and falls like 1/k above; the rates converge at second order in dx. The pad window cuts
    the modes with k b/2 near pi (|w_n|^2 ~ sinc^2)."""
    f = modal.follower_coefficient(Params({"v": 2.0}), 2.0)
    rates = {p: modal.follower_rates(refined(p, v=2.0), f) for p in (100, 200, 400)}
    prm = refined(400)
    n_star = (prm.groups.kappa / (prm.h / prm.l) ** 2) ** 0.25 * prm.l / (2 * math.pi)
    assert abs(int(np.argmax(rates[400])) - n_star) < 1.0
    assert rates[400][100] < 0.25 * rates[400].max()
    err = [np.max(np.abs(rates[p][1:11] - rates[400][1:11])) for p in (100, 200)]
    assert math.log2(err[0] / err[1]) > 1.5
    dist = modal.follower_rates(variant(prm, contact="distributed"), f)
    assert dist[10] < 0.01 * rates[400][10]  # k b/2 = pi: the window averages the slope away
    assert dist[1:4].min() > 0.7 * rates[400][1:4].min()


def frozen_top(p: int, v: float, contact: str) -> tuple[float, int]:
    cm = modal.coupled_modes(variant(paper_study(p, v=v), contact=contact), v, 0.0)  # pad-fixed, frozen
    beam = cm.beam_fraction > 0.9
    i = int(np.argmax(np.where(beam, cm.eigenvalues.real, -np.inf)))
    return float(cm.eigenvalues[i].real), int(cm.mode[i])


def test_point_contact_frozen_growth_is_bounded_under_refinement() -> None:
    """Contact frozen (pad-fixed): the top beam growth rate stays O(0.1-0.3) from p = 25 to 200,
    no power of 1/dx; which mode carries it moves (near-crossings of the slow branches)."""
    tops = [frozen_top(p, 2.0, "point")[0] for p in (25, 50, 100, 200)]
    assert all(0.1 < r < 0.35 for r in tops)
    assert max(tops) / min(tops) < 2.0


def test_distributed_contact_frozen_growth_converges() -> None:
    """With the load over the pad length the frozen growth is grid-converged (and still > 0)."""
    (r100, _), (r200, n200) = frozen_top(100, 1.0, "distributed"), frozen_top(200, 1.0, "distributed")
    assert r200 == pytest.approx(r100, rel=0.03)
    assert r200 > 0.05 and n200 == 3
    assert frozen_top(200, 2.0, "distributed")[0] < 0.6 * frozen_top(200, 2.0, "point")[0]


@pytest.mark.slow
def test_distributed_contact_frozen_growth_converges_at_v2() -> None:
    (r200, n200), (r400, n400) = frozen_top(200, 2.0, "distributed"), frozen_top(400, 2.0, "distributed")
    assert r400 == pytest.approx(r200, rel=0.01) and n200 == n400 == 3


def growth(p: int, v: float, frame: str, contact: str) -> modal.ModalReport:
    rows, w, wd, sim = fd_run(v, p=p, t_end=150.0, frame=frame, contact=contact, study=True)
    t = rows[::10, 0]
    keep = t >= 100.0
    return modal.modal_report(t[keep], w[keep], wd[keep], sim.system.x_nodes, sim.params)


@pytest.mark.slow
def test_distributed_contact_material_frame_growth_is_grid_converged() -> None:
    """Disc-fixed frame, pads moving: the n = 2 flutter rate is the same at p = 50, 100, 200
    and below the first-order bound 2 max_n (e_n - eta1/2) of `modal.follower_rates`."""
    reps = [growth(p, 1.0, "material", "distributed") for p in (50, 100, 200)]
    rates = [r.energy_growth_rate for r in reps]
    assert max(rates) / min(rates) < 1.05
    assert all(r.dominant_mode == 2 and r.first_mode_share < 0.05 for r in reps)
    f = modal.follower_coefficient(variant(paper_study(v=1.0), contact="distributed"), 1.0)
    bound = 2 * (
        modal.follower_rates(variant(paper_study(200), contact="distributed"), f).max()
        - Params().groups.eta1 / 2
    )
    assert 0.5 * bound < rates[-1] < bound


@pytest.mark.slow
def test_point_contact_paper_frame_growth_does_not_fall_with_refinement() -> None:
    """The open point of the earlier note, measured: paper frame, v = 2, rates 0.1-0.35 at
    p = 50, 100, 200, carried by n = 4-7, never first mode."""
    reps = [growth(p, 2.0, "paper", "point") for p in (50, 100, 200)]
    assert all(0.1 < r.energy_growth_rate < 0.35 for r in reps)
    assert all(4 <= r.dominant_mode <= 7 and r.first_mode_share < 0.02 for r in reps)
