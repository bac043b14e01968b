"""The live simulation: a thread that owns the run, fed by a command queue.

GUI callbacks (and tests) only `post` commands; the simulation thread drains
the queue between chunks, advances the model at the requested rate (simulated
time units per wall second), and publishes a `Snapshot` under a lock. Readers
(the scene's render loop, the plots) take the latest snapshot and never touch
the simulation. Nothing here imports viser.

Start-up: the thread first compiles (or loads) the numba kernels (stickslip.model.integration.warmup) and says
so in the snapshot (``phase == "starting"``); the rate it reports starts after that.
Failures are never silent: an exception in the simulation or the recording ends the
thread with ``phase == "failed"`` and a one-line ``error`` that the page and the terminal
show (the CLI then exits non-zero).
"""

from __future__ import annotations

import math
import queue
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from stickslip.model.analysis import stability
from stickslip.model.analysis.regime import dominant_frequency, stick_fraction
from stickslip.model.description.params import ParamError, Params
from stickslip.model.integration import warmup
from stickslip.model.integration.rk4 import CH, N_CH
from stickslip.model.integration.simulate import BlowUp, Chunk, Result, make_simulator
from stickslip.model.systems.reduced import STATE_NAMES

#: Wall time one iteration of the loop may spend integrating (keeps commands responsive).
SLICE_S = 0.01
#: Simulated time that a single step advances while paused.
STEP_TIME = 0.01
#: Simulated time kept for the plots and the window statistics.
HISTORY_TIME = 5.0
#: Simulated time kept for the spectrum and the Listen clip (at most LONG_ROWS rows).
LONG_HISTORY_TIME = 100.0
LONG_ROWS = 50_000
SAMPLE_EVERY = 50
#: A live recording's batches: at most this many rows, or this many wall seconds (a SIGKILL
#: loses at most the last LIVE_FLUSH_S of the session).
LIVE_FLUSH_ROWS = 65536
LIVE_FLUSH_S = 10.0
#: Allowed playback rates (simulated time units per wall second): slower than 1e-4 nothing
#: moves, faster than 1e5 the machine only drops time.
RATE_RANGE = (1e-4, 1e5)


def next_recording_path(path: Path) -> Path:
    """``run.rrd`` -> ``run-2.rrd`` -> ``run-3.rrd``: the file a reset session records into next."""
    stem, n = path.stem, 2
    head, _, tail = stem.rpartition("-")
    if head and tail.isdigit() and len(tail) <= 3:  # a counter, not a time stamp (live-DATE-TIME)
        stem, n = head, int(tail) + 1
    return path.with_name(f"{stem}-{n}{path.suffix}")


def check_rate(rate: float, what: str = "rate") -> float:
    """``rate`` if it is a finite number in RATE_RANGE; ValueError naming the range otherwise."""
    lo, hi = RATE_RANGE
    if not (math.isfinite(rate) and lo <= rate <= hi):
        raise ValueError(f"{what}={rate}: must be in [{lo:g}, {hi:g}] (simulated time units per wall second)")
    return float(rate)


class RecordingFailed(RuntimeError):
    """Writing the live recording failed (the message names the file and the reason)."""

    def __init__(self, path: Path | str, cause: BaseException | str) -> None:
        reason = cause.strerror if isinstance(cause, OSError) and cause.strerror else str(cause)
        # the recorder's own messages name the file already: say it once
        super().__init__(reason if str(path) in reason else f"recording to {path} failed: {reason}")


