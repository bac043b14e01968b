"""The live app without a browser: geometry, the command queue, pause/step/reset, the port,
the panel's axes and Campbell grid, start-up, failures, exit codes and the CLI's refusals."""

from __future__ import annotations

import socket
import subprocess
import threading
import time

import numpy as np
import pytest
import trimesh

from stickslip.app import geometry as geo
from stickslip.app.live import STEP_TIME, LiveSim
from stickslip.app.server import PortBusy, serve
from stickslip.model.description.params import Params
from stickslip.model.systems.layout import CH


# --- geometry ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def scene() -> geo.Scene:
    return geo.build_scene(Params())


def test_disc_is_watertight_with_the_papers_dimensions(scene: geo.Scene) -> None:
    mesh = trimesh.Trimesh(scene.disc.vertices, scene.disc.faces, process=False)
    assert mesh.is_watertight and mesh.is_winding_consistent
    r, w, h = scene.disc.radius, scene.disc.width, scene.disc.thickness
    assert r == pytest.approx(1.0 / (2 * np.pi)) and w == pytest.approx(8e-4 / 0.016) and h == 0.016
    assert mesh.volume == pytest.approx(2 * np.pi * r * w * h, rel=2e-3)


def test_deformation_changes_only_z_and_keeps_the_vertex_count(scene: geo.Scene) -> None:
    w = geo.mode_deflection(scene.disc.theta, 3e-4)
    flat = geo.disc_vertices(scene, np.zeros_like(w), 0.0, 2000.0)
    bent = geo.disc_vertices(scene, w, 0.0, 2000.0)
    assert bent.shape == flat.shape == scene.disc.vertices.shape
    assert np.array_equal(bent[:, :2], flat[:, :2])
    dz = bent[:, 2] - flat[:, 2]
    assert np.allclose(dz, w[scene.disc.column] * scene.h * 2000.0, atol=1e-7)
    assert np.abs(dz).max() > 0


def test_rotation_turns_the_disc_about_z(scene: geo.Scene) -> None:
    w = np.zeros(len(scene.disc.theta))
    a = geo.disc_vertices(scene, w, 0.0, 1.0)
    b = geo.disc_vertices(scene, w, float(geo.disc_angle(0.25, 1.0)), 1.0)  # a quarter turn
    assert np.allclose(b[:, 0], a[:, 1], atol=1e-6) and np.allclose(b[:, 1], -a[:, 0], atol=1e-6)
    assert np.array_equal(a[:, 2], b[:, 2])


def test_pads_grip_the_disc_from_both_sides(scene: geo.Scene) -> None:
    up = geo.pad_vertices(scene, 0, 0.0, scene.y_static[0], 0.0, 0.0, 2000.0)
    lo = geo.pad_vertices(scene, 1, 0.0, scene.y_static[1], 0.0, 0.0, 2000.0)
    h = scene.disc.thickness
    assert up[:, 2].min() == pytest.approx(h / 2, abs=1e-6)  # resting on the top face
    assert lo[:, 2].max() == pytest.approx(-h / 2, abs=1e-6)  # against the bottom face
    r = scene.disc.radius
    assert up[:, 0].mean() == pytest.approx(r, abs=1e-6)  # over the ring, at world angle 0
    moved = geo.pad_vertices(scene, 0, 0.02, scene.y_static[0], 0.0, 0.0, 2000.0)
    # x slides it along the disc's direction of motion, which is -y at the contact (app/geometry.py)
    assert np.allclose(moved[:, 1] - up[:, 1], -0.02 * scene.length, atol=1e-6)
    mesh = trimesh.Trimesh(up, scene.pad.faces, process=False)
    assert mesh.is_watertight and mesh.volume == pytest.approx(0.1 * 0.05 * 0.01, rel=1e-6)


# --- the simulation thread -----------------------------------------------------------
def wait_for(pred, timeout: float = 30.0) -> None:
    deadline = time.time() + timeout
    while time.time() < deadline:
        if pred():
            return
        time.sleep(0.02)
    raise AssertionError("condition not reached")


@pytest.fixture
def live():
    sim = LiveSim(Params({"v": 1.0}), rate=50.0)
    sim.start()
    yield sim
    sim.stop()


