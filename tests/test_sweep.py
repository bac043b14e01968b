"""Sweeps: the critical speed found by continuation, the hysteresis, the 2-D map, and the
same numbers whether the work runs serially, with prange or on a real Dask cluster (even
when one of its workers is killed mid-sweep)."""

from __future__ import annotations

import functools
import json
import math
import os
import signal
import time

import numpy as np
import pytest

from stickslip.app import cli
from stickslip.app.options import CliError, parse_range
from stickslip.app.sweep.cluster import run_sweep
from stickslip.model.analysis import stability
from stickslip.model.description.params import ParamError, Params
from stickslip.model.ensemble.sweep import SweepError, SweepSpec, make_jobs
from stickslip.model.ensemble.sweep_result import GROWTH_MIN, compare


@functools.cache
def linear_v_c() -> float:
    """The stability analysis's critical speed at the defaults (1.2476; the paper's 1.25, to its
    printed digits, is asserted in tests/test_physics.py and tests/test_calibration.py)."""
    v_c = stability.critical_speed(Params())
    assert v_c is not None
    return v_c


# --- the description -------------------------------------------------------------------
def test_parse_range() -> None:
    assert parse_range("2:0.5:4") == (2.0, 1.5, 1.0, 0.5)
    assert parse_range("1.2") == (1.2,)
    for bad in ("2:0.5", "a:b:3", "2:1:0"):
        with pytest.raises(CliError):
            parse_range(bad)


@pytest.mark.parametrize(
    "kw",
    [
        {"direction": "sideways"},
        {"speeds": (0.0, 1.0)},
        {"param_key": "nonsense", "param_values": (1.0,)},
        {"param_key": "delta", "param_values": (-1.0,)},
        {"param_key": "dt", "param_values": (1e-4,)},
        {"base": Params({"decel": -0.01})},
        {"t_ramp": -1.0},
        {"t_ramp": 200.0},  # longer than the transient (150)
    ],
)
def test_bad_sweeps_fail_at_the_boundary(kw: dict) -> None:
    args = {"base": Params(), "speeds": (1.0, 2.0), **kw}
    with pytest.raises(ParamError):
        SweepSpec(**args)


def test_sweep_errors_name_the_field_and_the_cli_names_the_flag() -> None:
    """The model's message names the SweepSpec field; the command line renders its flag instead."""
    with pytest.raises(SweepError) as info:
        SweepSpec(Params(), (1.0,), t_record=0.0)
    assert str(info.value) == "t_record 0: must be a finite time > 0"
    assert info.value.render({"t_record": "--t-record"}) == "--t-record 0: must be a finite time > 0"


def test_jobs_cover_every_lane_once() -> None:
    spec = SweepSpec(Params(), parse_range("2:0.5:7"), "independent", "delta", (12.0, 16.0))
    jobs = make_jobs(spec, chunk_lanes=5)
    lanes = [(lane.speeds[0], lane.value) for job in jobs for lane in job.lanes]
    assert len(lanes) == len(set(lanes)) == 14
    both = make_jobs(SweepSpec(Params(), (1.0, 2.0, 1.5), "both"), chunk_lanes=64)
    (job,) = both
    assert [lane.speeds for lane in job.lanes] == [(2.0, 1.5, 1.0), (1.0, 1.5, 2.0)]