class RowRing:
    """The last ``capacity`` trace rows, appended chunk by chunk without reallocating."""

    def __init__(self, capacity: int) -> None:
        self.buf = np.empty((max(2, capacity), N_CH))
        self.n = 0  # rows written in all
        self.lock = threading.Lock()

    def extend(self, rows: np.ndarray) -> None:
        cap = len(self.buf)
        rows = rows[-cap:]
        with self.lock:
            i = self.n % cap
            first = min(len(rows), cap - i)
            self.buf[i : i + first] = rows[:first]
            self.buf[: len(rows) - first] = rows[first:]
            self.n += len(rows)

    def last(self, duration: float) -> np.ndarray:
        """A copy of the rows of the last ``duration`` time units, oldest first."""
        cap = len(self.buf)
        with self.lock:
            k = min(self.n, cap)
            if k == 0:
                return np.empty((0, N_CH))
            i = self.n % cap
            rows = np.concatenate([self.buf[i:k], self.buf[:i]]) if self.n > cap else self.buf[:k].copy()
        return rows[rows[:, 0] > rows[-1, 0] - duration]


@dataclass(frozen=True)
class Command:
    """One request to the simulation thread."""

    kind: str  # play, pause, step, reset, set, brake, rate, record_start, record_stop, stop
    value: object = None


@dataclass
class Snapshot:
    """The latest published state: what the scene and the readouts draw."""

    t: float
    row: np.ndarray  # the latest trace row (channels of stickslip.model.integration.rk4.CHANNELS)
    w_field: np.ndarray | None  # W at the nodes (FD model) or None
    playing: bool
    rate: float
    params: Params
    history: np.ndarray  # (n, N_CH) rows of the last HISTORY_TIME
    stick_fraction: float
    dominant_hz: float
    verdict: dict[str, float | None] = field(default_factory=dict)
    recording: str | None = None
    message: str = ""
    steps_per_s: float = 0.0
    seq: int = 0
    phase: str = "running"  # starting (kernels compiling/loading), running, failed
    phase_since: float = 0.0  # perf_counter() when the phase began
    error: str | None = None

    def __getitem__(self, name: str) -> float:
        return float(self.row[CH[name]])


