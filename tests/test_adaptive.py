"""The adaptive integrators (`integration.adaptive`): order across the stick law's switches, the RK4
grid of their traces, the disc's stop, the CLI, and the JIT switch.

The convergence tests fit -d log(error) / d log(evaluations) over a tolerance range against a run
at rtol 1e-13: a pair that stepped across the stick law's switches (scipy's, or ours without the
event location) is first order there, whatever its tolerance; located, dop853 keeps ~8.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stickslip.model.description.params import ParamError, Params
from stickslip.model.integration.sections import crossings
from stickslip.model.integration.simulate import Result, simulate
from stickslip.model.systems.layout import IY
from stickslip.model.systems.states import initial_state
from tests.helpers import jit_off_and_on

BIN = Path(sys.executable).parent
T_END = 10.0
TOLS = (1e-6, 1e-8, 1e-10)
REF = 1e-13


def _run(friction: str, integrator: str, rtol: float, **kw: object) -> Result:
    params = Params({"friction": friction, "v": 1.0, "t_end": T_END, **kw})
    return simulate(params, integrator=integrator, rtol=rtol, atol=rtol * 1e-2, sample_every=1)


@pytest.fixture(scope="module")
def runs() -> dict[tuple[str, str, float], Result]:
    """dop853 on both laws and dopri5 on the stick law at TOLS and the reference tolerance."""
    out = {}
    for friction, integrator in (("stick", "dop853"), ("tanh", "dop853"), ("stick", "dopri5")):
        for rtol in (*TOLS, REF):
            out[friction, integrator, rtol] = _run(friction, integrator, rtol)
    return out


def _level(res: Result) -> float:
    late = res["t"] > T_END / 2
    return float(0.5 * (res["x_u"][late].max() + res["x_u"][late].min()))


def _period(res: Result, level: float) -> float:
    """The spacing of the last two downward crossings of x_u through ``level`` before T_END."""
    c = crossings(res["t"], res["x_u"], res["xd_u"], level)
    return float(c[-1] - c[-2])


def _order(errors: list[float], evals: list[int]) -> float:
    return float(-np.polyfit(np.log(evals), np.log(errors), 1)[0])


@pytest.mark.parametrize(
    ("friction", "integrator", "min_order"),
    [("stick", "dop853", 4), ("tanh", "dop853", 4), ("stick", "dopri5", 4)],
)
def test_period_and_state_converge_with_the_pairs_order(runs, friction, integrator, min_order) -> None:  # type: ignore[no-untyped-def]
    ref = runs[friction, integrator, REF]
    level, scale = _level(ref), np.abs(ref.trace[:, 1:15]).max(axis=0)
    period_err, state_err, evals = [], [], []
    for rtol in TOLS:
        r = runs[friction, integrator, rtol]
        period_err.append(abs(_period(r, level) - _period(ref, level)))
        state_err.append(float(np.max(np.abs(r.final_state - ref.final_state) / scale)))
        evals.append(r.stats["rhs_evals"])
    assert state_err[-1] < 1e-8 and period_err[-1] < 1e-10, (state_err, period_err)
    assert _order(state_err, evals) >= min_order, (state_err, evals)
    assert _order(period_err, evals) >= min_order, (period_err, evals)
    if friction == "stick":  # the runs at 1e-8 and below located the same switches: 2 per pad and cycle
        assert {runs[friction, integrator, tol].stats["events"] for tol in TOLS[1:]} == {ref.stats["events"]}
        assert ref.stats["events"] >= 4 * 15  # the stick-slip starts at t ~ 4.5


def test_stick_period_meets_rk4s_limit(runs) -> None:  # type: ignore[no-untyped-def]
    """The same law as RK4's, band and all: RK4's period tends to dop853's as dt -> 0.

    RK4 steps across the switches, so its error is first order and erratic (where a switch falls
    inside a step): measured at t ~ 10, 5.4e-7, 2.4e-7, 7.6e-8 for dt = 1e-4, 5e-5, 2.5e-5. It
    stays within 6e-3 dt + 5e-8 of dop853's; dop853's moved by 3e-7 would break the bound at 1e-4.
    """
    ref = runs["stick", "dop853", REF]
    level = _level(ref)
    p_ref = _period(ref, level)
    errors = {}
    for dt in (1e-4, 5e-5, 2.5e-5):
        rk4 = simulate(Params({"v": 1.0, "t_end": T_END, "dt": dt}), sample_every=round(1e-4 / dt))
        errors[dt] = abs(_period(rk4, level) - p_ref)
    assert all(err < 6e-3 * dt + 5e-8 for dt, err in errors.items()), errors
    assert errors[1e-4] > 2.5 * errors[2.5e-5], errors  # it converges (towards dop853's value)


def test_trace_is_rk4s_grid_and_agrees_with_it(runs) -> None:  # type: ignore[no-untyped-def]
    """Rows at the same times and channels as RK4's (recordings, spectra and check see no
    difference), and the same motion to RK4's own error (tanh: 4th order, ~1e-9 of x here)."""
    ada = runs["tanh", "dop853", 1e-10]
    rk4 = simulate(Params({"friction": "tanh", "v": 1.0, "t_end": T_END}), sample_every=1)
    assert ada.trace.shape == rk4.trace.shape
    np.testing.assert_array_equal(ada["t"], rk4["t"])
    x_scale = np.abs(rk4["x_u"]).max()
    assert np.max(np.abs(ada["x_u"] - rk4["x_u"])) < 1e-5 * x_scale
    stick = runs["stick", "dop853", 1e-10]
    assert 0.02 < stick["stick_u"].mean() < 0.2  # the stuck phases are in the trace's stick channel


