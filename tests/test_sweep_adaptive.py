"""Sweeps on an adaptive pair (`ensemble.adaptive_lanes`): the same summary as the RK4 lanes, the period
to the stick law's converged value, the row measures against a known signal, and the command line's
choice of integrator."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from stickslip.app import cli
from stickslip.app.sweep.cli import choose_integrator
from stickslip.app.sweep.cluster import run_sweep
from stickslip.model.analysis.regime import Regime
from stickslip.model.description.params import Params
from stickslip.model.ensemble.adaptive_lanes import ROW_DT, extremes, summarize_rows
from stickslip.model.ensemble.points import faster_integrator, rk4_accuracy
from stickslip.model.ensemble.sweep import SweepError, SweepSpec
from stickslip.model.ensemble.sweep_result import compare
from stickslip.model.integration.simulate import simulate

#: The stick law's v = 1 period (docs/integration.md: one cycle's, near t = 65, dop853 at rtol 1e-13).
PERIOD_V1 = 0.323678503193
#: How much one cycle's period differs from the next at v = 1 (4e-8 to 7e-8 measured at rtol 1e-12):
#: the cycle is periodic only to that (the disc's contact position moves on, incommensurate with it).
CYCLE_SPREAD = 7e-8
#: From the perturbed equilibrium, v = 1 is in stick-slip by t = 60 (v = 2 settles).
WINDOW = {"t_transient": 60.0, "t_record": 10.0}


def test_row_measures_find_a_sines_extremes_and_period_between_rows() -> None:
    """x = c + A sin(w t) on rows ROW_DT apart: the Hermite extremes are c +- A (error ~(w h)^4 / 384),
    the period from the mid-level crossings 2 pi / w, the amplitude A, no growth, no stick."""
    w, a, c = 2 * math.pi / PERIOD_V1, 0.05, 0.01
    t = 3.0 + np.arange(0, round(10.0 / ROW_DT) + 1) * ROW_DT
    x, xd = c + a * np.sin(w * t), a * w * np.cos(w * t)
    xe, te, kind = extremes(t, x, xd)
    assert np.all(np.abs(xe - (c + a * kind)) < 1e-9 * a)
    assert np.all(np.abs(np.sin(w * te) - kind) < 1e-12)  # at the peaks of the sine
    s, fig8 = summarize_rows(t, x, xd, np.zeros(t.size - 1), 8.0)
    assert s.regime == Regime.OSCILLATING and s.stick_fraction == 0.0
    assert abs(s.amplitude - a) < 1e-9 * a and abs(s.growth_rate) < 1e-8
    assert abs(1.0 / s.dominant_hz - PERIOD_V1) < 1e-12
    assert np.array_equal(fig8[0], xe[-fig8[0].size :])


@pytest.fixture(scope="module")
def both_ways() -> tuple:
    """v = 1 (stick-slip) and v = 2 (steady), independent points: RK4 lanes and dop853 at rtol 1e-10."""
    base = SweepSpec(Params(), (1.0, 2.0), "independent", **WINDOW)
    pair = SweepSpec(
        Params(), (1.0, 2.0), "independent", **WINDOW, integrator="dop853", rtol=1e-10, atol=1e-12
    )
    return run_sweep(base, "serial"), run_sweep(pair, "serial")


def test_the_adaptive_sweep_reports_what_the_rk4_lanes_report(both_ways) -> None:
    """Same regimes (stick-slip at 1, steady at 2); at v = 1 the amplitude, extremes and frequency
    within RK4's error at dt = 1e-4 (2e-7 in the amplitude, 3e-6 in the period), the stick fraction
    within the rows' granularity, as many Fig. 8 samples."""
    rk4, pair = both_ways
    assert (
        [p.regime for p in rk4.points]
        == [p.regime for p in pair.points]
        == [Regime.STICK_SLIP, Regime.STEADY]
    )
    p, q = rk4.points[0], pair.points[0]
    scale = p.amplitude
    assert abs(q.amplitude - p.amplitude) < 1e-6 * scale
    assert abs(q.x_min - p.x_min) < 1e-6 * scale and abs(q.x_max - p.x_max) < 1e-6 * scale
    assert abs(q.dominant_hz - p.dominant_hz) < 1e-5 * p.dominant_hz
    assert abs(q.stick_fraction - p.stick_fraction) < 1e-3
    assert abs(q.growth_rate) < 1e-6 and abs(p.growth_rate) < 1e-6
    assert len(q.fig8) == len(p.fig8) > 20 and abs(q.fig8.max() - p.fig8.max()) < 1e-6 * scale
    assert abs(q.fig8.min() - p.fig8.min()) < 1e-6 * scale
    steady = pair.points[1]
    assert steady.amplitude < 1e-5 and steady.dominant_hz == 0.0


