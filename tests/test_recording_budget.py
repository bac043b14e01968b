"""The live recording's budget (issue 21): full density at rate 1, thinned rows at high rates, a
size cap that closes the file complete while the session goes on; and replay in bounded memory
on a large recording."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from stickslip.app.live.budget import ROWS_PER_WALL_S, THIN_WINDOW_S, Thinning, parse_size
from stickslip.app.recording import rrd

BIN = Path(sys.executable).parent
ENV = {**os.environ, "RERUN_ANALYTICS": "0"}


def _feed(
    thin: Thinning, rate: float, seconds: float, sample_dt: float = 0.005, start: float = 0.0
) -> tuple[np.ndarray, list]:
    """Rows arriving as the live loop makes them (a chunk every 10 ms of wall time) at ``rate``
    time units per wall second from wall time ``start``; the kept times and (wall second, rows
    kept in it)."""
    kept, per_second = [], []
    t, wall, dt_wall = start * rate, start, 0.01
    seconds += start
    n_per_chunk = rate * dt_wall / sample_dt
    carry = 0.0
    while wall < seconds:
        carry += n_per_chunk
        n = int(carry)
        carry -= n
        rows = np.zeros((n, 3))
        rows[:, 0] = t + sample_dt * np.arange(1, n + 1)
        t = rows[-1, 0] if n else t
        keep = thin.take(rows, wall)
        kept.append(rows[keep, 0])
        per_second.append((int(wall), len(keep)))
        wall += dt_wall
    counts: dict[int, int] = {}
    for sec, k in per_second:
        counts[sec] = counts.get(sec, 0) + k
    return np.concatenate(kept), sorted(counts.items())


def test_rate_1_keeps_every_sample() -> None:
    thin = Thinning()
    times, _ = _feed(thin, 1.0, 5.0)
    assert len(times) == thin.rows_in and thin.max_stride == 1
    assert np.allclose(np.diff(times), 0.005)
    assert not thin.properties()["thinned"]


@pytest.mark.parametrize("rate", [30.0, 100.0, 1000.0])
def test_high_rates_keep_a_uniform_grid_within_the_budget(rate: float) -> None:
    """Every wall second after the first window writes at most the budget's rows, on a uniform
    grid of every stride-th sample; at 30 units/s (6000 rows/s) the stride is 3."""
    thin = Thinning()
    times, counts = _feed(thin, rate, 6.0)
    steady = [k for sec, k in counts if sec >= 1]
    assert max(steady) <= ROWS_PER_WALL_S * 1.05, counts
    assert min(steady) >= ROWS_PER_WALL_S / 2.5, counts  # not thinned more than it needs
    spacing = np.diff(times[times > THIN_WINDOW_S * rate * 2])
    assert np.allclose(spacing, spacing[0]) and spacing[0] == pytest.approx(0.005 * thin.stride)
    need = rate * 200 / ROWS_PER_WALL_S  # 200 samples per time unit
    assert np.ceil(need / 1.02) <= thin.stride <= np.ceil(need)  # within the 2 % jitter allowance
    props = thin.properties()
    assert props["thinned"] and props["stride_max"] == thin.stride and props["rows_kept"] == len(times)


def test_the_stride_comes_back_down_when_the_rate_drops() -> None:
    """A burst (the start's catch-up, or --rate 1000 then 30 from the page) thins hard; back at
    30 units/s the stride returns to what 30 needs, 3, and at rate 1 to every sample."""
    thin = Thinning()
    _feed(thin, 1000.0, 2.0)
    assert thin.stride >= 98
    _feed(thin, 30.0, 3.0, start=2.0)
    assert thin.stride == 3
    _feed(thin, 1.0, 3.0, start=5.0)
    assert thin.stride == 1 and thin.max_stride >= 98


@pytest.mark.parametrize(("text", "value"), [("500M", 5e8), ("2G", 2e9), ("1.5GB", 1.5e9), ("3000000", 3e6)])
def test_record_max_sizes(text: str, value: float) -> None:
    assert parse_size(text) == value


@pytest.mark.parametrize("text", ["5k", "0", "-1G", "lots", "nan", "1e400"])
def test_record_max_refuses_in_one_line(text: str) -> None:
    with pytest.raises(ValueError, match=r"--record-max=.*at least 1 MB"):
        parse_size(text)


@pytest.mark.slow
def test_the_cap_closes_the_recording_complete_and_the_session_goes_on(tmp_path: Path) -> None:
    """`live --rate 100 --record-max 6M`: the terminal warns at 80 % and at the cap, the file is
    closed complete (its end-of-run record written, the reader reads it to its end) within a few
    per cent under the cap (the rows not yet handed to Rerun are dropped at the close: it stopped
    ~8 % early when it projected two batches and a footer ahead), its metadata and `check` say how
    it was thinned, and the simulation runs on past it."""
    from tests.browser import free_port

    out = tmp_path / "capped.rrd"
    cap = 6e6
    cmd = ["live", "--port", str(free_port()), "--rate", "100", "--record", str(out), "--record-max", "6M"]
    proc = subprocess.Popen(
        [str(BIN / "stickslip"), *cmd],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=ENV,
    )
    lines: list[str] = []
    assert proc.stdout is not None
    for line in proc.stdout:
        lines.append(line)
        if "reached --record-max" in line:
            break
    capped_at = time.monotonic()
    text = "".join(lines)
    assert "reached --record-max = 6 MB" in text, text
    warn = next(i for i, ln in enumerate(lines) if "% of --record-max" in ln)
    assert warn < len(lines) - 1  # the 80 % notice came first
    time.sleep(3)  # the file is closed (its last batch and end-of-run record written)
    size_at_cap = out.stat().st_size
    time.sleep(2)
    assert proc.poll() is None  # the session goes on
    proc.send_signal(signal.SIGINT)
    rest, _ = proc.communicate(timeout=60)
    assert proc.returncode == 130, rest
    assert time.monotonic() - capped_at > 5
    # nothing written after the cap, and the file ends within a batch (~0.3 s at ~1.6 MB/s) of it
    assert out.stat().st_size == size_at_cap <= 1.02 * cap
    assert size_at_cap >= 0.85 * cap, size_at_cap
    summary = next(ln for ln in rest.splitlines() if "recording saved" in ln)
    assert str(out) in summary and "complete (closed at --record-max)" in summary and "MB" in summary
    assert "at t = " in text and "its rows end at t = " in text
    rec = rrd.read(out, entities=("pads/upper/x",))
    t, _ = rec.series("pads/upper/x")
    assert rec.complete and rec.status == "ok" and t[-1] == pytest.approx(float(rec.result["t_end"]), abs=0.1)
    thin = rec.properties["thinning"]
    assert thin["thinned"] and thin["stride_max"] >= 10  # 100 units/s = 20000 samples/s for 2000
    # the kept rows lie on the sample grid (0.005) thinned by a whole stride, at most stride_max: the
    # stride is re-decided every 0.5 s, so under load the last half may have run at another one
    stride = np.median(np.diff(t[len(t) // 2 :])) / 0.005
    assert stride == pytest.approx(round(stride), abs=0.01), stride
    assert 2 <= round(stride) <= thin["stride_max"], (stride, thin)
    check = subprocess.run(
        [str(BIN / "stickslip"), "check", str(out)], capture_output=True, text=True, timeout=120
    )
    assert check.returncode == 0, check.stderr
    said = r"thinned while recorded .* at most 1 in \d+ samples, [0-9,]+ of [0-9,]+ rows kept"
    assert re.search(said, check.stdout), check.stdout


def _capped_run(out: Path, max_bytes: float | None) -> tuple[object, list[str], list[int]]:
    """Six small chunks, then one ten times larger (the simulation thread stalled under load),
    through a BudgetedLogger on a real RerunLogger capped at ``max_bytes``; the logger, its
    notices and the file's size after each chunk."""
    from stickslip.app.live.budget import CLOSE_BYTES, BudgetedLogger
    from stickslip.app.recording.recorder import RerunLogger
    from stickslip.model.description.params import Params
    from stickslip.model.integration.simulate import Simulator
    from stickslip.model.systems.build import build

    sim = Simulator(build(Params({"v": 1.0})), sample_every=5)
    inner = RerunLogger(
        out,
        flush_rows=400,
        flush_s=1e3,
        footer=False,
        confirm=True,
        threaded=False,
        max_bytes=None if max_bytes is None else max_bytes - CLOSE_BYTES,
    )
    notices: list[str] = []
    logger = BudgetedLogger(inner, max_bytes, notices.append, rows_per_s=1e9)
    logger.start(sim)
    sizes = []
    for steps in [2000] * 6 + [20000]:
        logger.chunk(sim.advance(steps))
        sizes.append(out.stat().st_size)
    logger.end(SimpleNamespace(status="ok", message="test", t_end=sim.t, steps=0, wall_s=0.0))
    return logger, notices, sizes


def test_a_batch_larger_than_the_projection_saw_is_cut_to_fit_the_cap(tmp_path: Path) -> None:
    """The cap holds when a batch is ten times the recent ones (CI's one miss: the live loop
    stalled under load, and a 6 MB cap closed at 6.16 MB): the writer draws only the rows that
    fit, the file closes complete under the cap, and its rows end where the cut was."""
    _, _, free = _capped_run(tmp_path / "free.rrd", None)
    cap = (free[5] + free[6]) / 2  # half way through the large batch
    logger, notices, sizes = _capped_run(tmp_path / "capped.rrd", cap)
    assert logger.capped and any("reached --record-max" in n for n in notices), notices
    size = (tmp_path / "capped.rrd").stat().st_size
    assert sizes[5] < size <= cap, (sizes, size, cap)
    rec = rrd.read(tmp_path / "capped.rrd", entities=("pads/upper/x",))
    t, _ = rec.series("pads/upper/x")
    assert rec.complete and t[-1] == pytest.approx(float(rec.result["t_end"]))
    assert 1.2 < t[-1] < 3.0  # some of the large batch's rows (t = 1.2 to 3.2), not all


def test_a_writer_a_full_queue_behind_does_not_deadlock_the_run(tmp_path: Path) -> None:
    """A worker that draws slower than the run hands over (a batch per chunk, each draw 20 ms) fills
    the queue: the run waits for room and goes on, every row reaches the file in time order and
    the file closes complete. (The run used to wait for room holding the pending rows' lock, which
    the worker takes after each batch: `stickslip run --t-end 600` hung in a clean-clone CI.)"""
    import threading

    import rerun as rr

    from stickslip.app.recording.batch import Batch
    from stickslip.app.recording.recorder import TIMELINE
    from stickslip.app.recording.writer import QUEUE_BATCHES, BatchWriter
    from stickslip.model.systems.layout import CH, N_CH

    drawn: list[float] = []

    def draw(batch: Batch) -> None:
        time.sleep(0.02)
        t = batch.rows[:, CH["t"]]
        index = [rr.TimeColumn(TIMELINE, duration=np.round(t * 1e9).astype("timedelta64[ns]"))]
        rec.send_columns("pads/upper/x", indexes=index, columns=rr.Scalars.columns(scalars=t))
        drawn.extend(t.tolist())

    path = tmp_path / "slow.rrd"
    writer = BatchWriter(path, draw, lambda batch: 0.0, flush_rows=1, eager_rows=1)
    rec = rr.RecordingStream("stickslip-test")
    writer.open(rec, lambda: None, footer=True)

    def chunk(t: float) -> SimpleNamespace:
        rows = np.zeros((1, N_CH))
        rows[0, CH["t"]] = t
        return SimpleNamespace(rows=rows, fields={})

    writer.start_thread(
        lambda: rec.send_property("run", rr.AnyValues(second_per_unit=1.0)), Batch(chunk(0.0).rows)
    )
    n = 10 * QUEUE_BATCHES
    run = threading.Thread(target=lambda: [writer.add(chunk(float(k))) for k in range(1, n + 1)], daemon=True)
    run.start()
    run.join(timeout=30.0)
    assert not run.is_alive(), "the run and the writer wait on each other"
    writer.close({"status": "ok", "message": "", "t_end": float(n)})
    assert drawn == [float(k) for k in range(n + 1)]
    read = rrd.read(path, entities=("pads/upper/x",))
    assert read.complete and read.series("pads/upper/x")[1].tolist() == drawn


@pytest.fixture(scope="session")
def big_recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A recording of ~0.3 GB with 600,000 rows (`stickslip run`, scalars every 10 steps)."""
    out = tmp_path_factory.mktemp("big") / "big.rrd"
    subprocess.run(
        [str(BIN / "stickslip"), "run", "--t-end", "600", "--sample-every", "10", "--out", str(out)],
        check=True,
        capture_output=True,
        env=ENV,
        timeout=900,
    )
    return out


def _replay_peak_mb(path: Path) -> tuple[float, str]:
    """`stickslip replay FILE`'s peak RSS once it has read the whole file, and its output."""
    from tests.browser import free_port

    proc = subprocess.Popen(
        [str(BIN / "stickslip"), "replay", str(path), "--port", str(free_port()), "--duration", "300"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=ENV,
    )
    lines = []
    assert proc.stdout is not None
    for line in proc.stdout:
        lines.append(line)
        if "read all of" in line or "error" in line:
            break  # (a replay that never says so ends after --duration, and the test fails)
    with open(f"/proc/{proc.pid}/status") as f:
        peak = next(int(ln.split()[1]) / 1024 for ln in f if ln.startswith("VmHWM"))
    proc.send_signal(signal.SIGINT)
    rest, _ = proc.communicate(timeout=60)
    return peak, "".join(lines) + rest


@pytest.mark.slow
def test_replay_of_a_large_recording_stays_in_bounded_memory(big_recording: Path, tmp_path: Path) -> None:
    """Replay's memory does not grow with the file: its peak RSS on a 0.3 GB recording of
    600,000 rows is within 200 MB of its peak on a 10-unit one (reading all of it into memory,
    as replay did, took ~2x the file: ~600 MB more), and under the issue's 450 MB in all. Measured
    +100 to +131 MB on clean-clone runs."""
    small = tmp_path / "small.rrd"
    subprocess.run([str(BIN / "stickslip"), "run", "--t-end", "10", "--out", str(small)], check=True, env=ENV)
    base, _ = _replay_peak_mb(small)
    peak, text = _replay_peak_mb(big_recording)
    m = re.search(r"read all of .*: t in \[0, ([0-9.]+)\], ([0-9,]+) rows", text)
    assert m, text
    assert float(m.group(1)) == pytest.approx(600.0, abs=0.01) and int(m.group(2).replace(",", "")) == 600_001
    assert big_recording.stat().st_size > 2.5e8
    assert peak - base < 200.0 and peak < 450.0, (peak, base)