def test_cli_rejects_bad_input_with_exit_2(capsys) -> None:
    assert cli.main(["sweep", "--v", "2:0.5"]) == 2
    assert "START:STOP:N" in capsys.readouterr().err
    assert cli.main(["sweep", "--v", "2:1:3", "--param", "bogus=1:2:2"]) == 2
    assert cli.main(["sweep", "--v", "2:1:3", "--table", "x.txt"]) == 2


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--executor", "serial", "--scheduler", "tcp://127.0.0.1:1"], "needs --executor dask"),
        (["--executor", "prange", "--scheduler", "tcp://127.0.0.1:1"], "needs --executor dask"),
        (["--executor", "prange", "--workers", "5"], "--workers 5 sizes a local Dask cluster"),
        (["--executor", "serial", "--workers", "1"], "--workers 1 sizes a local Dask cluster"),
        (["--workers", "0"], "--workers 0: must be in [1,"),
        (["--t-transient", "-1"], "--t-transient -1: must be a finite time >= 0"),
        (["--t-transient", "inf"], "--t-transient inf"),
        (["--t-record", "nan"], "--t-record nan"),
        (["--t-record", "0"], "--t-record 0: must be a finite time > 0"),
        (["--integrator", "dopri5", "--rtol", "1"], "--rtol 1: must be in [1e-14, 0.01]"),
        (["--integrator", "rk4", "--atol", "1e-9"], "--atol: only with --integrator dopri5 or dop853"),
    ],
)
def test_contradictory_or_non_finite_options_are_refused(argv: list[str], fragment: str, capsys) -> None:
    assert cli.main(["sweep", "--v", "2:1:3", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0], err


def test_an_interrupted_sweep_keeps_its_finished_points_marked_partial(tmp_path) -> None:
    """Ctrl-C (or SIGTERM raised as KeyboardInterrupt) in the second job: the first job's points survive."""
    import pyarrow.csv as pcsv

    from stickslip.app.sweep.outputs import write_table

    spec = SweepSpec(Params(), parse_range("2:0.5:6"), "independent", t_transient=2.0, t_record=2.0)
    full = run_sweep(spec, "serial", chunk_lanes=2)
    first = make_jobs(spec, 2)[0]

    def interrupt(done: int, total: int) -> None:
        if done > first.run_steps:
            raise KeyboardInterrupt

    cut = run_sweep(spec, "serial", chunk_lanes=2, progress=interrupt)
    assert cut.partial and not full.partial
    kept = {lane.speeds[0] for lane in first.lanes}
    assert {p.v for p in cut.points} == kept
    assert compare(cut.points, [p for p in full.points if p.v in kept])
    write_table(cut, tmp_path / "cut.csv")
    rows = pcsv.read_csv(tmp_path / "cut.csv").to_pylist()
    assert len(rows) == 2 and all(r["partial"] is True for r in rows)


# --- executors give the same numbers ------------------------------------------------------
SMALL = SweepSpec(Params(), parse_range("0.6:2.0:24"), "independent", t_transient=10.0, t_record=10.0)


@pytest.fixture(scope="module")
def serial_small():
    return run_sweep(SMALL, "serial", chunk_lanes=16)


def test_serial_and_prange_are_identical(serial_small) -> None:
    par = run_sweep(SMALL, "prange")
    assert par.chunks == 1 and serial_small.chunks == 2
    assert compare(serial_small.points, par.points)
    assert {p.regime for p in par.points} >= {"stick-slip", "steady"}


def test_continuation_chunking_does_not_change_numbers() -> None:
    spec = SweepSpec(Params(), (1.4, 1.0, 0.8), "both", "delta", (13.0, 15.0), t_transient=5.0, t_record=5.0)
    one = run_sweep(spec, "prange")
    split = run_sweep(spec, "serial", chunk_lanes=1)
    assert one.chunks == 1 and split.chunks == 4
    assert compare(one.points, split.points)


def test_a_ramped_chain_moves_v_continuously_and_lands_on_each_speed() -> None:
    """t_ramp: the chain's state at the end of a ramp is the jump's only where the ramp is zero
    time; a ramp ends at the new speed (the hold after it runs at v itself: the record's dominant
    frequency and the contact position follow), and chunking still changes no number."""
    from stickslip.model.systems.reduced import pack

    kw = {"t_transient": 6.0, "t_record": 4.0}
    ramp = SweepSpec(Params(), (1.0, 1.1, 1.2), "up", t_ramp=3.0, **kw)
    jump = SweepSpec(Params(), (1.0, 1.1, 1.2), "up", **kw)
    assert ramp.n_ramp == 30_000 and jump.n_ramp == 0
    assert SweepSpec(Params(), (1.0, 1.2), "independent", t_ramp=3.0, **kw).n_ramp == 0
    r, j = run_sweep(ramp, "serial").points, run_sweep(jump, "serial").points
    assert np.array_equal(r[0].final_state, j[0].final_state)  # the first speed has no ramp
    assert not np.allclose(r[1].final_state, j[1].final_state, rtol=1e-6, atol=1e-9)
    # the ramp by hand: v from 1.0 to 1.1 over 3 units (dv/dt = 1/30), then 3 + 4 units at 1.1
    from stickslip.model.ensemble.lanes import run_lanes

    p, dt = Params(), Params().dt
    state = r[0].final_state[None]
    sigma = math.fmod(1.0 * 10.0, p.l)
    state = run_lanes(state, pack(p.with_(v=1.1), v0=1.0, decel=0.1 / 3.0, sigma_ref=sigma)[None],
                      dt, 29_998, 2, threads=1).final_state  # fmt: skip
    sigma = math.fmod(sigma + 1.05 * 3.0, p.l)
    end = run_lanes(state, pack(p.with_(v=1.1), v0=1.1, decel=0.0, sigma_ref=sigma)[None],
                    dt, 30_000, 40_000, threads=1).final_state[0]  # fmt: skip
    assert np.allclose(end, r[1].final_state, rtol=0.0, atol=1e-12)
    assert compare(run_sweep(ramp, "prange").points, run_sweep(ramp, "serial", chunk_lanes=1).points)


@pytest.fixture(scope="module")
def cluster():
    from dask.distributed import Client, LocalCluster

    lc = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    client = Client(lc)
    yield client
    client.close()
    lc.close()


def test_dask_local_cluster_is_identical_to_serial(cluster, serial_small) -> None:
    res = run_sweep(SMALL, "dask", client=cluster, chunk_lanes=16)
    assert res.chunks == 2
    assert compare(serial_small.points, res.points)


def test_killing_a_worker_mid_sweep_loses_no_points(cluster) -> None:
    spec = SweepSpec(Params(), parse_range("0.6:2.0:16"), "independent", "delta", (12.0, 14.5, 17.0, 20.0),
                     t_transient=20.0, t_record=10.0)  # fmt: skip
    reference = run_sweep(spec, "prange")  # also fills the numba cache the workers load
    pids = cluster.run(os.getpid)
    killed: list[int] = []

    def kill_one(done: int, total: int) -> None:
        if not killed and done < total:  # the first chunk is back, others are running
            pid = next(iter(pids.values()))
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    res = run_sweep(spec, "dask", client=cluster, chunk_lanes=16, progress=kill_one)
    assert killed, "no worker was killed: the sweep finished in one chunk"
    time.sleep(0.5)
    with pytest.raises(ProcessLookupError):
        os.kill(killed[0], 0)
    assert len(res.points) == spec.n_points == 64
    assert compare(reference.points, res.points)


# --- the physics ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def fig8_sweep():
    """The paper's Fig. 8 protocol and its reverse: 2 -> 0.5 and back, 31 speeds, 2.5e6 steps each."""
    return run_sweep(SweepSpec(Params(), parse_range("2:0.5:31"), "both"), "prange")


@pytest.mark.slow
def test_down_sweep_finds_the_linear_critical_speed(fig8_sweep) -> None:
    v_c = fig8_sweep.linear_critical[None]
    assert v_c == pytest.approx(linear_v_c(), abs=1e-3)
    top = fig8_sweep.max_stick_slip_speed("down")
    assert abs(top - v_c) <= 0.05
    for p in fig8_sweep.for_direction("down"):
        assert (p.regime == "stick-slip") == (p.v <= top)  # stick-slip below, none above
        if p.v > v_c + 0.03:
            assert p.regime == "steady"  # the relative equilibrium
    assert abs(fig8_sweep.onset_speed("down") - v_c) <= 0.05


@pytest.mark.slow
def test_up_sweep_shows_the_hysteresis(fig8_sweep) -> None:
    v_c = fig8_sweep.linear_critical[None]
    up = fig8_sweep.max_stick_slip_speed("up")
    # the subcritical Hopf: stick-slip coexists with stable sliding up to the fold of cycles, 2.113
    # (docs/continuation.md; a slow up ramp keeps it to 2.10, loses it at 2.15), above this grid's top:
    # so every speed of the up sweep, v_c + 0.75 included, is stick-slip (it was: any up > v_c + 0.5)
    assert up == max(fig8_sweep.spec.speeds) == 2.0
    assert all(p.regime == "stick-slip" for p in fig8_sweep.for_direction("up"))
    rows = [r for r in fig8_sweep.rows() if r["direction"] == "up" and r["regime"] == "stick-slip"]
    assert max(r["v_minus_linear_critical"] for r in rows) == pytest.approx(up - v_c)
    # the stick-slip cycle grows with speed while it lasts, and keeps its frequency
    amps = [p.amplitude for p in fig8_sweep.for_direction("up")]
    assert np.all(np.diff(amps) > 0)
    at1 = next(p for p in fig8_sweep.for_direction("up") if p.v == 1.0)
    assert at1.dominant_hz == pytest.approx(3.09, abs=0.03)


@pytest.mark.slow
def test_two_dimensional_map_follows_the_linear_critical_curve() -> None:
    """v x preload: the onset of instability sits on the eigenvalue curve: at or below it, and at or
    above every grid speed whose linear growth rate the sweep can see in its window (twice its
    threshold GROWTH_MIN; at delta = 18 the grid speed 1.35 grows at only 0.0018, 0.003 below v_c)."""
    speeds = parse_range("1.6:0.8:17")
    spec = SweepSpec(
        Params(), speeds, "independent", "delta", (11.0, 14.5, 18.0), t_transient=50.0, t_record=50.0
    )
    res = run_sweep(spec, "prange")
    step = abs(speeds[1] - speeds[0])
    curve = [res.linear_critical[val] for val in spec.values]
    assert np.all(np.diff(curve) > 0.05)  # more preload, more friction force: a higher critical speed
    for val, v_c in zip(spec.values, curve, strict=True):
        onset = res.onset_speed("independent", val)
        prm = Params({"delta": val})
        visible = [v for v in speeds if v < v_c and stability.max_real_part(prm, v) > 2.0 * GROWTH_MIN]
        assert max(visible) <= onset <= v_c, (val, onset, v_c)
        assert onset >= v_c - 2.0 * step
        assert all(p.regime == "steady" for p in res.for_direction("independent", val) if p.v > v_c + step)


def test_cli_json_and_outputs(tmp_path, capsys) -> None:
    argv = ["sweep", "--v", "2:0.6:3", "--direction", "both", "--t-transient", "10", "--t-record", "5",
            "--executor", "prange", "--json", "--png", str(tmp_path / "f.png"),
            "--table", str(tmp_path / "t.parquet"), "--out", str(tmp_path / "d.rrd")]  # fmt: skip
    assert cli.main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["linear_critical_speed"] == pytest.approx(linear_v_c(), abs=1e-3)
    assert set(out["directions"]) == {"down", "up"}
    down = out["directions"]["down"]
    assert len(down["points"]) == 3
    assert down["max_stick_slip_speed"] == max(
        (p["v"] for p in down["points"] if p["regime"] == "stick-slip"), default=None
    )
    import pyarrow.parquet as pq

    assert pq.read_table(tmp_path / "t.parquet").num_rows == 6
    assert (tmp_path / "f.png").stat().st_size > 10_000
    from rerun.chunk import RrdReader

    entities = {c.entity_path for c in RrdReader(tmp_path / "d.rrd").stream().to_chunks()}
    assert "/fig8/down" in entities and "/critical/linear" in entities


# --- the cycle's own stability ----------------------------------------------------------
def test_floquet_multipliers_of_the_stick_slip_cycle() -> None:
    """At v = 1 the cycle is stable: one multiplier is 1 (the phase), one more is 1 (the pads'
    relative phase, neutral), all others inside the circle.

    The shooting runs in the pads' symmetric subspace (floquet.py, docs/continuation.md), where the
    cycle is isolated: it converges after floquet.T_SETTLE, and from a shorter settling the same."""
    from stickslip.model.cycles.floquet import RESIDUAL_MAX, T_SETTLE, floquet
    from stickslip.model.integration.simulate import simulate

    p = Params({"v": 1.0})
    start = simulate(p, t_end=30.0, keep_trace=False).final_state
    f = floquet(p, 1.0, start, t_settle=T_SETTLE)
    # declared only once the shooting has converged: the orbit closes to RESIDUAL_MAX of its scale,
    # and the margin 1 - |mu| is ten times the monodromy's own error (the trivial multiplier's |mu - 1|)
    assert f.residual < RESIDUAL_MAX <= 1e-8, f"shooting did not converge: residual {f.residual:.1e}"
    assert abs(f.trivial - 1.0) < 1e-4 and abs(f.phase - 1.0) < 1e-4
    assert 1.0 / f.period == pytest.approx(3.09, abs=0.03)  # the stick-slip frequency
    assert f.stable and 0.9 < f.max_modulus < 1.0
    assert 1.0 - f.max_modulus > 10.0 * abs(f.trivial - 1.0)
    assert f.converged and f.verdict is True
    short = floquet(p, 1.0, start, t_settle=10.0)  # less settled: the same cycle, the same verdict
    assert short.residual < RESIDUAL_MAX and short.verdict is True
    assert short.max_modulus == pytest.approx(f.max_modulus, abs=1e-4)  # the anti block: FD to ~1e-5


def test_an_output_is_written_whole_or_not_at_all(tmp_path) -> None:
    from stickslip.app.paths import whole

    target = tmp_path / "t.csv"
    with pytest.raises(KeyboardInterrupt), whole(target) as tmp:  # SIGTERM halfway through the write
        tmp.write_text("half")
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []
    with whole(target) as tmp:
        tmp.write_text("all")
    assert target.read_text() == "all" and list(tmp_path.iterdir()) == [target]
