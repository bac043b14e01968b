"""RK4: fourth-order convergence on a smooth case, agreement with scipy, blow-up reporting."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from stickslip.model.description.params import Params
from stickslip.model.integration.simulate import BlowUp, Simulator, simulate
from stickslip.model.systems.build import build
from stickslip.model.systems.reduced import N_AUX, N_STATE, pack, rhs
from stickslip.model.systems.states import initial_state

ROOT = Path(__file__).resolve().parents[1]
#: A smooth case: regularised friction far from v_r = 0 (the pads slide at v = 2).
SMOOTH = {"v": 2.0, "friction": "tanh", "eps": 0.05}


def final_state(dt: float, t_end: float = 1.0) -> np.ndarray:
    p = Params({**SMOOTH, "dt": dt})
    sim = Simulator(build(p), sample_every=10**9)
    sim.advance(round(t_end / dt))
    return sim.state.copy()


def scipy_reference(t_end: float = 1.0) -> np.ndarray:
    p = Params(SMOOTH)
    par = pack(p)
    ds, aux = np.zeros(N_STATE), np.zeros(N_AUX)

    def f(t: float, s: np.ndarray) -> np.ndarray:
        rhs(t, s, par, ds, aux)
        return ds.copy()

    sol = solve_ivp(f, (0.0, t_end), initial_state(p), method="DOP853", rtol=1e-13, atol=1e-15)
    assert sol.success
    return sol.y[:, -1]


def test_rk4_converges_at_fourth_order() -> None:
    """Error in the pads' x and x' at t = 1 against dt = 2.5e-5: slope 4.

    (y, whose forces are differences of terms ~1e3, reaches round-off ~1e-12
    already at dt = 4e-4, so it would flatten the slope; x does not.)
    """
    dts = [1.6e-3, 8e-4, 4e-4, 2e-4]
    ref = final_state(2.5e-5)
    x_parts = [0, 1, 7, 8]
    errs = [np.max(np.abs(final_state(dt) - ref)[x_parts]) for dt in dts]
    slopes = np.diff(np.log(errs)) / np.diff(np.log(dts))
    assert np.all(slopes > 3.8) and np.all(slopes < 4.2), (errs, slopes)


def test_rk4_agrees_with_dop853() -> None:
    ours = final_state(1e-4)
    ref = scipy_reference()
    scale = np.maximum(np.abs(ref), 1e-3)
    assert np.max(np.abs(ours - ref) / scale) < 1e-7


def test_blowup_is_reported_with_time_and_state() -> None:
    r = simulate(Params({"v": 2.0, "disc": "literal"}), t_end=10.0)
    assert r.status == "blowup"
    assert "t=" in r.message and "M" in r.message
    assert np.isfinite(r.trace).all()
    t_fail = float(r.message.split("t=")[1].split(":")[0])
    assert 0.5 < t_fail < 10.0


def test_advance_raises_blowup_with_partial_chunk() -> None:
    sim = Simulator(build(Params({"v": 2.0, "disc": "literal"})), sample_every=10)
    with pytest.raises(BlowUp) as err:
        sim.advance(200_000)
    assert len(err.value.chunk.rows) > 0
    assert np.isfinite(sim.state).all()


def test_time_does_not_drift_and_chunks_compose() -> None:
    p = Params({"v": 1.0})
    a = Simulator(build(p), sample_every=7)
    rows_a = np.concatenate([a.advance(n).rows for n in (1000, 333, 2667)])
    b = Simulator(build(p), sample_every=7)
    rows_b = b.advance(4000).rows
    assert np.array_equal(rows_a, rows_b)
    assert a.t == pytest.approx(4000 * p.dt, abs=1e-15)


def test_braking_holds_speed_at_zero() -> None:
    sim = Simulator(build(Params({"v": 0.1, "decel": -0.05})), sample_every=1000)
    rows = sim.advance(40_000).rows  # stops at t = 2, runs to t = 4
    v = rows[:, -3]
    assert v.min() == 0.0 and np.all(np.diff(v) <= 0.0)
    v_now, vdot, sigma = sim.speed()
    assert (v_now, vdot) == (0.0, 0.0) and sigma == pytest.approx(0.1 * 2 / 2)
