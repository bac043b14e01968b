"""The live simulation: a thread that owns the run, fed by a command queue.

GUI callbacks (and tests) only `post` commands; the simulation thread drains
the queue between chunks, advances the model at the requested rate (simulated
time units per wall second), and publishes a `Snapshot` under a lock. Readers
(the scene's render loop, the plots) take the latest snapshot and never touch
the simulation. Nothing here imports viser. What a snapshot holds (and the rows kept for
the plots and the Listen clip) is stickslip.app.live.panels.snapshot's; the recording that a session
writes, stickslip.app.live.recording's; this module owns the thread, its commands and its
clock.

Start-up: the thread first compiles (or loads) the numba kernels
(stickslip.model.integration.warmup) and says so in the snapshot (``phase == "starting"``);
the rate it reports starts after that.
Failures are never silent: an exception in the simulation or the recording ends the
thread with ``phase == "failed"`` and a one-line ``error`` that the page and the terminal
show (the CLI then exits non-zero).
"""

from __future__ import annotations

import math
import os
import queue
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from stickslip.app.live import requests as rq
from stickslip.app.live.panels.snapshot import (
    HISTORY_TIME,
    LONG_HISTORY_TIME,
    LONG_ROWS,
    RowRing,
    Snapshot,
    StabilityVerdict,
    check_rate,
    window_statistics,
)
from stickslip.app.live.recording import LiveRecording, RecordingFailed, next_recording_path
from stickslip.app.options import CliError
from stickslip.app.paths import check_output_path
from stickslip.model.description.params import ParamError, Params
from stickslip.model.integration import warmup
from stickslip.model.integration.simulate import BlowUp, Chunk, Result, Simulator, Status
from stickslip.model.systems.build import build
from stickslip.model.systems.layout import CH, N_CH
from stickslip.model.systems.reduced import STATE_NAMES
from stickslip.model.systems.states import initial_state

#: Wall time one iteration of the loop may spend integrating (keeps commands responsive).
SLICE_S = 0.01
#: Simulated time that a single step advances while paused.
STEP_TIME = 0.01
SAMPLE_EVERY = 50


def compile_message(params: Params) -> str | None:
    """The start-up line while the kernels compile (None when they are cached): warmup's estimate
    (measured on this 2-core machine at load ~2.5) and, when the machine is busier now, the range
    that its load stretches it to (single-threaded compile: ~(load + 1) / cores slower; the
    estimate said 24 s where a run under load took ~90 s)."""
    notice = warmup.compile_notice(params)
    if notice is None:
        return None
    expected, cores = warmup.expected_compile_s(params), os.cpu_count() or 1
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else 0.0
    stretched = expected * max(1.0, (load + 1.0) / cores)
    if stretched < 1.2 * expected:
        return f"compiling kernels (first start only, about {expected:.0f} s; longer on a busy machine)"
    return (
        f"compiling kernels (first start only, {expected:.0f}-{stretched:.0f} s: about {expected:.0f} s "
        f"as measured, more under the machine's load now, {load:.1f} on {cores} cores)"
    )


