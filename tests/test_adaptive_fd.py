"""The adaptive pairs on the FD disc (`integration.adaptive.FD`): the tanh law at v = 1 on a coarse
ring (p = 10), against the Richardson extrapolation of fine RK4 runs; the error test's tolerance met
and the pair's order; the trace and the fields on RK4's grid; the stick law's switches located
(the pair's order kept, RK4's first order converging to it); the sgn law refused; the CLI; the JIT
switch.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stickslip.model.description.params import ParamError, Params
from stickslip.model.integration.simulate import Chunk, Result, Simulator, simulate
from stickslip.model.systems.fd import W0
from tests.helpers import jit_off_and_on

BIN = Path(sys.executable).parent
P = 10
T_END = 10.0
BASE = {"model": "fd", "p": P, "friction": "tanh", "v": 1.0, "t_end": T_END}
TOLS = (1e-6, 1e-8, 1e-10, 1e-12)
MOTION = [0, 1, 6, 7]  # x_u, x_l, x_u', x_l' in the FD state
RK4_DT = (5e-5, 2.5e-5)


def _scale(res: Result) -> np.ndarray:
    """The peaks of the pads' x and x' over a run (the error's scale), and of the beam's W and W'."""
    pads = [np.abs(res[name]).max() for name in ("x_u", "x_l", "xd_u", "xd_l")]
    return np.array(pads)


def _errors(state: np.ndarray, ref: np.ndarray, scale: np.ndarray) -> tuple[float, float]:
    """(the pads' x and x' error, each relative to its peak; the beam's W, W' error relative to its
    peak at t_end)."""
    pads = float(np.max(np.abs(state[MOTION] - ref[MOTION]) / scale))
    beam = slice(W0, None)
    return pads, float(np.max(np.abs(state[beam] - ref[beam])) / np.max(np.abs(ref[beam])))


@pytest.fixture(scope="module")
def reference() -> dict[str, object]:
    """RK4 at dt = 5e-5 and 2.5e-5, Richardson-extrapolated (order 4), and dop853 at TOLS."""
    base = Params(BASE)
    rk4 = [simulate(base.with_(dt=dt), sample_every=round(1e-2 / dt)) for dt in RK4_DT]
    coarse, fine = rk4[0].final_state, rk4[1].final_state
    ref = fine + (fine - coarse) / (2.0**4 - 1.0)
    runs = {
        tol: simulate(base, integrator="dop853", rtol=tol, atol=tol * 1e-2, keep_trace=False) for tol in TOLS
    }
    return {"ref": ref, "scale": _scale(rk4[1]), "rk4_coarse": coarse, "runs": runs}


def _order(errors: list[float], evals: list[int]) -> float:
    return float(-np.polyfit(np.log(evals), np.log(errors), 1)[0])


def test_the_fd_pair_meets_the_tolerance_and_converges_with_its_order(reference) -> None:  # type: ignore[no-untyped-def]
    """dop853 on the FD disc against RK4's Richardson value at t = 10. The pads' x and x' meet rtol
    (to a small factor) over rtol 1e-6 .. 1e-10 and their error falls with the pair's order against
    the evaluations (fit >= 4); at rtol 1e-10 they beat RK4 at dt = 5e-5 with a tenth of its work.
    The beam's W, W' (lightly damped grid modes, small beside the pads' motion: measured 2e-5 of
    their peak at rtol 1e-8, where the pads are at 5e-8) converge too, with order >= 4 over rtol
    1e-8 .. 1e-12, to below 1e-8 of their peak at 1e-12 (docs/integration.md, "The FD disc")."""
    ref, scale, runs = reference["ref"], reference["scale"], reference["runs"]
    pads, beam, evals = [], [], []
    for tol, r in runs.items():
        assert r.ok, r.message
        e_pads, e_beam = _errors(r.final_state, ref, scale)
        pads.append(e_pads)
        beam.append(e_beam)
        evals.append(r.stats["rhs_evals"])
        assert e_pads < 50.0 * tol, (tol, e_pads)
    assert _order(pads[:3], evals[:3]) >= 4.0, (pads, evals)
    assert _order(beam[1:], evals[1:]) >= 4.0 and beam[-1] < 1e-8, (beam, evals)
    rk4_err = _errors(reference["rk4_coarse"], ref, scale)[0]  # dt = 5e-5: 4 * 200,000 evaluations
    assert pads[2] < rk4_err and evals[2] < 0.1 * 4 * round(T_END / RK4_DT[0]), (pads, rk4_err, evals)


class _Fields:
    """An observer keeping every chunk's fields (the recorder's view of them)."""

    def __init__(self) -> None:
        self.w: list[np.ndarray] = []

    def start(self, sim: Simulator) -> None:
        pass

    def chunk(self, chunk: Chunk) -> None:
        self.w.append(chunk.fields["w"])

    def end(self, result: Result) -> None:
        pass


def test_the_fd_trace_and_fields_come_on_rk4s_grid() -> None:
    """The rows at RK4's times with the same channels, the fields W, W' at the nodes with them, and
    the same motion as RK4's to its own error."""
    base = Params({**BASE, "t_end": 2.0})
    seen = {name: _Fields() for name in ("rk4", "dop853")}
    tol = {"rk4": {}, "dop853": {"rtol": 1e-11, "atol": 1e-13}}
    res = {}
    for name in seen:
        res[name] = simulate(
            base, integrator=name, observers=(seen[name],), sample_every=50, chunk_steps=7_000, **tol[name]
        )
    ada, rk4 = res["dop853"], res["rk4"]
    assert ada.ok and ada.trace.shape == rk4.trace.shape
    np.testing.assert_array_equal(ada["t"], rk4["t"])
    w_ada, w_rk4 = np.concatenate(seen["dop853"].w), np.concatenate(seen["rk4"].w)
    assert w_ada.shape == w_rk4.shape == (rk4.trace.shape[0] - 1, P)
    w_peak = np.abs(w_rk4).max()
    assert w_peak > 0.0 and np.max(np.abs(w_ada - w_rk4)) < 1e-6 * w_peak
    assert np.max(np.abs(ada["x_u"] - rk4["x_u"])) < 1e-6 * np.abs(rk4["x_u"]).max()
    assert ada.stats["integrator"] == "dop853" and ada.stats["steps"]["accepted"] > 0


def test_the_stick_law_on_the_fd_disc_keeps_the_pairs_order() -> None:
    """The stick law on p = 10 to t = 6 (its first stuck phases from t ~ 4.5): each pad's switches
    located (`modes.fd_region`), the pads' x and x' converge with dop853's order over rtol 1e-6 ..
    1e-10 against rtol 1e-13, and RK4, first order on this law, tends to the same state as dt halves."""
    params = Params({**BASE, "friction": "stick", "t_end": 6.0})
    ref = simulate(params, integrator="dop853", rtol=1e-13, atol=1e-15, sample_every=100)
    scale = _scale(ref)
    assert ref.ok and ref.stats["events"] >= 20, ref.stats
    errs, evals = [], []
    for tol in TOLS[:3]:
        r = simulate(params, integrator="dop853", rtol=tol, atol=tol * 1e-2, sample_every=100)
        assert r.stats["events"] == ref.stats["events"], (tol, r.stats)
        errs.append(_errors(r.final_state, ref.final_state, scale)[0])
        evals.append(r.stats["rhs_evals"])
    order = -np.polyfit(np.log(evals), np.log(errs), 1)[0]
    assert errs[-1] < 1e-9 and order >= 4, (errs, evals, order)
    rk4 = [_errors(simulate(params.with_(dt=dt), sample_every=100).final_state, ref.final_state, scale)[0]
           for dt in (2e-5, 1e-5)]  # fmt: skip
    assert rk4[1] < 1e-4 and 0.35 < rk4[1] / rk4[0] < 0.65, rk4  # first order, to the pair's state


def test_the_sgn_law_on_the_fd_disc_is_refused_in_one_line() -> None:
    with pytest.raises(ParamError, match="runs friction=tanh or stick on model=fd; use rk4 for sgn") as exc:
        simulate(Params({**BASE, "friction": "sgn", "t_end": 0.1}), integrator="dopri5")
    assert "\n" not in str(exc.value)


def test_cli_runs_the_fd_disc_with_the_pair(tmp_path: Path) -> None:
    out = tmp_path / "fd.rrd"
    common = ["run", "--model", "fd", "--set", f"p={P}", "--v", "1", "--t-end", "1", "--out", str(out)]
    proc = subprocess.run(
        [str(BIN / "stickslip"), *common, "--friction", "tanh", "--integrator", "dop853", "--json"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    s = json.loads(proc.stdout)
    assert s["integrator"] == "dop853" and s["rhs_evals"] > 0 and s["grid_steps"] == 10_000
    assert s["steps"]["accepted"] > 0 and s["events"] == 0 and out.stat().st_size > 0
    stick = subprocess.run(
        [str(BIN / "stickslip"), *common, "--friction", "stick", "--integrator", "dopri5", "--json"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert stick.returncode == 0, stick.stderr
    assert json.loads(stick.stdout)["integrator"] == "dopri5"
    bad = subprocess.run(
        [str(BIN / "stickslip"), *common, "--friction", "sgn", "--integrator", "dop853"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr
    assert "--integrator dop853: runs friction=tanh or stick on model=fd; use rk4 for sgn" in bad.stderr


def test_a_ring_too_fine_for_rk4s_dt_runs_on_either_pair(tmp_path: Path) -> None:
    """p = 1000 at the default dt = 1e-4: RK4 refuses it in one line (the ring's fastest mode
    needs dt <= 4.1e-5), from the simulator and from `stickslip run`; dopri5 and dop853, whose steps
    follow their error test (dt is only their sample grid), run it, and agree with RK4 at an allowed
    dt = 2e-5 on the same grid of rows."""
    fine = Params({**BASE, "p": 1000, "t_end": 0.02})
    with pytest.raises(ParamError, match=r"dt=0\.0001 is too large for the FD disc at p=1000"):
        simulate(fine)
    ref = simulate(fine.with_(dt=2e-5), sample_every=50)
    scale = np.abs(ref.final_state).max()
    for name in ("dopri5", "dop853"):
        res = simulate(fine, integrator=name, sample_every=10, rtol=1e-10, atol=1e-12)
        assert res.ok and res.trace.shape == ref.trace.shape
        np.testing.assert_allclose(res["t"], ref["t"], rtol=0, atol=1e-12)
        assert np.max(np.abs(res.final_state - ref.final_state)) < 1e-6 * scale, name
        assert np.max(np.abs(res["x_u"] - ref["x_u"])) < 1e-6 * np.abs(ref["x_u"]).max(), name
    out = tmp_path / "fine.rrd"
    run = [str(BIN / "stickslip"), "run", "--model", "fd", "--set", "p=1000", "--friction", "tanh"]
    run += ["--t-end", "0.01", "--sample-every", "10", "--out", str(out)]
    refused = subprocess.run(run, capture_output=True, text=True, timeout=600)
    assert refused.returncode == 2 and len(refused.stderr.strip().splitlines()) == 1, refused.stderr
    assert "dt=0.0001 is too large for the FD disc at p=1000" in refused.stderr
    ran = subprocess.run([*run, "--integrator", "dop853"], capture_output=True, text=True, timeout=600)
    assert ran.returncode == 0, ran.stderr
    assert out.stat().st_size > 0


def test_jit_off_gives_the_compiled_numbers_on_the_fd_disc() -> None:
    """NUMBA_DISABLE_JIT=1 runs the same FD kernel as Python: a short run agrees to rounding."""
    code = (
        "import sys, numpy as np\n"
        "from stickslip.model.description.params import Params\n"
        "from stickslip.model.integration.simulate import simulate\n"
        f"r = simulate(Params({{'model': 'fd', 'p': {P}, 'friction': 'tanh', 't_end': 0.02}}),"
        " integrator='dop853', sample_every=50)\n"
        "np.save(sys.argv[1], np.concatenate([r.final_state, r.trace[-1], [r.stats['rhs_evals']]]))\n"
    )
    off, on = jit_off_and_on(code)
    assert abs(off[-1] - on[-1]) <= 0.02 * on[-1]  # fused multiply-adds may move a rejection
    np.testing.assert_allclose(off[:-1], on[:-1], rtol=1e-6, atol=1e-12)
