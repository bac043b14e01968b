"""The live simulation thread without a browser: the command queue, pause/step/reset, brake,
recording and reset while recording, the history it keeps, start-up and failures."""

from __future__ import annotations

import subprocess
import threading
import time
from types import SimpleNamespace

import numpy as np
import pytest

from stickslip.app.live import requests as rq
from stickslip.app.live.session import STEP_TIME, LiveSim
from stickslip.model.description.params import Params
from stickslip.model.systems.layout import CH
from tests.helpers import wait_for


# --- the simulation thread -----------------------------------------------------------
@pytest.fixture
def live():
    sim = LiveSim(Params({"v": 1.0}), rate=50.0)
    sim.start()
    yield sim
    sim.stop()


def test_pause_stops_time_and_play_resumes(live: LiveSim) -> None:
    wait_for(lambda: live.snapshot().t > 0.5)
    live.post(rq.Pause())
    wait_for(lambda: not live.snapshot().playing)
    t1 = live.snapshot().t
    time.sleep(0.3)
    assert live.snapshot().t == t1
    live.post(rq.Play())
    wait_for(lambda: live.snapshot().t > t1 + 0.5)


def test_step_advances_one_step_time_while_paused(live: LiveSim) -> None:
    live.post(rq.Pause())
    wait_for(lambda: not live.snapshot().playing)
    t1 = live.snapshot().t
    live.post(rq.Step())
    wait_for(lambda: live.snapshot().t > t1)
    time.sleep(0.1)
    assert live.snapshot().t == pytest.approx(t1 + STEP_TIME, abs=1e-9)
    assert not live.snapshot().playing


def test_reset_returns_to_the_initial_state(live: LiveSim) -> None:
    wait_for(lambda: live.snapshot().t > 0.5)
    live.post(rq.Pause())
    live.post(rq.Reset())
    wait_for(lambda: live.snapshot().t == 0.0)
    assert live.snapshot()["x_u"] == pytest.approx(Params().perturb)


def test_commands_apply_in_order_from_many_threads(live: LiveSim) -> None:
    live.post(rq.Pause())
    values = {0.6 + 0.01 * i for i in range(5)}  # none of them the default f_s (0.5)
    assert live.snapshot().params.f_s not in values
    threads = [threading.Thread(target=live.post, args=(rq.SetParams({"f_s": f}),)) for f in values]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    live.post(rq.SetParams({"c_x": 123.0}))
    wait_for(lambda: live.snapshot().params.c_x == 123.0)
    assert live.snapshot().params.f_s in values  # one of them, applied whole (no torn request)


def test_bad_value_is_a_message_not_a_crash(live: LiveSim) -> None:
    live.post(rq.SetParams({"f_s": 0.1}))  # below f_c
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
        sim.post(rq.SetParams({"v": 2.0}))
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
    live.post(rq.Brake(-0.5))
    wait_for(lambda: live.snapshot()["v"] < 0.9)
    wait_for(lambda: live.snapshot()["v"] == 0.0)
    from stickslip.app.live.panels.snapshot import regime_text

    wait_for(lambda: live.snapshot().verdict.get("max_real", 0.0) is None)  # no sliding equilibrium
    assert regime_text(live.snapshot()).startswith("disc at rest")


def test_record_start_stop_writes_a_valid_file(live: LiveSim, tmp_path) -> None:
    from stickslip.app.recording import rrd

    out = tmp_path / "live.rrd"
    live.post(rq.RecordStart(str(out)))
    wait_for(lambda: live.snapshot().recording == str(out))
    t0 = live.snapshot().t
    wait_for(lambda: live.snapshot().t > t0 + 1.0)
    live.post(rq.RecordStop())
    wait_for(lambda: live.snapshot().recording is None)
    rec = rrd.read(out)
    t, _ = rec.series("pads/upper/x")
    assert rec.complete and t[-1] - t[0] > 1.0


def test_reset_while_recording_goes_on_in_a_new_file(live: LiveSim, tmp_path) -> None:
    """One file holds one run: a reset closes the recording (complete) and records the new run,
    from t = 0, into NAME-2.rrd; neither file's time steps back."""
    from stickslip.app.recording import rrd

    out = tmp_path / "live.rrd"
    live.post(rq.RecordStart(str(out)))
    wait_for(lambda: live.snapshot().recording == str(out))
    t0 = live.snapshot().t
    wait_for(lambda: live.snapshot().t > t0 + 0.5)
    live.post(rq.Reset())
    second = tmp_path / "live-2.rrd"
    wait_for(lambda: live.snapshot().recording == str(second))
    wait_for(lambda: live.snapshot().t > 0.5)
    live.post(rq.RecordStop())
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

    from stickslip.app.live.recording import next_recording_path

    assert next_recording_path(Path("recordings") / given) == Path("recordings") / next_


