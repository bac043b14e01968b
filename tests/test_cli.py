"""The CLI's JSON contracts: eig and run --sample-every 1."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stickslip.app.recording import rrd

BIN = Path(sys.executable).parent


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "stickslip"), *args], capture_output=True, text=True, timeout=300)


def test_eig_json() -> None:
    r = run("eig", "--v", "1", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["v"] == 1.0
    re = [z["re"] for z in out["eigenvalues"]]
    assert re == sorted(re, reverse=True) and len(re) == 14
    assert out["eigenvalues"][0]["re"] == pytest.approx(0.22, abs=0.005)
    assert out["eigenvalues"][0]["im"] == pytest.approx(19.58, abs=0.005)
    assert out["critical_speed"] == pytest.approx(1.25, abs=0.005)
    assert set(out["frequencies_hz"]) == {"x", "y", "phi"}
    from stickslip.model.description.params import Params
    from stickslip.model.description.units import Units

    hz = Units.of(Params()).hz
    for k, f in out["frequencies_hz"].items():  # cycles per unit; beside them the physical kHz
        assert out["frequencies_khz_physical"][k] == pytest.approx(hz(f) / 1e3, rel=1e-12)


def test_eig_labels_frequencies_as_cycles_per_unit_with_khz_beside() -> None:
    """The paper's 'Hz' are cycles per unit of dimensionless time: eig said "3.117 Hz" (issue 24)."""
    from stickslip.model.analysis import stability
    from stickslip.model.description.params import Params
    from stickslip.model.description.units import Units

    text = run("eig", "--v", "1").stdout
    assert " Hz" not in text
    u, f_x = Units.of(Params()), stability.pad_frequencies_hz(Params())["x"]
    assert f"Omega_x = {f_x:.3f} cycles/unit = {u.hz(f_x) / 1e3:.3f} kHz" in text
    assert f"put v = 1 at {u.speed_m_s(1.0):.0f} m/s, where a car's brake disc slides at 5-40 m/s" in text


def test_eig_table_and_a_bad_speed() -> None:
    r = run("eig", "--v", "2")
    assert r.returncode == 0 and "critical speed" in r.stdout and "stable" in r.stdout
    assert "UNSTABLE (a complex pair: flutter)" in run("eig", "--v", "1").stdout
    paper_frame = ("--set", "frame=paper")  # -4 pi^2 v^2 kept: the disc diverges
    assert "UNSTABLE (a real eigenvalue: static divergence)" in run("eig", "--v", "3", *paper_frame).stdout
    bad = run("eig", "--v", "-1")
    assert bad.returncode == 2 and "v must be in" in bad.stderr


def test_run_can_log_every_step(tmp_path: Path) -> None:
    out = tmp_path / "every.rrd"
    r = run("run", "--t-end", "0.5", "--sample-every", "1", "--frame-rate", "20", "--out", str(out))
    assert r.returncode == 0, r.stderr
    t, _ = rrd.read(out).series("pads/upper/x")
    assert len(t) == 5001 and np.allclose(np.diff(t), 1e-4, atol=2e-9)


def test_a_run_braked_to_rest_has_no_dominant_frequency(tmp_path: Path) -> None:
    """v = 0 from t = 20: the stuck pads hold x (it read '0.000 cycles per unit = 0 Hz')."""
    rest = run("run", "--v", "1", "--set", "decel=-0.05", "--t-end", "40", "--out", str(tmp_path / "r.rrd"))
    assert rest.returncode == 0, rest.stderr
    assert "  dominant      none (no oscillation in the window)\n" in rest.stdout, rest.stdout
    # where the paper's scales put the run, in one line (v0 = 1: 1444 m/s against a car disc's 5-40)
    from stickslip.model.description.params import Params
    from stickslip.model.description.units import Units

    speed = Units.of(Params()).speed_m_s(1.0)
    assert (
        f"  units         the paper's scales (L = 1 m, 1 time unit = 0.692 ms) put v = 1 at {speed:.0f} m/s"
        in rest.stdout
    )


