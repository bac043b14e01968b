"""The ensemble kernel: the same numbers as the single-run kernel (its elementary functions:
tests/test_vecmath.py)."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from stickslip.model.analysis.limits import MAX_ABS
from stickslip.model.analysis.regime import STEADY_AMPLITUDE, STICK_FRACTION_MIN, summarize
from stickslip.model.description.params import Params
from stickslip.model.ensemble import lanes as E
from stickslip.model.ensemble.sweep import SweepSpec
from stickslip.model.integration.simulate import simulate
from stickslip.model.systems.reduced import pack
from stickslip.model.systems.states import initial_state

RNG = np.random.default_rng(7)


@pytest.mark.parametrize("law", ["sgn", "tanh", "stick"])
def test_sign_value_as_selects_equals_the_friction_law(law: str) -> None:
    """The ensemble's branch-free twin of `model.description.friction.sign_value`, value for value."""
    from stickslip.model.description.friction import LAW_CODES, sign_value

    code, v_stick, eps = LAW_CODES[law], 1e-3, 1e-4
    v_r = np.r_[RNG.normal(0.0, 2e-3, 5000), 0.0, v_stick, -v_stick]
    s_req = np.r_[RNG.normal(0.0, 1.5, v_r.size - 3), 1.0, -1.0, 0.5]

    @njit
    def both(f, g, v_r, s_req):
        out = np.empty((v_r.size, 4))
        for i in range(v_r.size):
            a, b = f(v_r[i], code, eps, v_stick, s_req[i]), g(v_r[i], code, eps, v_stick, s_req[i])
            out[i, 0], out[i, 1] = a[0], 1.0 if a[1] else 0.0
            out[i, 2], out[i, 3] = b[0], 1.0 if b[1] else 0.0
        return out

    out = both(E.sign_value_select, sign_value, v_r, s_req)
    assert np.array_equal(out[:, :2], out[:, 2:])
    assert 0 < out[:, 1].sum() < v_r.size  # both stuck and slipping contacts were seen


def _lanes(cases: list[Params]) -> tuple[np.ndarray, np.ndarray]:
    return np.array([initial_state(q) for q in cases]), np.array([pack(q) for q in cases])


CASES = [
    Params({"v": 2.0, "init": "equilibrium"}),  # settles
    Params({"v": 1.0}),  # stick-slip, stick law, fast variant
    Params({"v": 1.0, "friction": "tanh"}),  # regularised law, general variant
    Params({"v": 1.0, "stribeck_exp": 1.5}),  # pow in Eq. (6), general variant
]
T_TR, T_REC = 30.0, 30.0


@pytest.fixture(scope="module")
def wide_and_single():
    """The four cases as lanes of one vector block, and each through `simulate`."""
    st, pa = _lanes(CASES)
    dt = CASES[0].dt
    run = E.run_lanes(st, pa, dt, round(T_TR / dt), round(T_REC / dt), narrow=False)
    singles = [simulate(q, t_end=T_TR + T_REC, sample_every=10) for q in CASES]
    return run, singles


def test_steady_lane_matches_the_single_run_kernel(wide_and_single) -> None:
    run, singles = wide_and_single
    ref = singles[0].final_state
    assert np.max(np.abs(run.final_state[0] - ref)) < 1e-12 * np.max(np.abs(ref))
    assert run.summaries[0].regime == "steady"
    assert run.summaries[0].growth_rate < 0.0


@pytest.mark.parametrize("k", [1, 2, 3])
def test_stick_slip_lanes_match_the_single_run_statistics(wide_and_single, k: int) -> None:
    run, singles = wide_and_single
    r = singles[k]
    ref = summarize(r["t"], r["x_u"], r["stick_u"], t_start=T_TR)
    got = run.summaries[k]
    assert got.regime == ref.regime == "stick-slip"
    assert got.amplitude == pytest.approx(ref.amplitude, rel=1e-3)
    assert got.dominant_hz == pytest.approx(ref.dominant_hz, abs=0.01)
    assert got.stick_fraction == pytest.approx(ref.stick_fraction, abs=0.01)
    # polynomial vs libm functions: the trajectories still agree closely after 60 time units
    assert np.max(np.abs(run.final_state[k] - r.final_state)) < 1e-8


