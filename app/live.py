"""The live simulation: a thread that owns the run, fed by a command queue.

GUI callbacks (and tests) only `post` commands; the simulation thread drains
the queue between chunks, advances the model at the requested rate (simulated
time units per wall second), and publishes a `Snapshot` under a lock. Readers
(the scene's render loop, the plots) take the latest snapshot and never touch
the simulation. Nothing here imports viser.
"""

from __future__ import annotations

import queue
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from model import stability
from model.analysis import dominant_frequency, stick_fraction
from model.integrate import CH, N_CH
from model.params import ParamError, Params
from model.reduced import STATE_NAMES
from model.simulate import BlowUp, Chunk, Result, make_simulator

#: Wall time one iteration of the loop may spend integrating (keeps commands responsive).
SLICE_S = 0.01
#: Simulated time that a single step advances while paused.
STEP_TIME = 0.01
#: Simulated time kept for the plots and the window statistics.
HISTORY_TIME = 5.0
SAMPLE_EVERY = 50


@dataclass(frozen=True)
class Command:
    """One request to the simulation thread."""

    kind: str  # play, pause, step, reset, set, brake, rate, record_start, record_stop, stop
    value: object = None


@dataclass
class Snapshot:
    """The latest published state: what the scene and the readouts draw."""

    t: float
    row: np.ndarray  # the latest trace row (channels of model.integrate.CHANNELS)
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
        self.post("stop")
        if self._thread is not None:
            self._thread.join(timeout)
        self._close_logger("stopped")

    # --- the loop (simulation thread only) -----------------------------------
    def _new_sim(self) -> None:
        self.sim = make_simulator(self.params, sample_every=SAMPLE_EVERY)
        self.history = self.sim.row()[None, :]
        self._w_field = None
        self._anchor = None  # (wall time, sim time) of the rate clock

    def _placeholder(self) -> Snapshot:
        """The initial state before the kernels are ready (pure Python: no compilation here)."""
        from model.simulate import initial_state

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
            message="starting: loading the numba kernels",
        )

    def _loop(self) -> None:
        self._new_sim()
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
            self._run_steps(max(1, round(STEP_TIME / self.params.dt)))
        elif k == "reset":
            self._new_sim()
            self._message = "reset to t = 0"
        elif k == "rate":
            rate = float(val)  # type: ignore[arg-type]
            if not rate > 0:
                raise ValueError(f"rate={rate}: must be > 0 (simulated time units per second)")
            self.rate, self._anchor = rate, None
        elif k == "set":
            changes = dict(val)  # type: ignore[call-overload]
            new = self.params.with_(**changes)
            speed_law = "v" in changes or "decel" in changes
            if "model" in changes or "p" in changes:  # a new state layout: start afresh
                self.params = new
                self._new_sim()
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
            self._open_logger(Path(val) if val else self._default_record_path())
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
            field_ = getattr(chunk, "w_field", None)
            if field_ is not None and len(field_):
                self._w_field = field_[-1].copy()
        if self._logger is not None:
            self._logger.chunk(chunk)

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
        )

    def _update_verdict(self) -> None:
        """Linear stability at the current speed (re-solved when v moves by 0.01 or params change)."""
        v = self.sim.speed()[0]
        key = (
            round(v, 2),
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

    # --- recording -------------------------------------------------------------
    def _default_record_path(self) -> Path:
        return Path("recordings") / f"live-{time.strftime('%Y%m%d-%H%M%S')}.rrd"

    def _open_logger(self, path: Path) -> None:
        self._close_logger("record restarted")
        if self._logger_factory is None:
            from app.recorder import RerunLogger

            self._logger = RerunLogger(path, properties={"command": "stickslip live"})
        else:
            self._logger = self._logger_factory(path)
        self._logger.start(self.sim)
        self._message = f"recording to {path}"

    def _close_logger(self, why: str) -> None:
        if self._logger is None:
            return
        sim = self.sim
        result = Result(
            params=self.params,
            trace=np.empty((0, N_CH)),
            status="ok",
            message=f"live session ({why}) at t={sim.t:.6g}",
            steps=sim.steps,
            wall_s=0.0,
            final_state=sim.state.copy(),
            t_end=sim.t,
        )
        logger, self._logger = self._logger, None
        logger.end(result)
        self._message = f"recording saved: {logger.path}"


def verdict_text(snap: Snapshot) -> str:
    """A readable line of the linear-stability verdict at the current speed."""
    re = snap.verdict.get("max_real")
    vc = snap.verdict.get("critical_speed")
    v = snap["v"]
    crit = f"critical speed {vc:.3f}" if vc is not None else "no critical speed in [0.2, 2]"
    if re is None:
        return f"v = {v:.3f}: disc at rest, no sliding equilibrium; {crit}"
    state = "UNSTABLE (stick-slip expected)" if re > 0 else "stable (oscillations decay)"
    return f"v = {v:.3f}: largest real part {re:+.3f}, equilibrium {state}; {crit}"


def regime_text(snap: Snapshot) -> str:
    if snap.stick_fraction > 1e-3:
        return "stick-slip"
    x = snap.history[:, CH["x_u"]]
    return "sliding (oscillating)" if len(x) and np.ptp(x) > 2e-5 else "steady sliding"


__all__ = ["Command", "LiveSim", "Snapshot", "regime_text", "verdict_text"]
