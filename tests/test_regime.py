"""One regime classifier (`analysis.regime.classify`): its thresholds, and the single runs, the
ensemble's lanes, `check` and the live page all using it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stickslip.app.check_command import DETAIL, EXPECTABLE
from stickslip.app.live.panels.snapshot import REGIME_WORDS
from stickslip.app.sweep.outputs import REGIME_CODE
from stickslip.model.analysis.regime import (
    DECAY_RATIO,
    STEADY_AMPLITUDE,
    STICK_FRACTION_MIN,
    Regime,
    classify,
    decay_ratio,
    summarize,
)
from stickslip.model.description.params import Params
from stickslip.model.ensemble.lanes import run_lanes
from stickslip.model.integration.simulate import simulate
from stickslip.model.systems.reduced import pack
from stickslip.model.systems.states import initial_state


def test_thresholds() -> None:
    a = 10 * STEADY_AMPLITUDE
    assert classify(0.5 * STEADY_AMPLITUDE, 0.5) == Regime.STEADY  # at rest, whatever the flag says
    assert classify(a, STICK_FRACTION_MIN) == Regime.STICK_SLIP
    assert classify(a, 0.0, 0.99 * DECAY_RATIO) == Regime.DECAYING
    assert classify(a, 0.0, DECAY_RATIO) == Regime.OSCILLATING
    assert classify(a, 0.0) == Regime.OSCILLATING  # decay unknown: not called decaying
    assert classify(a, 0.0, 2.0) == Regime.OSCILLATING  # growing
    assert classify(math.nan, 0.0) == Regime.BLOWUP
    assert classify(a, 0.5, blown_up=True) == Regime.BLOWUP
    t = np.linspace(0.0, 10.0, 1001)
    assert decay_ratio(np.exp(-0.5 * t) * np.sin(20 * t)) == pytest.approx(math.exp(-2.5), rel=0.05)
    assert math.isnan(decay_ratio(np.ones(5)))


def test_every_consumer_names_every_regime() -> None:
    assert set(EXPECTABLE) == {str(r) for r in Regime} - {Regime.BLOWUP}
    assert set(DETAIL) == set(EXPECTABLE)
    assert set(REGIME_WORDS) == set(Regime)
    assert set(REGIME_CODE) == set(Regime)


@pytest.mark.parametrize(("v", "regime"), [(1.0, Regime.STICK_SLIP), (2.0, Regime.DECAYING)])
def test_single_run_and_ensemble_lane_agree(v: float, regime: Regime) -> None:
    """The same run, the same window [15, 30]: simulate + summarize and an ensemble lane give
    the same regime (v = 1 sticks; v = 2 decays towards the equilibrium at Re = -0.27, still
    above STEADY_AMPLITUDE after 15 time units from the preload state)."""
    p = Params({"v": v})
    n_tr = n_rec = round(15.0 / p.dt)
    r = simulate(p, t_end=30.0, sample_every=10)
    s = summarize(r["t"], r["x_u"], r["stick_u"], t_start=15.0)
    lane = run_lanes(initial_state(p)[None, :], pack(p)[None, :], p.dt, n_tr, n_rec).summaries[0]
    assert s.regime == lane.regime == regime