class LiveSim:
    """The simulation thread of `stickslip live`."""

    def __init__(
        self,
        params: Params,
        rate: float = 1.0,
        record: Path | None = None,
        playing: bool = True,
        logger_factory=None,
    ) -> None:
        self.params = params
        self.rate = rate
        self.playing = playing
        self.commands: queue.Queue[Command] = queue.Queue()
        self._lock = threading.Lock()
        self._logger_factory = logger_factory
        self._logger = None
        self._record_path = record
        self._thread: threading.Thread | None = None
        self._running = False
        self._message = ""
        self._seq = 0
        self._verdict: dict[str, float | None] = {}
        self._verdict_key: tuple | None = None
        self.sim = None  # built (and its kernels compiled or loaded) in the simulation thread
        self.compile_s: float | None = None  # the warm-up's seconds (not counted as sim speed)
        self.error: str | None = None
        self._phase, self._phase_since = "starting", time.perf_counter()
        notice = warmup.compile_notice(params)
        self.cached = notice is None
        self._message = notice or "loading the numba kernels (about 1 s)"
        self._snapshot = self._placeholder()

    # --- public API (any thread) ---------------------------------------------
    def post(self, kind: str, value: object = None) -> None:
        self.commands.put(Command(kind, value))

    def snapshot(self) -> Snapshot:
        with self._lock:
            return self._snapshot

    def start(self) -> None:
        self._running = True
        self._thread = threading.Thread(target=self._loop, name="simulation", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 10.0) -> None:
        """Stop the thread and close the recording (a failure to close it sets `error`)."""
        self.post("stop")
        if self._thread is not None:
            self._thread.join(timeout)
        try:
            self._close_logger("stopped")
        except Exception as exc:  # reported, never swallowed: the CLI exits non-zero
            self._fail(f"closing the recording failed: {exc}")

    @property
    def failed(self) -> bool:
        return self.error is not None

    def recent(self, duration: float) -> np.ndarray:
        """Trace rows of the last ``duration`` time units (up to LONG_HISTORY_TIME), any thread."""
        ring = getattr(self, "long", None)
        return ring.last(duration) if ring is not None else np.empty((0, N_CH))

    # --- the loop (simulation thread only) -----------------------------------
    def _new_sim(self) -> None:
        self.sim = make_simulator(self.params, sample_every=SAMPLE_EVERY)
        rows_per_unit = 1.0 / (self.params.dt * SAMPLE_EVERY)
        ring = RowRing(min(LONG_ROWS, math.ceil(LONG_HISTORY_TIME * rows_per_unit) + 1))
        ring.extend(self.sim.row()[None, :])
        self.long = ring
        self.history = self.sim.row()[None, :]
        self._w_field = None
        self._anchor = None  # (wall time, sim time) of the rate clock

    def _placeholder(self) -> Snapshot:
        """The initial state before the kernels are ready (pure Python: no compilation here)."""
        from stickslip.model.integration.simulate import initial_state

        row = np.zeros(N_CH)
        row[1 : 1 + len(STATE_NAMES)] = initial_state(self.params)[: len(STATE_NAMES)]
        row[CH["v"]] = self.params.v
        return Snapshot(
            t=0.0,
            row=row,
            w_field=None,
            playing=self.playing,
            rate=self.rate,
            params=self.params,
            history=row[None, :],
            stick_fraction=0.0,
            dominant_hz=0.0,
            message=self._message,
            phase=self._phase,
            phase_since=self._phase_since,
            error=self.error,
        )

    def _fail(self, error: str) -> None:
        """End the run with a one-line error that the page and the terminal show."""
        if self.error is None:
            self.error = error
        self._running, self.playing = False, False
        self._phase, self._phase_since = "failed", time.perf_counter()
        with self._lock:
            snap = self._snapshot
            self._snapshot = Snapshot(
                **{**snap.__dict__, "phase": "failed", "error": self.error, "playing": False}
            )

    def _loop(self) -> None:
        try:
            self._run()
        except Exception as exc:  # any failure reaches the page, the terminal and the exit code
            logger, self._logger = self._logger, None
            if logger is not None:
                try:
                    logger.end(self._result("failed"))
                except Exception:
                    pass  # the first error is the one reported
            why = str(exc) if isinstance(exc, RecordingFailed) else f"{type(exc).__name__}: {exc}"
            self._fail(f"simulation stopped: {why}")

    def _run(self) -> None:
        self.compile_s = warmup.warm_up(self.params)
        self._new_sim()
        self._phase, self._phase_since = "running", time.perf_counter()
        self._message = "" if self.cached else f"kernels compiled in {self.compile_s:.0f} s"
        if self._record_path is not None:
            self._open_logger(self._record_path)
        last_rate_t, last_rate_steps = time.perf_counter(), 0
        steps_done = 0
        while self._running:
            self._drain()
            if not self._running:
                break
            advanced = 0
            if self.playing:
                advanced = self._advance_to_clock()
            steps_done += advanced
            now = time.perf_counter()
            if now - last_rate_t > 0.5:
                self._sps = (steps_done - last_rate_steps) / (now - last_rate_t)
                last_rate_t, last_rate_steps = now, steps_done
            self._publish()
            if advanced == 0:
                time.sleep(0.005)

    def _drain(self) -> None:
        while True:
            try:
                cmd = self.commands.get_nowait()
            except queue.Empty:
                return
            try:
                self._apply(cmd)
            except (ParamError, ValueError) as exc:
                self._message = str(exc)

    def _apply(self, cmd: Command) -> None:
        k, val = cmd.kind, cmd.value
        if k == "stop":
            self._running = False
        elif k == "play":
            self.playing, self._anchor = True, None
        elif k == "pause":
            self.playing = False
        elif k == "step":
            self.playing = False
            n = max(1, round(STEP_TIME / self.params.dt))
            self._run_steps(n)
            self._message = f"stepped {n * self.params.dt:g} time units ({n} RK4 steps)"
        elif k == "reset":
            self._restart("reset to t = 0")
        elif k == "rate":
            self.rate, self._anchor = check_rate(float(val)), None  # type: ignore[arg-type]
        elif k == "set":
            changes = dict(val)  # type: ignore[call-overload]
            new = self.params.with_(**changes)
            speed_law = "v" in changes or "decel" in changes
            if "model" in changes or "p" in changes:  # a new state layout: start afresh
                self.params = new
                self._restart("restarted")
            else:
                self.sim.set_params(new, restart_speed=speed_law)
                self.params = new
            self._message = ", ".join(f"{a} = {b}" for a, b in changes.items())
        elif k == "brake":
            decel = float(val) if val is not None else self.params.decel  # type: ignore[arg-type]
            if not decel < 0:
                raise ValueError(f"brake: deceleration a-bar={decel} must be < 0")
            self.sim.brake(decel)
            self.params = self.params.with_(decel=decel)
            self._message = f"braking at a-bar = {decel:g} from v = {self.sim.speed()[0]:.3f}"
        elif k == "record_start":
            from stickslip.app.options import CliError
            from stickslip.app.paths import check_output_path

            try:  # a path refused before anything is written is a message, not a failure
                path = check_output_path(Path(val) if val else self._default_record_path(), ".rrd", "record")
            except CliError as exc:
                self._message = f"not recording: {exc}"
                return
            self._open_logger(path)
        elif k == "record_stop":
            self._close_logger("record stopped")
        else:
            raise ValueError(f"unknown command {k!r}")

    def _advance_to_clock(self) -> int:
        now = time.perf_counter()
        if self._anchor is None:
            self._anchor = (now, self.sim.t)
        wall0, t0 = self._anchor
        target = t0 + self.rate * (now - wall0)
        lag = target - self.sim.t
        if lag > self.rate * 1.0:  # more than a second behind: the machine cannot keep up; drop
            self._anchor = (now, self.sim.t)
            lag = self.rate * SLICE_S
        steps = int(lag / self.params.dt)
        if steps <= 0:
            return 0
        budget = max(SAMPLE_EVERY, int(getattr(self, "_sps", 2e6) * SLICE_S))
        return self._run_steps(min(steps, budget))

    def _run_steps(self, n: int) -> int:
        try:
            chunk = self.sim.advance(n)
        except BlowUp as exc:
            chunk = exc.chunk
            self.playing = False
            self._message = exc.message
        self._take(chunk)
        return n

    def _take(self, chunk: Chunk) -> None:
        if len(chunk.rows):
            keep = self.history[self.history[:, 0] > chunk.rows[-1, 0] - HISTORY_TIME]
            self.history = np.concatenate([keep, chunk.rows])
            self.long.extend(chunk.rows)
            field_ = getattr(chunk, "w_field", None)
            if field_ is not None and len(field_):
                self._w_field = field_[-1].copy()
        if self._logger is not None:
            try:
                self._logger.chunk(chunk)
            except Exception as exc:
                raise RecordingFailed(self._logger.path, exc) from exc
            # the recorder's writer thread keeps its exception until end(): look now, so a
            # failing disk stops the session at once instead of at exit
            failure = self._logger.error
            if failure is not None:
                raise RecordingFailed(self._logger.path, failure)

    def _publish(self) -> None:
        self._update_verdict()
        snap = self._make_snapshot(getattr(self, "_sps", 0.0))
        with self._lock:
            self._snapshot = snap

    def _make_snapshot(self, sps: float) -> Snapshot:
        h = self.history
        win = h[h[:, 0] > h[-1, 0] - HISTORY_TIME]
        dom = dominant_frequency(win[:, 0], win[:, CH["x_u"]]) if len(win) > 64 else 0.0
        self._seq += 1
        return Snapshot(
            t=self.sim.t,
            row=h[-1].copy(),
            w_field=self._w_field,
            playing=self.playing,
            rate=self.rate,
            params=self.params,
            history=win.copy(),
            stick_fraction=stick_fraction(win[:, CH["stick_u"]]),
            dominant_hz=dom,
            verdict=dict(self._verdict),
            steps_per_s=sps,
            recording=str(self._logger.path) if self._logger is not None else None,
            message=self._message,
            seq=self._seq,
            phase=self._phase,
            phase_since=self._phase_since,
            error=self.error,
        )

    def _update_verdict(self) -> None:
        """Linear stability at the current speed (re-solved when v moves by 0.01 or params change)."""
        v = self.sim.speed()[0]
        key = (
            round(v, 2) if v > 0.0 else -1.0,  # at rest is its own case (no sliding equilibrium)
            tuple(
                sorted((k, val) for k, val in self.params.values.items() if k not in ("v", "decel", "t_end"))
            ),
        )
        if key == self._verdict_key:
            return
        crit_key = key[1]
        if self._verdict_key is None or self._verdict_key[1] != crit_key:
            try:
                self._verdict["critical_speed"] = stability.critical_speed(self.params)
            except RuntimeError:
                self._verdict["critical_speed"] = None
        self._verdict_key = key
        if v <= 0.0:
            self._verdict["max_real"] = None
            return
        try:
            self._verdict["max_real"] = stability.max_real_part(self.params, v)
        except RuntimeError:
            self._verdict["max_real"] = None

    def _restart(self, message: str) -> None:
        """A new run from t = 0. A recording in progress is closed and goes on in a new file
        (``NAME-2.rrd``, ``NAME-3.rrd``, ...): one file holds one run, its time never steps back."""
        recording = self._logger.path if self._logger is not None else None
        if recording is not None:
            self._close_logger("reset")
        self._new_sim()
        self._message = message
        if recording is not None:
            self._open_logger(next_recording_path(recording))
            self._message = f"{message}; recording goes on in {self._logger.path}"

    # --- recording -------------------------------------------------------------
    def _default_record_path(self) -> Path:
        return Path("recordings") / f"live-{time.strftime('%Y%m%d-%H%M%S')}.rrd"

    def _open_logger(self, path: Path) -> None:
        self._close_logger("record restarted")
        if self._logger_factory is None:
            from stickslip.app.recorder import RerunLogger

            # a live session has no end: batches are flushed every LIVE_FLUSH_S (not every 2 s),
            # which keeps the footer's in-memory index (~3 KB per chunk) growing at ~35 MB/hour
            # at rate 1 instead of ~170, while the file keeps its footer (rerun rrd verify)
            logger = RerunLogger(
                path,
                properties={"command": "stickslip live"},
                flush_rows=LIVE_FLUSH_ROWS,
                flush_s=LIVE_FLUSH_S,
            )
        else:
            logger = self._logger_factory(path)
        try:
            logger.start(self.sim)
        except Exception as exc:
            raise RecordingFailed(path, exc) from exc
        self._logger = logger
        self._message = "recording started"

    def _result(self, why: str) -> Result:
        sim = self.sim
        return Result(
            params=self.params,
            trace=np.empty((0, N_CH)),
            status="ok",
            message=f"live session ({why}) at t={sim.t:.6g}",
            steps=sim.steps,
            wall_s=0.0,
            final_state=sim.state.copy(),
            t_end=sim.t,
        )

    def _close_logger(self, why: str) -> None:
        if self._logger is None:
            return
        logger, self._logger = self._logger, None
        logger.end(self._result(why))
        self._message = f"recording saved: {logger.path}"


def regime_text(snap: Snapshot) -> str:
    """stick-slip, sliding (oscillating) or steady sliding, from the snapshot's window."""
    if snap.phase != "running":
        return snap.phase  # starting (kernels loading) or failed: no regime to tell yet
    if snap["v"] <= 0.0:
        return "disc at rest" + (", pads stuck" if snap.stick_fraction > 0.99 else "")
    if snap.stick_fraction > 1e-3:
        return "stick-slip"
    x = snap.history[:, CH["x_u"]]
    return "sliding (oscillating)" if len(x) and np.ptp(x) > 2e-5 else "steady sliding"


__all__ = [
    "RATE_RANGE",
    "Command",
    "LiveSim",
    "RecordingFailed",
    "RowRing",
    "Snapshot",
    "check_rate",
    "regime_text",
]
