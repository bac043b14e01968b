"""`stickslip check` tells how a run ended and reads every cut-off file as far as it is consistent."""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from stickslip.app import cli
from stickslip.app.recording import rrd
from stickslip.app.recording.recorder import RerunLogger
from stickslip.model.description.params import Params
from stickslip.model.description.units import Units
from stickslip.model.integration.simulate import simulate

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "RERUN_ANALYTICS": "0"}


def stickslip(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(BIN / "stickslip"), *args], capture_output=True, text=True, cwd=ROOT, env=ENV, timeout=300, **kw
    )


def check(capsys: pytest.CaptureFixture, *args: str) -> tuple[int, dict, str]:
    """`stickslip check --json ...` in this process: exit code, the JSON object, stderr."""
    code = cli.main(["check", "--json", *map(str, args)])
    out = capsys.readouterr()
    return code, json.loads(out.out) if out.out.strip() else {}, out.err


@pytest.fixture(scope="module")
def good(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A complete stick-slip recording at v = 1 (40 time units: two batches, several mesh messages)."""
    path = tmp_path_factory.mktemp("check") / "v1.rrd"
    simulate(Params({"v": 1.0}), t_end=40.0, sample_every=50, observers=(RerunLogger(path),))
    return path


def test_a_blown_up_run_is_reported_and_fails_expect(tmp_path: Path, capsys) -> None:
    """Issue 11.1: v = 3 diverges at t ~ 2.65; check said 'stick-slip' at -0.229 Hz and exited 0."""
    out = tmp_path / "b.rrd"
    paper_frame = ("--set", "frame=paper", "--set", "k=5.7e7", "--set", "delta=14.5")  # diverges at v > 2.36
    r = stickslip("run", "--v", "3", *paper_frame, "--t-end", "20", "--out", str(out))
    assert r.returncode == 1
    code, info, err = check(capsys, out, "--expect", "stick-slip")
    assert code == 1 and "blew up" in err
    assert info["status"] == "blowup" and info["regime"] == "blowup"
    assert 2.0 < info["t_stop"] < 3.0 and info["t_stop"] < 20.0
    assert info["dominant_hz"] is None or info["dominant_hz"] > 0
    assert cli.main(["check", str(out), "--expect", "stick-slip", "--allow-incomplete"]) == 1  # never passes
    capsys.readouterr()


def test_physical_units_come_from_the_recordings_parameters(good: Path, capsys) -> None:
    code, info, _ = check(capsys, good, "--expect", "stick-slip")
    assert code == 0 and info["status"] == "ok" and info["complete"] is True
    units = Units.of(Params({"v": 1.0}))
    assert info["t_stop"] == pytest.approx(40.0)
    assert info["duration_s_physical"] == pytest.approx(units.seconds(40.0))
    # what the run itself says, read back from the file (was 3.09 +- 0.05, which the bare pad x mode
    # 3.117 also passes), and below that mode: the stick phases lengthen the cycle
    from stickslip.model.analysis import stability
    from stickslip.model.analysis.regime import summarize

    r = simulate(Params({"v": 1.0}), t_end=40.0, sample_every=50)
    run_hz = summarize(r["t"], r["x_u"], r["stick_u"]).dominant_hz
    assert info["dominant_hz"] == pytest.approx(run_hz, rel=1e-6)
    assert info["dominant_hz"] < 0.995 * stability.pad_frequencies_hz(Params())["x"]
    assert info["dominant_hz_physical"] == pytest.approx(units.hz(info["dominant_hz"]))


def test_an_interrupted_run_fails_expect_unless_allowed(tmp_path: Path, capsys) -> None:
    path = tmp_path / "interrupted.rrd"
    calls = iter(range(10**6))
    simulate(
        Params({"v": 1.0}),
        t_end=100.0,
        chunk_steps=100_000,
        observers=(RerunLogger(path),),
        should_stop=lambda: next(calls) >= 3,
    )
    code, info, err = check(capsys, path, "--expect", "stick-slip")
    assert info["status"] == "interrupted" and info["t_stop"] == pytest.approx(30.0)
    assert code == 1 and "interrupted" in err
    code, info, _ = check(capsys, path, "--expect", "stick-slip", "--allow-incomplete")
    assert code == 0 and info["regime"] == "stick-slip"


def _cut_and_check(src: Path, cut: int, tmp: Path, capsys) -> dict:
    data = src.read_bytes()
    part = tmp / f"cut{cut}.rrd"
    part.write_bytes(data[:cut])
    code, info, err = check(capsys, part)
    assert code == 0, (cut, err)
    assert "Traceback" not in err
    rec = rrd.read(part)
    lengths = {len(t) for t, _ in rec.scalars.values()}
    assert len(lengths) <= 1, (cut, lengths)  # trimmed to a common length
    for t, v in rec.scalars.values():
        assert np.all(np.diff(t) > 0) and np.all(np.isfinite(v))
    part.unlink()
    return info


def test_cut_files_are_read_as_far_as_they_are_consistent(good: Path, tmp_path: Path, capsys) -> None:
    """Cuts mid-message (torn tail) and between two entities of one batch (uneven columns)."""
    size = good.stat().st_size
    framing = rrd.scan(good)
    assert framing.ended and not framing.torn
    rng = random.Random(11)
    cuts = [0, 5, 12, 40, 3000, size // 2, size - 1000, *(rng.randrange(12, size) for _ in range(6))]
    seen_data = False
    for cut in cuts:
        info = _cut_and_check(good, cut, tmp_path, capsys)
        if cut < _end_of_stream(good) - 200_000:  # well before the end-of-run record (the footer follows)
            assert info["status"] == "cut-off" and info["complete"] is False, cut
            assert "cut off" in info["note"]
        seen_data |= info["samples"] > 1000
    assert seen_data
    part = tmp_path / "half.rrd"
    part.write_bytes(good.read_bytes()[: size // 2])
    assert cli.main(["check", str(part), "--expect", "stick-slip"]) == 1
    capsys.readouterr()


def _end_of_stream(path: Path) -> int:
    """The offset of the end-of-stream marker: the footer (the chunk manifest) lies past it."""
    data, off = path.read_bytes(), rrd.STREAM_HEADER
    while off + rrd.MESSAGE_HEADER.size <= len(data):
        kind, length = rrd.MESSAGE_HEADER.unpack_from(data, off)
        if kind == rrd.KIND_END:
            return off
        off += rrd.MESSAGE_HEADER.size + length
    return off


@pytest.mark.slow
def test_cut_files_many_random_cuts(good: Path, tmp_path: Path, capsys) -> None:
    rng = random.Random(5)
    size = good.stat().st_size
    for _ in range(60):
        _cut_and_check(good, rng.randrange(0, size), tmp_path, capsys)


def _kill_at_random(tmp: Path, sample_every: int, delay: float, i: int) -> Path:
    """SIGKILL a recorded run ``delay`` s after its file appears. The run is long enough (10-20 s
    here) that the kill lands mid-run; one that ended first anyway fails the caller's check."""
    out = tmp / f"killed_{sample_every}_{i}.rrd"
    t_end = "1000" if sample_every < 50 else "5000"  # logging every step is ~10x slower
    argv = ["run", "--v", "1", "--t-end", t_end, "--sample-every", str(sample_every), "--out", str(out)]
    proc = subprocess.Popen(
        [str(BIN / "stickslip"), *argv],
        cwd=ROOT,
        env=ENV,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 60
    while time.time() < deadline and not (out.exists() and out.stat().st_size > 0):
        time.sleep(0.05)  # the path check creates and removes the file before Rerun opens it
    time.sleep(delay)
    assert proc.poll() is None, f"the run ended before the kill at {delay:.2f} s: lengthen it"
    proc.kill()
    proc.wait(timeout=60)
    return out


def _check_killed(out: Path, capsys) -> dict:
    code, info, err = check(capsys, out)
    assert code == 0, err
    assert info["complete"] is False and info["status"] == "cut-off"
    assert cli.main(["check", str(out), "--expect", "stick-slip"]) == 1
    capsys.readouterr()
    return info


def test_killed_runs_are_readable(tmp_path: Path, capsys) -> None:
    """Issue 11.4 (fast): SIGKILL at --sample-every 1 (columns of uneven length) and 50."""
    rng = random.Random(3)
    for i, every in enumerate((1, 1, 50)):
        out = _kill_at_random(tmp_path, every, rng.uniform(0.5, 3.0), i)
        _check_killed(out, capsys)


@pytest.mark.slow
def test_many_kills_at_random_moments(tmp_path: Path, capsys) -> None:
    """Issue 11.4: kills at random moments and file sizes, at several --sample-every values (two
    each: with test_killed_runs_are_readable's three, 11 kills in all)."""
    rng = random.Random(17)
    with_data = 0
    for i in range(8):
        every = (1, 3, 50, 400)[i % 4]
        out = _kill_at_random(tmp_path, every, rng.uniform(0.0, 4.0), i)
        with_data += _check_killed(out, capsys)["samples"] > 0
        out.unlink()
    assert with_data >= 4  # most kills land after the first batch was written