@pytest.mark.parametrize(
    "arg",
    [
        ["--sample-every", "0"],
        ["--frame-rate", "-1"],
        ["--frame-rate", "inf"],
        ["--exaggeration", "nan"],
        ["--out", "x.txt"],
        ["--set", "dt=5e-3"],
        ["--t-end", "1e305"],
        ["--sample-every", "1000000000000"],  # fewer than 4 samples
        ["--t-end", "1e6", "--sample-every", "1"],  # 2.4 TB of trace in memory
    ],
)
def test_run_refuses_bad_options_in_one_line(arg: list[str]) -> None:
    r = run("run", "--t-end", "0.1", *arg)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("arg", "fragment"),
    [
        (["--integrator", "dop853", "--rtol", "0.5"], "--rtol 0.5: must be in [1e-14, 0.01]"),
        (["--integrator", "dopri5", "--rtol", "nan"], "--rtol nan: must be in [1e-14, 0.01]"),
        (["--integrator", "dop853", "--atol", "0"], "--atol 0: must be in (0, 1]"),
        (["--rtol", "1e-9"], "--rtol: only with --integrator dopri5 or dop853"),
        (["--atol", "1e-9"], "--atol: only with --integrator dopri5 or dop853"),
        (
            ["--integrator", "dop853", "--model", "fd", "--friction", "sgn"],
            "--integrator dop853: runs friction=tanh or stick on model=fd; use rk4 for sgn",
        ),
        (["--integrator", "euler"], "invalid choice: 'euler'"),
    ],
)
def test_run_refuses_a_bad_integrator_in_one_line_naming_the_flag(arg: list[str], fragment: str) -> None:
    """The shared --integrator/--rtol/--atol block (app.options): the flag and its range, one line."""
    r = run("run", "--t-end", "0.1", *arg)
    assert r.returncode == 2 and fragment in r.stderr, r.stderr
    assert "Traceback" not in r.stderr
    if "invalid choice" not in fragment:  # argparse's own usage line comes first there
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_the_integrator_options_are_one_block_in_run_sweep_and_continue() -> None:
    """run, sweep, continue and reproduce take the same three flags with the same choices
    (app.options; a pair the model cannot run is one line, before any work), and run's
    --sample-every speaks of steps of dt, not of RK4 steps."""
    from stickslip.app import cli as app_cli

    parser = app_cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices  # type: ignore[union-attr]
    for name in ("run", "sweep", "continue", "reproduce"):
        acts = {a.dest: a for a in sub[name]._actions}
        assert acts["integrator"].choices == ("rk4", "dopri5", "dop853"), name
        # continue: per law; sweep: the faster for the accuracy asked
        assert acts["integrator"].default == (None if name in ("continue", "sweep") else "rk4"), name
        assert acts["rtol"].default is None and acts["atol"].default is None, name
    refused = run(
        "reproduce", "--integrator", "dop853", "--set", "friction=sgn", "--quick", "--out", "/nonexistent/x"
    )
    assert refused.returncode == 2 and "--integrator dop853: runs friction=tanh or stick" in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1, refused.stderr
    helps = {a.dest: a.help for a in sub["run"]._actions}
    assert "RK4 steps" not in helps["sample_every"] and "steps of dt" in helps["sample_every"]


def test_force_runs_above_the_step_limit_with_a_warning(tmp_path: Path) -> None:
    out = tmp_path / "forced.rrd"
    r = run("run", "--t-end", "1", "--set", "dt=2e-3", "--force", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "warning: dt=0.002 is above the limit 0.0005" in r.stderr and out.exists()


def test_a_sampling_too_coarse_for_the_pads_is_warned_about(tmp_path: Path) -> None:
    """Every 0.2 time units cannot resolve the 3.12 Hz pad mode (Nyquist: 0.16): the frequency may alias."""
    r = run("run", "--t-end", "5", "--sample-every", "2000", "--out", str(tmp_path / "coarse.rrd"))
    assert r.returncode == 0, r.stderr
    assert "may be aliased" in r.stderr and "3.12 Hz" in r.stderr
    ok = run("run", "--t-end", "5", "--sample-every", "1000", "--out", str(tmp_path / "fine.rrd"))
    assert ok.returncode == 0 and "aliased" not in ok.stderr