def test_fig8_samples_are_the_extremes_of_x(wide_and_single) -> None:
    run, _ = wide_and_single
    s, x = run.summaries[1], run.fig8[1]
    assert len(x) == E.RING
    assert x.max() == pytest.approx(s.x_max, abs=1e-5)
    assert x.min() == pytest.approx(s.x_min, abs=1e-5)


def test_narrow_lane_is_the_single_run_kernel_to_rounding() -> None:
    """The same kernel on the same time grid; compiled inside the parallel lanes, LLVM may contract
    other multiply-adds than in the standalone chunk, so the two agree to rounding, not bitwise."""
    q = CASES[1]
    st, pa = _lanes([q])
    run = E.run_lanes(st, pa, q.dt, 50_000, 50_000, narrow=True)
    ref = simulate(q, t_end=10.0, sample_every=1000, keep_trace=False)
    scale = np.maximum(np.abs(ref.final_state), 1e-12)
    assert np.max(np.abs(run.final_state[0] - ref.final_state) / scale) < 1e-12


def test_a_lane_does_not_depend_on_its_block_mates() -> None:
    """With the lane step chosen for the whole call, a lane's numbers are bitwise its own; the
    general and the fast step agree to rounding (LLVM contracts multiply-adds differently in
    the two), which is why a sweep picks one for all its points (`SweepSpec.general`)."""
    st, pa = _lanes(CASES)
    n = 20_000
    assert E.needs_general(pa) and not E.needs_general(pa[1:2])
    together = E.run_lanes(st, pa, CASES[0].dt, n, n, narrow=False)
    alone = E.run_lanes(st[1:2], pa[1:2], CASES[0].dt, n, n, narrow=False, general=True)
    assert np.array_equal(together.final_state[1], alone.final_state[0])
    assert together.summaries[1] == alone.summaries[0]
    fast = E.run_lanes(st[1:2], pa[1:2], CASES[0].dt, n, n, narrow=False)
    scale = np.maximum(np.abs(fast.final_state[0]), 1e-12)
    assert np.max(np.abs(fast.final_state[0] - alone.final_state[0]) / scale) < 1e-9


def test_a_sweep_picks_one_lane_step_for_all_its_points() -> None:
    base = Params()
    assert not SweepSpec(base=base, speeds=(1.0, 1.2)).general
    assert SweepSpec(base=base.with_(friction="tanh"), speeds=(1.0,)).general
    mixed = SweepSpec(base=base, speeds=(1.0,), param_key="stribeck_exp", param_values=(1.0, 1.5))
    assert mixed.general


def test_a_diverging_lane_stops_alone() -> None:
    """The literal disc (Eq. 9 as printed) diverges; its lane blows up, the others carry on."""
    cases = [Params({"v": 1.0, "disc": "literal"}), CASES[0]]
    st, pa = _lanes(cases)
    run = E.run_lanes(st, pa, cases[0].dt, 10, 100_000, narrow=False)
    assert run.summaries[0].regime == "blowup"
    assert 0.0 < run.summaries[0].fail_time < 10.0
    assert np.all(np.abs(run.final_state[0]) < MAX_ABS)
    assert run.summaries[1].regime == "steady"


@pytest.mark.parametrize(
    ("amp", "frac", "regime"),
    [(1e-6, 0.5, "steady"), (1e-3, 0.0, "oscillating"), (1e-3, STICK_FRACTION_MIN, "stick-slip")],
)
def test_regime_uses_the_analysis_thresholds(amp: float, frac: float, regime: str) -> None:
    assert E.regime_of(amp, frac) == regime
    assert STEADY_AMPLITUDE < 1e-3


def test_the_block_accessors_are_as_wide_as_the_model() -> None:
    """ensemble.block writes its gathers out at constant offsets: their widths must be the model's."""
    from stickslip.model.ensemble import block
    from stickslip.model.ensemble.lanes import N_KIN
    from stickslip.model.systems.reduced import N_PAR, N_STATE

    assert block.WIDTHS == {"state": N_STATE, "par": N_PAR, "kin": N_KIN}
    a = np.arange(N_PAR * block.BLOCK, dtype=float)
    for i in (0, 5, block.BLOCK - 1):
        assert block.lane_par(a, i) == tuple(a[i :: block.BLOCK])
        assert block.lane_state(a, i) == tuple(a[i :: block.BLOCK][:N_STATE])
        out = np.zeros_like(a)
        block.store_state(out, i, block.lane_state(a, i))
        assert np.array_equal(out[i :: block.BLOCK][:N_STATE], a[i :: block.BLOCK][:N_STATE])