def test_pause_stops_time_and_play_resumes(live: LiveSim) -> None:
    wait_for(lambda: live.snapshot().t > 0.5)
    live.post("pause")
    wait_for(lambda: not live.snapshot().playing)
    t1 = live.snapshot().t
    time.sleep(0.3)
    assert live.snapshot().t == t1
    live.post("play")
    wait_for(lambda: live.snapshot().t > t1 + 0.5)


def test_step_advances_one_step_time_while_paused(live: LiveSim) -> None:
    live.post("pause")
    wait_for(lambda: not live.snapshot().playing)
    t1 = live.snapshot().t
    live.post("step")
    wait_for(lambda: live.snapshot().t > t1)
    time.sleep(0.1)
    assert live.snapshot().t == pytest.approx(t1 + STEP_TIME, abs=1e-9)
    assert not live.snapshot().playing


def test_reset_returns_to_the_initial_state(live: LiveSim) -> None:
    wait_for(lambda: live.snapshot().t > 0.5)
    live.post("pause")
    live.post("reset")
    wait_for(lambda: live.snapshot().t == 0.0)
    assert live.snapshot()["x_u"] == pytest.approx(Params().perturb)


def test_commands_apply_in_order_from_many_threads(live: LiveSim) -> None:
    live.post("pause")
    threads = [threading.Thread(target=live.post, args=("set", {"f_s": 0.5 + 0.01 * i})) for i in range(5)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    live.post("set", {"c_x": 123.0})
    wait_for(lambda: live.snapshot().params.c_x == 123.0)
    assert live.snapshot().params.f_s in {0.5 + 0.01 * i for i in range(5)}


def test_bad_value_is_a_message_not_a_crash(live: LiveSim) -> None:
    live.post("set", {"f_s": 0.1})  # below f_c
    wait_for(lambda: "f_s" in live.snapshot().message)
    wait_for(lambda: live.snapshot().t > 0.2)  # still running


@pytest.mark.slow
def test_slider_changes_the_physics_next_chunk() -> None:
    """v = 1: stick-slip starts; v raised to 2 (above the critical speed): it decays."""
    sim = LiveSim(Params({"v": 1.0}), rate=200.0)
    sim.start()
    try:
        wait_for(lambda: sim.snapshot().t > 20 and sim.snapshot().stick_fraction > 0.02, 60)
        assert sim.snapshot().verdict["max_real"] > 0
        sim.post("set", {"v": 2.0})
        wait_for(lambda: sim.snapshot()["v"] == 2.0)
        t_change = sim.snapshot().t
        wait_for(lambda: sim.snapshot().t > t_change + 40, 60)
        snap = sim.snapshot()
        assert snap.stick_fraction == 0.0
        assert np.ptp(snap.history[:, CH["x_u"]]) < 1e-3
        assert snap.verdict["max_real"] < 0
    finally:
        sim.stop()


def test_brake_decelerates_from_the_current_speed(live: LiveSim) -> None:
    wait_for(lambda: live.snapshot().t > 0.2)
    live.post("brake", -0.5)
    wait_for(lambda: live.snapshot()["v"] < 0.9)
    wait_for(lambda: live.snapshot()["v"] == 0.0)
    from stickslip.app.snapshot import regime_text

    wait_for(lambda: live.snapshot().verdict.get("max_real", 0.0) is None)  # no sliding equilibrium
    assert regime_text(live.snapshot()).startswith("disc at rest")


def test_record_start_stop_writes_a_valid_file(live: LiveSim, tmp_path) -> None:
    from stickslip.app import rrd

    out = tmp_path / "live.rrd"
    live.post("record_start", str(out))
    wait_for(lambda: live.snapshot().recording == str(out))
    t0 = live.snapshot().t
    wait_for(lambda: live.snapshot().t > t0 + 1.0)
    live.post("record_stop")
    wait_for(lambda: live.snapshot().recording is None)
    rec = rrd.read(out)
    t, _ = rec.series("pads/upper/x")
    assert rec.complete and t[-1] - t[0] > 1.0


def test_reset_while_recording_goes_on_in_a_new_file(live: LiveSim, tmp_path) -> None:
    """One file holds one run: a reset closes the recording (complete) and records the new run,
    from t = 0, into NAME-2.rrd; neither file's time steps back."""
    from stickslip.app import rrd

    out = tmp_path / "live.rrd"
    live.post("record_start", str(out))
    wait_for(lambda: live.snapshot().recording == str(out))
    t0 = live.snapshot().t
    wait_for(lambda: live.snapshot().t > t0 + 0.5)
    live.post("reset")
    second = tmp_path / "live-2.rrd"
    wait_for(lambda: live.snapshot().recording == str(second))
    wait_for(lambda: live.snapshot().t > 0.5)
    live.post("record_stop")
    wait_for(lambda: live.snapshot().recording is None)
    for path in (out, second):
        rec = rrd.read(path)
        t, _ = rec.series("pads/upper/x")
        assert rec.complete and np.all(np.diff(t) > 0) and t[-1] > 0.5
    assert rrd.read(second).series("pads/upper/x")[0][0] < 0.1  # the new run starts at t = 0


@pytest.mark.parametrize(
    ("given", "next_"),
    [
        ("live.rrd", "live-2.rrd"),
        ("live-2.rrd", "live-3.rrd"),
        ("live-20261215-093000.rrd", "live-20261215-093000-2.rrd"),  # the default name's time stamp
    ],
)
def test_next_recording_path(given: str, next_: str) -> None:
    from pathlib import Path

    from stickslip.app.live_recording import next_recording_path

    assert next_recording_path(Path("recordings") / given) == Path("recordings") / next_


# --- the server -----------------------------------------------------------------------
def test_busy_port_is_refused_with_a_way_out() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(PortBusy, match=f"port {port}.*--port"):
            serve("127.0.0.1", port)


def test_server_binds_loopback_and_frees_its_port() -> None:
    server = serve("127.0.0.1", 0)
    port = server.get_port()
    assert server.get_host() == "127.0.0.1"
    server.stop()
    with socket.socket() as s:  # the port is free again
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind(("127.0.0.1", port))


def test_cli_live_on_a_busy_port_exits_2_in_one_line() -> None:
    import subprocess
    import sys
    from pathlib import Path

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        exe = Path(sys.executable).parent / "stickslip"
        r = subprocess.run(
            [str(exe), "live", "--port", str(port)], capture_output=True, text=True, timeout=60
        )
    assert r.returncode == 2
    assert f"port {port}" in r.stderr and "--port" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize(("sig", "code", "size"), [("SIGTERM", 143, 200_000), ("SIGINT", 130, 100_000)])
def test_cli_live_records_until_a_signal(tmp_path, sig: str, code: int, size: int) -> None:
    """`stickslip live --record FILE` leaves a complete recording when it is stopped: SIGTERM
    exits 143, Ctrl-C 130 (128 + the signal, as a shell reports a terminated job)."""
    import os
    import signal
    import subprocess
    import sys
    from pathlib import Path

    from stickslip.app import rrd
    from tests.browser import free_port, wait_port

    out = tmp_path / "live.rrd"
    port = free_port()
    exe = Path(sys.executable).parent / "stickslip"
    proc = subprocess.Popen(
        [str(exe), "live", "--port", str(port), "--rate", "20", "--record", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "RERUN_ANALYTICS": "0"},
    )
    wait_port(port, 60)
    wait_for(lambda: out.exists() and out.stat().st_size > size, 60)
    proc.send_signal(getattr(signal, sig))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    rec = rrd.read(out)
    t, _ = rec.series("pads/upper/x")
    assert rec.complete and t[-1] > 1.0


# --- the panel: axes, Campbell grid, units -------------------------------------------------
def uplot_ticks(lo: float, hi: float, n: int = 6) -> list[str]:
    """Tick labels as uPlot prints them by default: evenly spaced, at most three decimals."""
    return [f"{round(v, 3):g}" for v in np.linspace(lo, hi, n)]


@pytest.mark.parametrize(
    ("lo", "hi"),
    [
        (0.011, 0.011 + 2e-6),  # x at v = 2 (steady sliding): the reported "0.011" at every tick
        (0.0110423, 0.0110423),  # exactly flat
        (0.0, 0.0),
        (-3e-9, 4e-9),  # tiny around zero
        (0.25, 0.5),  # mu in stick-slip: no scaling needed
        (-0.05, 0.06),
    ],
)
def test_y_frame_keeps_tick_labels_distinct(lo: float, hi: float) -> None:
    from stickslip.app.plots import y_frame

    frame = y_frame(lo, hi)
    shown = frame.apply(np.array([lo, hi]))
    assert frame.lo <= shown[0] <= shown[1] <= frame.hi  # the data lies inside the range
    ticks = uplot_ticks(frame.lo, frame.hi)
    assert len(set(ticks)) == len(ticks), ticks
    if hi - lo >= 0.01:
        assert frame.offset == 0.0 and frame.exponent == 0  # plain numbers where they suffice
    label = frame.label("x")
    assert ("×10" in label) == (frame.exponent != 0) and ("−" in label or "+" in label) == (frame.offset != 0)


def test_y_frame_is_kept_while_the_data_stays_inside() -> None:
    from stickslip.app.plots import y_frame

    frame = y_frame(0.0110, 0.0110 + 2e-6)
    assert frame.holds(0.0110 + 1e-7, 0.0110 + 1.9e-6)  # a little movement: the axis stays
    assert not frame.holds(0.0, 0.05)  # stick-slip starts: re-frame
    assert not frame.holds(0.0110, 0.0110 + 1e-9)  # the data shrank to a sliver: re-frame


def test_campbell_growth_changes_sign_at_the_critical_speed(params: Params) -> None:
    """The Campbell grid's largest growth rate is positive below v_c and negative above it,
    crossing zero at stability.critical_speed; the unstable mode is the pads' x mode."""
    from stickslip.model.analysis import stability

    grid = np.linspace(0.3, 2.0, 18)
    camp = stability.campbell(params, grid)
    v_c = camp.critical_speed
    assert v_c == pytest.approx(stability.critical_speed(params))
    top = np.nanmax(camp.growth, axis=1)
    assert np.all(top[grid < v_c - 0.05] > 0) and np.all(top[grid > v_c + 0.05] < 0)
    j = int(np.nanargmax(camp.growth[0]))
    assert camp.names[j].startswith("pads x")
    omega_x = stability.pad_frequencies_hz(params)["x"]
    assert camp.frequency[0, j] == pytest.approx(omega_x, rel=0.05)
    for k in (0, 9, 17):  # the grid agrees with the eigenvalues at that speed
        ev = stability.analyse(params, grid[k]).eigenvalues
        assert top[k] == pytest.approx(ev[0].real, abs=1e-9)


def test_verdict_from_the_grid_matches_the_eigenvalues(params: Params) -> None:
    from stickslip.app.campbell_panel import CAMPBELL_POINTS, CAMPBELL_V_HI, CAMPBELL_V_LO, verdict_from
    from stickslip.model.analysis import stability

    camp = stability.campbell(params, np.linspace(CAMPBELL_V_LO, CAMPBELL_V_HI, CAMPBELL_POINTS))
    for v in (0.8, 1.0, 1.6):
        got = verdict_from(camp, v)["max_real"]
        assert got == pytest.approx(stability.max_real_part(params, v), abs=0.02)
    assert verdict_from(camp, 0.0)["max_real"] is None


def test_display_converts_through_model_units(params: Params) -> None:
    from stickslip.app.display import Display
    from stickslip.model.description.units import Units

    u = Units.of(params)
    phys, dim = Display(u, "physical"), Display(u, "dimensionless")
    assert dim.time(2.0) == 2.0 and dim.freq(3.09) == 3.09
    assert phys.time(1.0) == pytest.approx(1e3 * u.seconds(1.0))  # ms
    assert phys.freq(3.09) == pytest.approx(u.hz(3.09) / 1e3)  # kHz: ~4.46
    assert phys.speed(1.0) == pytest.approx(u.speed_m_s(1.0))
    assert phys.growth(0.2) == pytest.approx(u.rate_per_s(0.2))
    assert "dimensionless" in dim.note() and "SI" in phys.note()


def test_spectrum_db_peaks_at_the_stick_slip_frequency() -> None:
    from stickslip.app.plots import SPECTRUM_FLOOR_DB, SPECTRUM_MAX, spectrum_db
    from tests.conftest import cached_run

    run = cached_run(1.0, t_end=60.0, sample_every=50)
    rows = run.trace[run.trace[:, 0] > 40.0]
    f, db = spectrum_db(rows)
    assert f[0] == 0.0 and f[-1] == SPECTRUM_MAX  # a fixed grid: the chart's x range never moves
    assert db.max() == pytest.approx(0.0, abs=0.5) and db.min() >= SPECTRUM_FLOOR_DB
    assert f[np.argmax(db)] == pytest.approx(3.09, abs=0.1)  # the paper's stick-slip at v = 1
    assert np.all(spectrum_db(rows[:10])[1] == SPECTRUM_FLOOR_DB)  # too short: no spectrum


# --- the live simulation: history, start-up, failures ----------------------------------------
def test_row_ring_keeps_the_last_rows_in_order() -> None:
    from stickslip.app.snapshot import RowRing
    from stickslip.model.systems.layout import N_CH

    ring = RowRing(10)
    for start in range(0, 37, 4):
        rows = np.zeros((4, N_CH))
        rows[:, 0] = np.arange(start, start + 4)
        ring.extend(rows)
    assert np.array_equal(ring.last(100.0)[:, 0], np.arange(30, 40))  # wrapped, oldest first
    assert np.array_equal(ring.last(2.5)[:, 0], [37, 38, 39])  # t > 39 - 2.5
    big = np.zeros((25, N_CH))
    big[:, 0] = np.arange(100, 125)
    ring.extend(big)  # more than the capacity at once
    assert np.array_equal(ring.last(1e9)[:, 0], np.arange(115, 125))


def test_kernels_cached_after_warm_up_and_compile_is_not_sim_speed(params: Params) -> None:
    from stickslip.model.integration import warmup

    assert warmup.warm_up(params) >= 0.0
    assert warmup.kernels_cached(params)
    assert warmup.expected_compile_s(params) == warmup.LOAD_S  # nothing left to compile
    assert warmup.EXPECTED_COMPILE_S["reduced"] > 5 * warmup.LOAD_S


def test_a_fresh_cache_says_compiling_with_the_expected_time(tmp_path) -> None:
    """With an empty numba cache the live page's first message says that it compiles, and
    for about how long (the snapshot exists before any kernel runs)."""
    import os
    import subprocess
    import sys

    code = (
        "from stickslip.app.live import LiveSim; from stickslip.model.description.params import Params; "
        "from stickslip.model.integration.warmup import EXPECTED_COMPILE_S as E; s = LiveSim(Params()); "
        "print(s.cached, s.snapshot().phase, round(E['reduced']), s.snapshot().message, sep='|')"
    )
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    cached, phase, expected, message = r.stdout.strip().split("|")
    assert (cached, phase) == ("False", "starting")
    assert message == f"compiling kernels (first start only, about {expected} s)"


def test_step_says_how_far_it_stepped(live: LiveSim) -> None:
    live.post("pause")
    live.post("step")
    wait_for(lambda: "stepped" in live.snapshot().message)
    assert live.snapshot().message == f"stepped {STEP_TIME:g} time units (100 RK4 steps)"


class FailingLogger:
    """An observer whose writes fail after a few chunks, like a disk that fills up."""

    def __init__(self, path) -> None:
        self.path, self.n = path, 0
        self.error = None  # the recorder's writer-thread failure (none here: chunk() raises)

    def start(self, sim) -> None:
        pass

    def chunk(self, chunk) -> None:
        self.n += 1
        if self.n > 3:
            raise OSError(28, "No space left on device")

    def end(self, result) -> None:
        pass


def test_a_recording_failure_stops_the_run_with_a_one_line_error(tmp_path) -> None:
    sim = LiveSim(Params(), rate=50.0, record=tmp_path / "x.rrd", logger_factory=FailingLogger)
    sim.start()
    try:
        wait_for(lambda: sim.failed)
        snap = sim.snapshot()
        assert snap.phase == "failed" and not snap.playing
        assert (
            snap.error
            == f"simulation stopped: recording to {tmp_path / 'x.rrd'} failed: No space left on device"
        )
        assert "\n" not in snap.error
        t = snap.t
        time.sleep(0.3)
        assert sim.snapshot().t == t  # the thread ended: nothing moves behind a stale page
    finally:
        sim.stop()


def test_the_live_history_feeds_the_listen_clip(live: LiveSim) -> None:
    import io
    import wave

    from stickslip.app.live_cli import _clip

    wait_for(lambda: live.snapshot().t > 3.0)
    rows = live.recent(2.0)
    assert 2.0 - 0.02 < rows[-1, 0] - rows[0, 0] <= 2.0 and np.all(np.diff(rows[:, 0]) > 0)
    wav = _clip(live, 0.5)
    with wave.open(io.BytesIO(wav)) as w:
        assert abs(w.getnframes() / w.getframerate() - 0.5) < 0.01


# --- the command line: what starts, what is refused ---------------------------------------
def test_slider_ranges_hold_every_allowed_start_value() -> None:
    from stickslip.app.live_controls import SLIDERS, slider_range

    span = {s.key: s for s in SLIDERS}
    assert slider_range(span["v"], 1.0) == (0.0, 2.3)
    assert slider_range(span["v"], 3.0) == (0.0, 3.0)
    assert slider_range(span["c_x"], 2000.0) == (0.0, 2000.0)
    assert slider_range(span["decel"], -1.0) == (-1.0, 0.0)


def _allowed(key: str, value: float) -> bool:
    from stickslip.model.description.params import ParamError, coerce

    try:
        coerce(key, value)
    except ParamError:
        return False
    return True


def test_every_control_range_lies_within_its_specs_range() -> None:
    """A slider (or the Brake input) offers only values Params takes, whatever the run started
    with: its ends (and so every step between them) are in SPECS[key]'s range."""
    import math

    from stickslip.app.live_controls import BRAKE, SLIDERS, UiSpan, slider_range
    from stickslip.model.description.params import SPECS

    for span in (*SLIDERS, BRAKE):
        spec = SPECS[span.key]
        starts = [float(spec.default), span.lo, span.hi, spec.hi, spec.lo + (1e-9 if spec.lo_open else 0.0)]
        for value in (v for v in starts if math.isfinite(v) and _allowed(span.key, v)):
            lo, hi = slider_range(span, value)
            assert lo <= value <= hi, (span, value)
            assert _allowed(span.key, lo) and _allowed(span.key, hi), (span, value, lo, hi)
            assert lo >= spec.lo and hi <= spec.hi and not (spec.lo_open and lo == spec.lo)
    lo, hi = slider_range(BRAKE, -0.005)
    assert (lo, hi) == (SPECS["decel"].lo, -1e-6)  # every brake the command takes (a-bar < 0), no more
    # an open lower end is never offered: the slider starts one step above it
    assert slider_range(UiSpan("v_s", 0.0, 2.0, 0.01, "v_s"), 0.5) == (0.01, 2.0)
    with pytest.raises(ValueError, match="outside"):
        slider_range(UiSpan("v", 60.0, 70.0, 1.0, "v"), 1.0)


def _stickslip(*args: str) -> subprocess.Popen:
    import os
    import sys
    from pathlib import Path

    exe = Path(sys.executable).parent / "stickslip"
    return subprocess.Popen(
        [str(exe), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "RERUN_ANALYTICS": "0"},
    )


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("--rate", "inf"), "--rate=inf: must be in [0.0001, 100000]"),
        (("--rate", "nan"), "--rate=nan"),
        (("--rate", "0"), "--rate=0.0"),
        (("--rate", "-1"), "--rate=-1.0"),
        (("--rate", "1e6"), "--rate=1000000.0"),
        (("--set", "v=60"), "v must be in [0, 50]"),
        (("--record", "F.txt"), "--record F.txt: must end in .rrd"),
        (("--duration", "nan"), "--duration=nan"),
    ],
)
def test_cli_live_refuses_bad_values_in_one_line(args: tuple[str, ...], needle: str) -> None:
    proc = _stickslip("live", "--port", "0", *args)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2, err
    assert needle in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.slow
