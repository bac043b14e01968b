"""`stickslip replay`: a recording read back with Rerun's reader drives the live scene."""

from __future__ import annotations

import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from stickslip.app.live.replay import Player, recorded_params, recorded_rows
from stickslip.app.recording import rrd
from stickslip.app.recording.recorder import RerunLogger
from stickslip.model.description.params import Params
from stickslip.model.integration.simulate import simulate
from stickslip.model.systems.layout import CH
from tests.browser import browser_page, require_browser, save_screenshot, served, wait_for_scene

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory):
    path = tmp_path_factory.mktemp("replay") / "r.rrd"
    result = simulate(
        Params({"v": 1.0, "c_x": 90.0}), t_end=10.0, sample_every=50, observers=(RerunLogger(path),)
    )
    return path, result


def test_rows_and_params_come_back_from_the_file(recording) -> None:
    path, result = recording
    rec = rrd.read(path)
    rows = recorded_rows(rec)
    for name in ("t", "x_u", "y_l", "phi_u", "M", "sigma", "stick_u", "v"):
        assert np.allclose(rows[:, CH[name]], result[name], atol=1e-9), name
    assert recorded_params(rec).c_x == 90.0


def test_the_streamed_rows_are_the_recorded_rows(recording) -> None:
    """Replay streams the file into a row file read by window (issue 21): every row it reads
    is the recording's own, the first, at any time and over any window."""
    from stickslip.app.live.panels.snapshot import HISTORY_TIME

    path, result = recording
    whole = recorded_rows(rrd.read(path))
    player = Player.load(path)
    store = player.store
    assert store.n == len(whole) and not player.reading and player.progress == ""
    assert np.array_equal(store.rows(0, store.n), whole)
    for t in (0.0, 0.0123, 3.7, 9.99, 10.0):
        k = int(np.searchsorted(whole[:, 0], t, side="right")) - 1
        assert np.array_equal(store.at(t), whole[k]), t
        win = store.window(t, HISTORY_TIME)
        want = whole[: k + 1][whole[: k + 1, 0] > whole[k, 0] - HISTORY_TIME]
        assert np.array_equal(win, want), t
    assert player.t_range == (result["t"][0], pytest.approx(result["t"][-1], abs=1e-5))


def test_player_clock_seeks_pauses_and_plays(recording) -> None:
    path, result = recording
    player = Player.load(path, speed=2.0)
    player.start_clock()
    player.set_playing(False)
    player.seek(4.0)
    row = player.row_now()
    assert row[CH["t"]] == pytest.approx(4.0, abs=0.005)
    time.sleep(0.2)
    assert player.row_now()[CH["t"]] == row[CH["t"]]  # paused: the clock stands
    player.set_playing(True)
    time.sleep(0.3)
    assert player.row_now()[CH["t"]] > 4.4  # playing at 2 time units per second
    player.seek(1e9)
    player.set_playing(True)
    assert player.row_now()[CH["t"]] == pytest.approx(result["t"][-1])
    assert not player.playing  # stops at the end