def test_the_adaptive_sweeps_period_at_v1_is_converged(both_ways) -> None:
    """The v = 1 period (the mean over the record window) to 1e-9 of the same window of a dop853 run at
    rtol 1e-12 with a row every 5e-4, measured the same way; within a cycle's spread of the documented
    cycle's period. RK4's lanes at dt = 1e-4 are 6e-7 short."""
    rk4, pair = both_ways
    t_tr, t_end = WINDOW["t_transient"], WINDOW["t_transient"] + WINDOW["t_record"]
    fine = simulate(Params({"v": 1.0, "init": "equilibrium", "t_end": t_end}), integrator="dop853",
                    rtol=1e-12, atol=1e-14, sample_every=5)  # fmt: skip
    k = fine["t"] >= t_tr - 1e-9
    ref, _ = summarize_rows(fine["t"][k], fine["x_u"][k], fine["xd_u"][k], fine["stick_u"][k][1:],
                            t_tr + 0.5 * WINDOW["t_record"])  # fmt: skip
    period, period_ref = 1.0 / pair.points[0].dominant_hz, 1.0 / ref.dominant_hz
    assert abs(period - period_ref) < 1e-9, (period, period_ref)
    assert abs(period - PERIOD_V1) < CYCLE_SPREAD
    assert abs(1.0 / rk4.points[0].dominant_hz - period_ref) > 3e-7


def test_threads_and_serial_give_the_same_numbers_in_the_same_order() -> None:
    """Down and up chains over 1.1 and 1.0 with a ramp, serial and on the thread pool: bit-identical,
    in the RK4 path's order (speed step, then lane)."""
    spec = SweepSpec(Params(), (1.1, 1.0), "both", t_transient=2.0, t_record=2.0, t_ramp=1.0,
                     integrator="dop853")  # fmt: skip
    serial, pooled = run_sweep(spec, "serial"), run_sweep(spec, "prange")
    assert compare(serial.points, pooled.points) and len(serial.points) == 4
    assert [(p.direction, p.v, p.step) for p in serial.points] == [
        ("down", 1.1, 0), ("up", 1.0, 0), ("down", 1.0, 1), ("up", 1.1, 1)
    ]  # fmt: skip


def test_a_spec_refuses_a_pair_it_cannot_run() -> None:
    with pytest.raises(SweepError, match=r"integrator 'euler': must be one of rk4, dopri5, dop853"):
        SweepSpec(Params(), (1.0,), integrator="euler")
    with pytest.raises(SweepError, match=r"integrator dop853: the adaptive pairs run friction=tanh or stick"):
        SweepSpec(Params({"friction": "sgn"}), (1.0,), integrator="dop853")
    with pytest.raises(SweepError, match=r"rtol 0 / atol 1e-10: rtol must be in \[1e-14, 0.01\]"):
        SweepSpec(Params(), (1.0,), integrator="dopri5", rtol=0.0)


def _choice(*argv: str) -> tuple[str, str]:
    args = cli.build_parser().parse_args(["sweep", "--v", "2:1:3", *argv])
    how, why = choose_integrator(args, Params())
    return how.said(), why


def test_left_out_the_integrator_is_the_faster_for_the_accuracy_asked() -> None:
    """rk4 by default and where its dt already gives the rtol asked (3e-6 at dt = 1e-4); dop853 beyond."""
    assert rk4_accuracy(1e-4) == pytest.approx(3e-6)
    assert faster_integrator(None, 1e-4) == faster_integrator(1e-5, 1e-4) == "rk4"
    assert faster_integrator(1e-7, 1e-4) == "dop853" and faster_integrator(1e-7, 1e-6) == "rk4"
    said, why = _choice()
    assert said == "rk4" and why.startswith("the default: RK4 at dt=0.0001")
    assert _choice("--rtol", "1e-4")[0] == "rk4"
    said, why = _choice("--rtol", "1e-9")
    assert said == "dop853 (rtol 1e-09, atol 1e-10)" and "the faster for --rtol 1e-09" in why
    assert _choice("--atol", "1e-12")[0] == "dop853 (rtol 1e-08, atol 1e-12)"
    assert _choice("--integrator", "dopri5")[0] == "dopri5 (rtol 1e-08, atol 1e-10)"


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--integrator", "dop853", "--set", "friction=sgn"],
         "--integrator dop853: the adaptive pairs run friction=tanh or stick, not friction=sgn; use rk4"),
        (["--rtol", "1e-9", "--set", "friction=sgn"],
         "--rtol 1e-09: asks for more than RK4 at dt=0.0001 gives the period to ~3e-06"),
        (["--integrator", "rk4", "--rtol", "1e-9"], "--rtol: only with --integrator dopri5 or dop853"),
        (["--rtol", "1e-20"], "--rtol 1e-20: must be in [1e-14, 0.01]"),
    ],
)  # fmt: skip
def test_bad_integrator_combinations_are_one_line(argv: list[str], fragment: str, capsys) -> None:
    assert cli.main(["sweep", "--v", "2:1:3", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0], err


def test_the_command_runs_the_pair_and_says_so(capsys) -> None:
    argv = ["sweep", "--v", "1.2:1.1:2", "--direction", "independent", "--t-transient", "1",
            "--t-record", "1", "--executor", "serial", "--rtol", "1e-9", "--json"]  # fmt: skip
    assert cli.main(argv) == 0
    run = json.loads(capsys.readouterr().out)["run"]
    assert run["integrator"] == "dop853" and run["rtol"] == 1e-9 and run["dt"] is None
    assert run["integrator_choice"].startswith("the faster for --rtol 1e-09")
    assert cli.main(argv[:-3]) == 0
    out = capsys.readouterr().out
    assert "rk4 (dt 0.0001) vector lanes" in out and "integrator: rk4, the default" in out