def test_cli_live_starts_with_every_value_params_allows() -> None:
    """Values outside the sliders' usual ranges start the scene (they used to crash it)."""
    cases = (
        ("--set", "v=3"),
        ("--set", "c_x=2000"),
        ("--set", "decel=-1"),
        ("--rate", "5000"),
        ("--rate", "0.001"),
        ("--set", "f_s=2", "--set", "delta=40"),
    )
    procs = [_stickslip("live", "--port", "0", "--duration", "4", *case) for case in cases]
    for case, proc in zip(cases, procs, strict=True):
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, (case, err)
        assert "Traceback" not in err, (case, err)
        assert "stickslip live: t = " in out


@pytest.mark.slow
def test_cli_live_recording_failure_is_one_line_and_exit_1(tmp_path) -> None:
    """A recording that cannot be written (a file on a full disk: /dev/full) ends the session:
    one line on the terminal, exit 1, no traceback."""
    full = tmp_path / "full.rrd"
    full.symlink_to("/dev/full")
    proc = _stickslip("live", "--port", "0", "--record", str(full), "--duration", "30")
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    lines = [line for line in err.splitlines() if line.startswith("stickslip live: error:")]
    assert len(lines) == 1, err
    assert (
        lines[0].startswith("stickslip live: error: simulation stopped: recording") and str(full) in lines[0]
    )
    assert "Traceback" not in err  # the reason is the recorder's (app/recorder.py) wording