def test_braking_through_the_stop() -> None:
    """From v = 2 braked to rest at t = 5: the stop is a located event, the pads come to rest with the
    disc, and the run converges (dop853 at 1e-8 against 1e-12)."""
    p = Params({"v": 2.0, "decel": -0.4, "t_end": 7.0})
    loose = simulate(p, integrator="dop853", rtol=1e-8, atol=1e-10, keep_trace=False)
    tight = simulate(p, integrator="dop853", rtol=1e-12, atol=1e-14, keep_trace=False)
    assert loose.ok and tight.ok
    assert tight.stats["events"] >= 1  # the stop (and the pads' sticking after it)
    assert np.max(np.abs(tight.final_state[7:9])) < 1e-6  # x' of both pads: at rest with the disc
    assert np.max(np.abs(loose.final_state - tight.final_state)) < 1e-7 * np.max(np.abs(tight.final_state))


def test_contact_is_located() -> None:
    """The upper pad lifted off the disc (y_u = 1e-3, gap > 0) comes back into contact: the kink of P
    is located (one event, the same at every tolerance) and the run keeps its order through it."""
    p = Params({"friction": "tanh", "v": 1.0, "t_end": 0.5})
    state = initial_state(p)
    state[IY] = 1e-3
    runs = {
        tol: simulate(p, integrator="dop853", rtol=tol, atol=tol * 1e-2, state=state) for tol in (*TOLS, REF)
    }
    ref = runs.pop(REF)
    scale = np.abs(ref.trace[:, 1:15]).max(axis=0)
    errors = [float(np.max(np.abs(r.final_state - ref.final_state) / scale)) for r in runs.values()]
    assert ref["P_u"][0] == 0.0 and np.all(ref["P_u"][1:] < 0.0)  # off at t = 0, pressed after
    assert {r.stats["events"] for r in runs.values()} == {ref.stats["events"]} == {1}
    assert errors[-1] < 1e-9 and _order(errors, [r.stats["rhs_evals"] for r in runs.values()]) >= 4, errors


def test_bad_tolerance_and_model_are_refused() -> None:
    with pytest.raises(ParamError, match="rtol"):
        simulate(Params({"t_end": 0.1}), integrator="dop853", rtol=1.0)
    with pytest.raises(ParamError, match="on model=fd; use rk4 for sgn"):
        simulate(Params({"t_end": 0.1, "model": "fd", "p": 8, "friction": "sgn"}), integrator="dopri5")
    with pytest.raises(ParamError, match="integrator"):
        simulate(Params({"t_end": 0.1}), integrator="euler")


def test_cli_run_reports_the_integrator(tmp_path: Path) -> None:
    out = tmp_path / "run.rrd"
    args = ["run", "--integrator", "dop853", "--t-end", "6", "--out", str(out), "--json"]
    proc = subprocess.run([str(BIN / "stickslip"), *args], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    s = json.loads(proc.stdout)
    assert s["integrator"] == "dop853" and s["rhs_evals"] > 0 and s["events"] > 0
    assert s["steps"]["accepted"] > 0 and s["steps"]["rejected"] >= 0 and s["grid_steps"] == 60_000
    assert out.stat().st_size > 0
    bad = subprocess.run(
        [str(BIN / "stickslip"), "run", "--integrator", "dop853", "--rtol", "0.5", "--out", str(out)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert bad.returncode == 2 and "rtol" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1, (
        bad.stderr
    )


def test_jit_off_gives_the_compiled_numbers() -> None:
    """NUMBA_DISABLE_JIT=1 runs the same kernel as Python: a short stick-law run through its first
    switches agrees to rounding."""
    code = (
        "import sys, numpy as np\n"
        "from stickslip.model.description.params import Params\n"
        "from stickslip.model.integration.simulate import simulate\n"
        "r = simulate(Params({'t_end': 0.05, 'v': 0.2}),"
        " integrator='dop853', sample_every=50)\n"
        "np.save(sys.argv[1], np.concatenate([r.final_state, [r.stats['events'], r.stats['rhs_evals']]]))\n"
    )
    off, on = jit_off_and_on(code)
    assert off[-2] == on[-2] >= 2  # the same switches
    # fused multiply-adds may flip an accept/reject decision (an error norm within rounding of 1); the
    # steps after it then differ (no growth right after a rejection): 460 against 503 evaluations
    assert abs(off[-1] - on[-1]) <= 0.12 * on[-1]
    np.testing.assert_allclose(off[:-2], on[:-2], rtol=1e-6, atol=1e-9)
