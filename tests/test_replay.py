"""`stickslip replay`: a recording read back with Rerun's reader drives the live scene."""

from __future__ import annotations

import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from app import rrd
from app.recorder import RerunLogger
from app.replay import Player, recorded_params, recorded_rows
from model.integrate import CH
from model.params import Params
from model.simulate import simulate
from tests.browser import browser_page, require_browser, served, wait_for_scene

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


def test_player_clock_seeks_pauses_and_plays(recording) -> None:
    path, result = recording
    player = Player.load(path, speed=2.0)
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
