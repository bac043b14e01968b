"""The live app without a browser: geometry, the command queue, pause/step/reset, the port."""

from __future__ import annotations

import socket
import threading
import time

import numpy as np
import pytest
import trimesh

from app import geometry as geo
from app.live import STEP_TIME, LiveSim
from app.server import PortBusy, serve
from model.integrate import CH
from model.params import Params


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
    assert np.allclose(moved[:, 1] - up[:, 1], 0.02 * scene.length, atol=1e-6)  # x slides it along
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


def test_record_start_stop_writes_a_valid_file(live: LiveSim, tmp_path) -> None:
    from app import rrd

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


def test_cli_live_records_until_sigterm(tmp_path) -> None:
    """`stickslip live --record FILE` leaves a complete recording when it is stopped."""
    import os
    import signal
    import subprocess
    import sys
    from pathlib import Path

    from app import rrd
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
    wait_for(lambda: out.exists() and out.stat().st_size > 200_000, 60)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    rec = rrd.read(out)
    t, _ = rec.series("pads/upper/x")
    assert rec.complete and t[-1] > 1.0
