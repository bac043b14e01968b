"""Recordings on a disk that is full or fills (issue 24's hostile classes 3 and 12, issue 21).

Real tmpfs disks (`tests.helpers.small_disk`), real Rerun file writers, real `stickslip run` and
`stickslip live` processes: a full disk is one line and a bounded exit, never a hang (rerun-sdk
0.41's `save` hung in 4 of 6 tries with 4 KB free, and a process whose file writer died hung at
exit); a live recording that cannot be written on stops with one notice and the session goes on;
a live recording's samples reach the disk every ~2 s, so a SIGKILL loses at most that.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from stickslip.app.live.budget import LIVE_FLUSH_S
from stickslip.app.recording import rrd
from tests.helpers import small_disk, wait_for

BIN = Path(sys.executable).parent
ENV = {**os.environ, "RERUN_ANALYTICS": "0"}
#: A command on a full disk must have ended by then (a few seconds; a cold numba cache adds its compile).
DEADLINE_S = 300


def _fill(disk: Path, leave: int) -> None:
    """Fill ``disk`` but for ``leave`` bytes."""
    st = os.statvfs(disk)
    free = st.f_bavail * st.f_frsize
    with open(disk / "filler", "wb") as f:
        f.write(b"\0" * max(0, free - leave))


@pytest.mark.parametrize("leave", [0, 4096, 4096, 300_000])
def test_run_on_a_full_disk_is_one_line_and_ends(tmp_path: Path, leave: int) -> None:
    """`stickslip run --out` on a disk with nothing, 4 KB (the spelling that hung in `save`) or
    0.3 MB free (less than the brake's static data): one line naming the file and the full disk,
    exit 2, no traceback, and the process ends (a timeout here is the hang)."""
    with small_disk(tmp_path) as disk:
        _fill(disk, leave)
        out = disk / "run.rrd"
        r = subprocess.run(
            [str(BIN / "stickslip"), "run", "--t-end", "5", "--out", str(out)],
            capture_output=True,
            text=True,
            env=ENV,
            timeout=DEADLINE_S,
        )
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, r.stderr
    assert len(lines) == 1 and str(out) in lines[0] and "no space left on the device" in lines[0], r.stderr
    assert "Traceback" not in r.stderr
    assert "(nothing recorded)" in lines[0] and "readable" not in lines[0], r.stderr  # no file to check


#: A recorder whose file writer dies: the disk fills (someone else) while Rerun has more on its way
#: than the file's last page holds; then the recording is closed, and the process must exit.
DYING_WRITER = """
import os, sys, time
from pathlib import Path
from stickslip.app.recording.recorder import RecordingWriteError, RerunLogger
import numpy as np, rerun as rr
from stickslip.model.description.params import Params
from stickslip.model.integration.simulate import Simulator
from stickslip.model.systems.build import build

disk = Path(sys.argv[1])
sim = Simulator(build(Params()), sample_every=50)
logger = RerunLogger(disk / "mid.rrd", flush_s=0.2)
logger.start(sim)
logger.chunk(sim.advance(20000))
time.sleep(0.5)
fd = os.open(disk / "filler", os.O_WRONLY | os.O_CREAT)  # fill the disk to its last byte
try:
    while os.write(fd, b"\\0" * 4096):
        pass
except OSError:
    pass
os.close(fd)
logger.rec.log("elsewhere", rr.Points3D(np.random.default_rng(0).random((50_000, 3))))
t0 = time.monotonic()
try:
    logger.chunk(sim.advance(20000))
    logger.close("ok", "done", sim.t)
    print("closed", flush=True)
except RecordingWriteError as exc:
    print("error:", exc, flush=True)
print(f"close took {time.monotonic() - t0:.2f} s", flush=True)
"""


@pytest.mark.parametrize("attempt", [1, 2, 3])
def test_a_file_writer_that_dies_mid_run_never_blocks(tmp_path: Path, attempt: int) -> None:
    """The disk fills under a running recording while Rerun's file writer has data on its way, so
    the writer dies: closing says so in one line within seconds and the process exits (before,
    the close waited 60 s on the flush and the process then hung at exit, 1 in 2 tries)."""
    with small_disk(tmp_path, "4m") as disk:
        r = subprocess.run(
            [sys.executable, "-c", DYING_WRITER, str(disk)],
            capture_output=True,
            text=True,
            env=ENV,
            timeout=DEADLINE_S,
        )
    assert r.returncode == 0, r.stderr
    said = [ln for ln in r.stdout.splitlines() if ln.startswith(("error:", "closed"))]
    assert said and said[0].startswith("error:") and "no space left on the device" in said[0], r.stdout
    took = float(r.stdout.split("close took ")[1].split()[0])
    assert took < 10.0, r.stdout  # FLUSH_POLL_S on a full disk, not FLUSH_TIMEOUT_S (60 s)


def _live(*args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [str(BIN / "stickslip"), "live", "--port", "0", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )


@pytest.mark.parametrize(
    ("size", "leave", "rate"), [("2m", 0, "20"), ("2m", 1_150_000, "20"), ("4m", None, "100")]
)
def test_live_recording_on_a_full_disk_stops_and_the_session_goes_on(
    tmp_path: Path, size: str, leave: int | None, rate: str
) -> None:
    """`live --record` on a disk full at the start, with room for the static data only, and one the
    recording fills itself (rate 100 writes ~1.6 MB/s, the cap far above the disk): one error line
    naming the file, the session's time and the file's end, the session runs on to --duration
    (its last t is that far on), the summary says NOT complete, exit 1, no traceback."""
    with small_disk(tmp_path, size) as disk:
        if leave is not None:
            _fill(disk, leave)
        out = disk / "live.rrd"
        proc = _live("--rate", rate, "--record", str(out), "--record-max", "1G", "--duration", "20")
        stdout, stderr = proc.communicate(timeout=DEADLINE_S + 60)
    assert proc.returncode == 1, stderr
    errors = [ln for ln in stderr.splitlines() if ln.startswith("stickslip live: error:")]
    assert len(errors) == 1, stderr
    assert (
        f"error: recording {out} stopped at t = " in errors[0] and "no space left on the device" in errors[0]
    )
    assert "the session goes on without recording" in errors[0] and "Traceback" not in stderr
    t_failed = float(errors[0].split("stopped at t = ")[1].split(":")[0])
    t_file = float(errors[0].split("the file holds t = 0 to ")[1].split()[0])
    assert t_file <= t_failed
    t_last = float(stdout.split("stickslip live: t = ")[1].split(",")[0])
    assert t_last > t_failed + 2 * float(rate), (t_last, t_failed)  # it ran on, some seconds at least
    summary = next(ln for ln in stdout.splitlines() if f"recording {out}" in ln)
    assert "NOT complete: stopped by a write failure" in summary, stdout


def test_a_killed_live_recording_holds_its_samples_to_the_last_seconds(tmp_path: Path) -> None:
    """Class 12: a live recording's samples reach the disk every LIVE_FLUSH_S (2 s) of wall time,
    so a SIGKILL loses at most that and a margin; the file stays readable. At rate 10 the file's
    rows must reach within 10 x (2 s + 1.5 s) time units of where the session was at the kill
    (it wrote a batch every 10 s before: the last ~8 s of this test were lost)."""
    out = tmp_path / "killed.rrd"
    rate = 10.0
    proc = _live("--rate", str(rate), "--record", str(out))
    try:
        # the session runs once the first batch of rows is on disk (beyond the static data)
        wait_for(lambda: out.exists() and _rows_end(out) > 0.0, 120)
        t0, wall0 = _rows_end(out), time.monotonic()
        time.sleep(8.0)
        wall1 = time.monotonic()
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    rec = rrd.read(out)
    t, _ = rec.series("pads/upper/x")
    assert not rec.complete  # killed: no end-of-run record
    at_kill = t0 + rate * (wall1 - wall0)  # where the session was (it keeps pace at rate 10)
    assert t[-1] >= at_kill - rate * (LIVE_FLUSH_S + 1.5), (t[-1], at_kill, t0)
    assert t[-1] <= at_kill + rate * (LIVE_FLUSH_S + 1.0)  # t0 lagged the session by up to a batch


def _rows_end(path: Path) -> float:
    """The time of the last row on disk so far (0 while there is none)."""
    try:
        t, _ = rrd.read(path, entities=("pads/upper/x",)).series("pads/upper/x")
    except rrd.RecordingError:
        return 0.0
    return float(t[-1]) if len(t) else 0.0


@pytest.mark.parametrize(
    "command",
    [
        ["sweep", "--v", "1:1.1:2", "--t-transient", "1", "--t-record", "1", "--executor", "serial"],
        ["continue", "--law", "tanh", "--v", "1:1.3", "--sweeps", "0", "--executor", "serial"],
    ],
    ids=["sweep", "continue"],
)
def test_one_go_recordings_on_a_full_disk_are_one_line_and_end(tmp_path: Path, command: list[str]) -> None:
    """A sweep's and a continuation's `--out` (written in one go, `writer.save_whole`/`close_whole`)
    on a disk with 4 KB free: one line naming the file and the full disk, no traceback, no file
    left, and the process ends (their unbounded `flush()`/`disconnect()` was class 3's hang)."""
    with small_disk(tmp_path) as disk:
        _fill(disk, 4096)
        out = disk / "out.rrd"
        r = subprocess.run(
            [str(BIN / "stickslip"), *command, "--out", str(out)],
            capture_output=True,
            text=True,
            env=ENV,
            timeout=DEADLINE_S,
        )
        left = sorted(p.name for p in disk.iterdir())
    errors = [line for line in r.stderr.splitlines() if "error" in line]
    assert r.returncode != 0 and "Traceback" not in r.stderr, r.stderr
    assert len(errors) == 1 and "out.rrd" in errors[0] and "no space left" in errors[0], r.stderr
    assert left == ["filler"], left