def test_replay_refuses_an_unreadable_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.rrd"
    bad.write_bytes(b"nope")
    r = subprocess.run(
        [str(BIN / "stickslip"), "replay", str(bad), "--port", "0"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr


@pytest.mark.slow
def test_replay_serves_the_scene(recording) -> None:
    require_browser()
    path, _ = recording
    with served("replay", str(path)) as url:
        assert urllib.request.urlopen(url, timeout=10).status == 200
        with browser_page(1400, 900) as page:
            page.goto(url)
            page.wait_for_selector("canvas", timeout=60_000)
            shot, grey, pads = wait_for_scene(page, "replay_scene")
            assert grey > 0.02 and pads >= 2, f"scene not drawn in {shot}"


def test_the_clock_starts_with_the_first_viewer_not_the_server(recording) -> None:
    path, result = recording
    player = Player.load(path, speed=5.0)
    time.sleep(0.3)  # the server is up, nobody watches yet
    assert player.row_now()[CH["t"]] == result["t"][0]
    player.start_clock()
    time.sleep(0.3)
    t = player.row_now()[CH["t"]]
    assert 1.0 < t < 3.0  # ~0.3 s at 5 units/s, not the time since loading
    player.start_clock()  # a second viewer changes nothing
    assert player.row_now()[CH["t"]] >= t


def test_loop_starts_again_and_stop_holds_the_end(recording) -> None:
    path, result = recording
    t0, t1 = result["t"][0], result["t"][-1]
    player = Player.load(path, speed=10.0, loop=True)
    player.start_clock()
    player.seek(t1 - 0.5)
    player.row_now()
    time.sleep(0.3)  # 3 units later: past the end, so around t0 + 2.5
    t = player.row_now()[CH["t"]]
    assert t0 + 1.0 < t < t0 + 5.0 and player.playing
    player.set_loop(False)
    player.seek(t1 - 0.5)
    player.row_now()
    time.sleep(0.3)
    assert player.row_now()[CH["t"]] == pytest.approx(t1) and not player.playing
    player.set_playing(True)  # Play at the end starts from the beginning
    assert player.row_now()[CH["t"]] < t0 + 1.0


def test_replay_snapshot_is_the_live_pages_snapshot(recording) -> None:
    """The replay page draws the same Snapshot as the live one: the last 5 units of rows up
    to the clock, the regime statistics, and the verdict from the Campbell grid."""
    from stickslip.app.live.panels.campbell import CampbellSource
    from stickslip.app.live.panels.snapshot import HISTORY_TIME

    path, _ = recording
    player = Player.load(path)
    player.seek(8.0)
    panel = type("Panel", (), {"campbell": CampbellSource()})()
    panel.campbell.request(player.params)
    deadline = time.time() + 60
    while panel.campbell.latest() is None and time.time() < deadline:
        time.sleep(0.1)
    snap = player.snapshot(panel)
    h = snap.history[:, CH["t"]]
    assert snap.t == pytest.approx(8.0, abs=0.01) and h[-1] == snap.t
    assert h[-1] - h[0] == pytest.approx(HISTORY_TIME, abs=0.01)
    assert snap.stick_fraction > 0.02  # v = 1: stick-slip
    # the stick-slip frequency of this run (c_x = 90): 3.0896 over this window, 3.0887 settled (t = 10-60);
    # the bare pad x mode, 3.117 (eig), lies 0.027 away: ±0.15 admitted it, ±0.01 does not
    assert snap.dominant_hz == pytest.approx(3.089, abs=0.01)
    from stickslip.model.analysis import stability

    assert snap.verdict["max_real"] == pytest.approx(stability.max_real_part(player.params, 1.0), abs=0.02)
    assert snap.verdict["critical_speed"] == pytest.approx(stability.critical_speed(player.params))


@pytest.mark.parametrize("speed", ["0", "-5", "nan", "inf"])
def test_replay_refuses_a_bad_speed_in_one_line(recording, speed: str) -> None:
    path, _ = recording
    r = subprocess.run(
        [str(BIN / "stickslip"), "replay", str(path), "--port", "0", "--speed", speed],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2, r.stderr
    assert f"--speed={float(speed)}: must be in" in r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_replay_exits_143_on_sigterm(recording) -> None:
    import signal

    from tests.browser import free_port, wait_port

    path, _ = recording
    port = free_port()
    proc = subprocess.Popen(
        [str(BIN / "stickslip"), "replay", str(path), "--port", str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    wait_port(port, 60)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err


def test_replay_listen_plays_the_rows_up_to_the_clock(recording) -> None:
    import io
    import wave

    from stickslip.app.live.cli import _clip

    path, _ = recording
    player = Player.load(path)
    player.seek(2.0)
    rows = player.recent(100.0)
    assert rows[-1, CH["t"]] == pytest.approx(2.0, abs=0.01) and rows[0, CH["t"]] == 0.0  # nothing later
    with wave.open(io.BytesIO(_clip(player, 0.5, player.params))) as w:
        assert abs(w.getnframes() / w.getframerate() - 0.5) < 0.01


@pytest.mark.slow
def test_replay_page_has_the_live_readouts_and_starts_its_clock_with_the_viewer(recording) -> None:
    """The replay page shows the live page's readouts and charts; its clock starts when the
    browser connects (a late viewer still sees the run from its start)."""
    from tests.browser import CANVAS_BOXES, field, wait_until

    require_browser()
    path, _ = recording
    with served("replay", str(path), "--speed", "0.2") as url:
        time.sleep(15)  # the server waits for a viewer: a clock from its start would show t >= 3
        with browser_page(1600, 1000) as page:
            page.goto(url)
            page.wait_for_selector("canvas", timeout=60_000)
            wait_until(lambda: field(page, "sim time t") is not None, 30, "the readouts")
            t_first = float(field(page, "sim time t"))
            assert t_first < 3.5, t_first  # counted from the connection, not from the server's start
            wait_until(lambda: len(page.evaluate(CANVAS_BOXES)) >= 4, 30, "x, v_r, mu and the spectrum")
            assert "regime" in page.inner_text("body") and "critical speed" in page.inner_text("body")
            save_screenshot(page, "replay_panel")


def test_an_old_recordings_fd_frame_is_read_as_frame() -> None:
    """Recordings made before issue 13 store fd_frame (and no frame); their reduced model was
    Eq. (9) as printed, the paper frame, which is what fd_frame = paper (its default) maps to."""
    from types import SimpleNamespace

    from stickslip.app.live.replay import recorded_params

    old = {k: v for k, v in Params().as_dict().items() if k != "frame"}
    old.update({"fd_frame": "paper", "k": 5.7e7, "delta": 14.5, "retired_key": 1.0})
    p = recorded_params(SimpleNamespace(properties={"params": old}))  # type: ignore[arg-type]
    assert (p.frame, p.k, p.delta) == ("paper", 5.7e7, 14.5)