# --- the live simulation: history, start-up, failures ----------------------------------------
def test_row_ring_keeps_the_last_rows_in_order() -> None:
    from stickslip.app.live.panels.snapshot import RowRing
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
    import sys

    code = (
        "from stickslip.app.live.session import LiveSim; "
        "from stickslip.model.description.params import Params; "
        "from stickslip.model.integration.warmup import EXPECTED_COMPILE_S as E; s = LiveSim(Params()); "
        "snap = s.snapshot(); "
        "print(s.cached, snap.phase, round(E['reduced']), E['reduced'], snap.message, sep='|')"
    )
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    cached, phase, expected, exact, message = r.stdout.strip().split("|")
    assert (cached, phase) == ("False", "starting")
    assert message.startswith("compiling kernels (first start only, ") and f"about {expected} s" in message
    # honest under load: the estimate (measured at load ~2.5) stretched by the load now, as a range
    if "cores)" in message:
        lo, hi = message.split("first start only, ")[1].split(" s:")[0].split("-")
        load, cores = message.split("load now, ")[1].rstrip(")").split(" on ")
        per_load = float(exact) / float(cores.split()[0])  # the load is printed to 0.1, hi to 1 s
        low, high = per_load * (float(load) + 0.95) - 1.0, per_load * (float(load) + 1.05) + 1.0
        assert lo == expected and float(hi) >= 1.2 * float(lo)
        assert low <= float(hi) <= high, (message, low, high)
    else:
        assert message.endswith("; longer on a busy machine)"), message


def test_step_says_how_far_it_stepped(live: LiveSim) -> None:
    live.post(rq.Pause())
    live.post(rq.Step())
    wait_for(lambda: "stepped" in live.snapshot().message)
    assert live.snapshot().message == f"stepped {STEP_TIME:g} time units (100 RK4 steps)"
    live.post(rq.Play())  # the banner said so of a paused run: it goes once the run plays
    wait_for(lambda: live.snapshot().playing)
    assert "stepped" not in live.snapshot().message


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

    from stickslip.app.live.cli import _clip

    wait_for(lambda: live.snapshot().t > 3.0)
    rows = live.recent(2.0)
    assert 2.0 - 0.02 < rows[-1, 0] - rows[0, 0] <= 2.0 and np.all(np.diff(rows[:, 0]) > 0)
    wav = _clip(live, 0.5)
    with wave.open(io.BytesIO(wav)) as w:
        assert abs(w.getnframes() / w.getframerate() - 0.5) < 0.01


def test_the_scene_key_gives_the_trail_in_both_units() -> None:
    """The legend's trail is told in the paper's time unit and in ms (it read 'time unit' alone in
    physical mode): 0.7 time units = 0.485 ms at Table 1's values (1 unit = 0.692 ms)."""
    from stickslip.app.live.scene.view import legend_html
    from stickslip.model.description.units import Units

    ms = 1e3 * Units.of(Params()).second_per_unit
    html = legend_html(3e-5, Params().h, 3000.0, 200.0, ms)
    assert "over the last 0.7 time units (0.485 ms)" in html, html


def test_the_a_bar_slider_shows_the_deceleration_a_reset_keeps(live: LiveSim) -> None:
    """Issue 24: Reset went on braking while the a-bar slider read 0. After Brake the run's a-bar is
    the brake's (Reset keeps it), and the slider follows it on a real viser page's controls."""
    from stickslip.app.live.controls import live_controls
    from stickslip.app.live.server import serve

    server = serve("127.0.0.1", 0)
    try:
        follow = live_controls(server, live, view=SimpleNamespace(exaggeration=1.0))
        handles = server.gui._gui_input_handle_from_uuid.values()  # viser 1.1.1's own registry
        slider = next(h for h in handles if h.label == "a-bar (deceleration)")
        assert slider.value == 0.0
        live.post(rq.Pause())
        live.post(rq.Brake(-0.01))
        live.post(rq.Reset())
        wait_for(lambda: live.snapshot().t == 0.0 and live.snapshot().params.decel == -0.01)
        follow(live.snapshot(), None)
        assert slider.value == pytest.approx(-0.01)
        live.post(rq.Play())
        wait_for(lambda: live.snapshot()["v"] < 1.0 - 1e-3)  # and the reset run does brake
    finally:
        server.stop()