class LiveSim:
    """The simulation thread of `stickslip live`."""

    def __init__(
        self,
        params: Params,
        rate: float = 1.0,
        record: Path | None = None,
        playing: bool = True,
        logger_factory: Callable[[Path], Any] | None = None,
    ) -> None:
        self.params = params
        self.rate = rate
        self.playing = playing
        self.commands: queue.Queue[rq.Request] = queue.Queue()
        self._lock = threading.Lock()
        self._recording = LiveRecording(logger_factory)
        self._record_path = record
        self._thread: threading.Thread | None = None
        self._running = False
        self._message = ""
        self._seq = 0
        self._verdict = StabilityVerdict()
        self.sim: Simulator | None = (
            None  # built (and its kernels compiled or loaded) in the simulation thread
        )
        self.compile_s: float | None = None  # the warm-up's seconds (not counted as sim speed)
        self.error: str | None = None
        self._phase, self._phase_since = "starting", time.perf_counter()
        notice = compile_message(params)
        self.cached = notice is None
        self._message = notice or "loading the numba kernels (about 1 s)"
        self._snapshot = self._placeholder()

    # --- public API (any thread) ---------------------------------------------
    def post(self, request: rq.Request) -> None:
        """Queue a request (`app.live.requests`) for the simulation thread: any thread may call this."""
        self.commands.put(request)

    def snapshot(self) -> Snapshot:
        with self._lock:
            return self._snapshot

    def start(self) -> None:
        self._running = True
        self._thread = threading.Thread(target=self._loop, name="simulation", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 10.0) -> None:
        """Stop the thread and close the recording (a failure to close it sets `error`)."""
        self.post(rq.Stop())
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

    @property
    def running(self) -> Simulator:
        """The simulator, once the simulation thread has built it (`_new_sim`)."""
        if self.sim is None:
            raise RuntimeError("the live simulator is not built yet")
        return self.sim

    # --- the loop (simulation thread only) -----------------------------------
    def _new_sim(self) -> None:
        self.sim = Simulator(build(self.params), sample_every=SAMPLE_EVERY)
        rows_per_unit = 1.0 / (self.params.dt * SAMPLE_EVERY)
        ring = RowRing(min(LONG_ROWS, math.ceil(LONG_HISTORY_TIME * rows_per_unit) + 1))
        ring.extend(self.running.row()[None, :])
        self.long = ring
        self.history = self.running.row()[None, :]
        self._w_field = None
        self._anchor: tuple[float, float] | None = None  # (wall time, sim time) of the rate clock

    def _placeholder(self) -> Snapshot:
        """The initial state before the kernels are ready (pure Python: no compilation here)."""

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
            if self._recording.active:
                self._recording.abandon(self._result("failed"))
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

    def _apply(self, cmd: rq.Request) -> None:
        match cmd:
            case rq.Stop():
                self._running = False
            case rq.Play():
                self.playing, self._anchor = True, None
                if self._message.startswith("stepped "):  # said of a paused run: not true once it plays
                    self._message = ""
            case rq.Pause():
                self.playing = False
            case rq.Step():
                self._step()
            case rq.Reset():
                self._restart("reset to t = 0")
            case rq.Rate(rate):
                self.rate, self._anchor = check_rate(float(rate)), None
            case rq.SetParams(changes):
                self._set(dict(changes))
            case rq.Brake(decel):
                self._brake(decel)
            case rq.RecordStart(path):
                self._record_start(path)
            case rq.RecordStop():
                self._close_logger("record stopped")
            case _:
                raise ValueError(f"unknown request {cmd!r}")

    def _step(self) -> None:
        self.playing = False
        n = max(1, round(STEP_TIME / self.params.dt))
        self._run_steps(n)
        self._message = f"stepped {n * self.params.dt:g} time units ({n} RK4 steps)"

    def _set(self, changes: dict[str, float | str]) -> None:
        new = self.params.with_(**changes)
        speed_law = "v" in changes or "decel" in changes
        if "model" in changes or "p" in changes:  # a new state layout: start afresh
            self.params = new
            self._restart("restarted")
        else:
            self.running.set_params(new, restart_speed=speed_law)
            self.params = new
        self._message = ", ".join(f"{a} = {b}" for a, b in changes.items())

    def _brake(self, value: float | None) -> None:
        decel = float(value) if value is not None else self.params.decel
        if not decel < 0:
            raise ValueError(f"brake: deceleration a-bar={decel} must be < 0")
        self.running.brake(decel)
        self.params = self.params.with_(decel=decel)
        self._message = f"braking at a-bar = {decel:g} from v = {self.running.speed()[0]:.3f}"

    def _record_start(self, val: str | None) -> None:
        try:  # a path refused before anything is written is a message, not a failure
            path = check_output_path(Path(str(val)) if val else self._default_record_path(), ".rrd", "record")
        except CliError as exc:
            self._message = f"not recording: {exc}"
            return
        self._open_logger(path)

    def _advance_to_clock(self) -> int:
        now = time.perf_counter()
        if self._anchor is None:
            self._anchor = (now, self.running.t)
        wall0, t0 = self._anchor
        target = t0 + self.rate * (now - wall0)
        lag = target - self.running.t
        if lag > self.rate * 1.0:  # more than a second behind: the machine cannot keep up; drop
            self._anchor = (now, self.running.t)
            lag = self.rate * SLICE_S
        steps = int(lag / self.params.dt)
        if steps <= 0:
            return 0
        budget = max(SAMPLE_EVERY, int(getattr(self, "_sps", 2e6) * SLICE_S))
        return self._run_steps(min(steps, budget))

    def _run_steps(self, n: int) -> int:
        try:
            chunk = self.running.advance(n)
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
            field_ = chunk.fields.get("w")
            if field_ is not None and len(field_):
                self._w_field = field_[-1].copy()
        self._recording.chunk(chunk)  # RecordingFailed ends the session

    def _publish(self) -> None:
        self._verdict.update(self.params, self.running.speed()[0])
        snap = self._make_snapshot(getattr(self, "_sps", 0.0))
        with self._lock:
            self._snapshot = snap

    def _make_snapshot(self, sps: float) -> Snapshot:
        h = self.history
        win = h[h[:, 0] > h[-1, 0] - HISTORY_TIME]
        stick, dom = window_statistics(win)
        self._seq += 1
        return Snapshot(
            t=self.running.t,
            row=h[-1].copy(),
            w_field=self._w_field,
            playing=self.playing,
            rate=self.rate,
            params=self.params,
            history=win.copy(),
            stick_fraction=stick,
            dominant_hz=dom,
            verdict=self._verdict.now(),
            steps_per_s=sps,
            recording=str(self._recording.path) if self._recording.active else None,
            message=self._message,
            seq=self._seq,
            phase=self._phase,
            phase_since=self._phase_since,
            error=self.error,
        )

    def _restart(self, message: str) -> None:
        """A new run from t = 0. A recording in progress is closed and goes on in a new file
        (``NAME-2.rrd``, ``NAME-3.rrd``, ...): one file holds one run, its time never steps back."""
        recording = self._recording.path
        if recording is not None:
            self._close_logger("reset")
        self._new_sim()
        self._message = message
        if recording is not None:
            self._open_logger(next_recording_path(recording))
            self._message = f"{message}; recording goes on in {self._recording.path}"

    # --- recording -------------------------------------------------------------
    def _default_record_path(self) -> Path:
        return Path("recordings") / f"live-{time.strftime('%Y%m%d-%H%M%S')}.rrd"

    def _open_logger(self, path: Path) -> None:
        self._close_logger("record restarted")
        self._recording.open(path, self.sim)  # RecordingFailed ends the session
        self._message = "recording started"

    def _result(self, why: str) -> Result:
        sim = self.running
        return Result(
            params=self.params,
            trace=np.empty((0, N_CH)),
            status=Status.OK,
            message=f"live session ({why}) at t={sim.t:.6g}",
            steps=sim.steps,
            wall_s=0.0,
            final_state=sim.state.copy(),
            t_end=sim.t,
        )

    def _close_logger(self, why: str) -> None:
        if not self._recording.active:
            return
        path = self._recording.close(self._result(why))
        self._message = f"recording saved: {path}"


__all__ = [
    "SAMPLE_EVERY",
    "STEP_TIME",
    "LiveSim",
    "RecordingFailed",
    "compile_message",
]
