"""The one simulator: it owns time, chunks, the blow-up check and the observers, for any System.

`Simulator(system)` holds the mutable run (state, time, the speed law) of a frozen
`systems.system.System`; `advance` runs one compiled chunk of RK4 steps (`schemes.rk4`)
and returns a `Chunk` (trace rows and the system's declared fields); `run` is the loop that
hands chunks to observers and ends with a `Result` whose `status` says how it ended.
`simulate(params)` builds the system and runs it: the CLI, the recorder and the tests use it; the
live scene drives a `Simulator` from its own thread. Nothing here imports a viewer.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Protocol

import numpy as np

from stickslip.model.analysis.limits import MAX_ABS, diagnose_blowup
from stickslip.model.description.params import MAX_STEPS, ParamError, Params
from stickslip.model.integration.adaptive import ATOL, RTOL, AdaptiveStepper
from stickslip.model.systems.build import build
from stickslip.model.systems.layout import CH, CHANNELS, N_CH, Pads, channel
from stickslip.model.systems.reduced import DECEL, S_REF, T_REF, V0, disc_motion
from stickslip.model.systems.system import System

#: `run` hands the last chunk over in halves, down to this fraction of a chunk (`tail_chunk`).
TAIL_PARTS = 16
#: Said of every blow-up of a disc variant whose cause is known from the parameters alone.
WHY = {"literal": "the 'literal' disc (Eq. 9 as printed) has a negative modal stiffness: see docs/model.md"}


class Status(StrEnum):
    """How a run ended (a str: ``result.status == "ok"`` holds)."""

    OK = "ok"
    BLOWUP = "blowup"
    INTERRUPTED = "interrupted"


@dataclass
class Chunk:
    """Decimated trace rows produced by one `Simulator.advance` call, and the system's fields."""

    rows: np.ndarray  # (n, N_CH), columns named by CHANNELS
    params: Params
    fields: Mapping[str, np.ndarray] = field(default_factory=dict)  # name -> (n, width): System.fields

    def __getitem__(self, name: str) -> np.ndarray:
        return self.rows[:, CH[name]]


class BlowUp(RuntimeError):
    """The integration left the finite range; the message says when and which state."""

    def __init__(self, message: str, chunk: Chunk) -> None:
        super().__init__(message)
        self.message = message
        self.chunk = chunk


class Observer(Protocol):
    def start(self, sim: Simulator) -> None: ...
    def chunk(self, chunk: Chunk) -> None: ...
    def end(self, result: Result) -> None: ...


class Simulator:
    """A run in progress: state, time and the speed law, for one System."""

    def __init__(
        self, system: System, state: np.ndarray | None = None, t: float = 0.0, sample_every: int = 100
    ) -> None:
        if sample_every < 1:
            raise ValueError("sample_every must be >= 1")
        self.check_step(system)
        self.system = system
        self.sample_every = int(sample_every)
        self.state = system.initial_state() if state is None else system.convert(state, None)
        self.t0 = t  # time of step 0
        self.steps = 0
        self.par = system.with_speed_law(self.params.v, self.params.decel, t, 0.0)

    @property
    def params(self) -> Params:
        return self.system.params

    @property
    def t(self) -> float:
        return self.t0 + self.steps * self.params.dt

    def speed(self) -> tuple[float, float, float]:
        """(v, dv/dt, sigma) now."""
        return disc_motion(self.t, self.par)

    def set_params(self, params: Params, restart_speed: bool = False) -> None:
        """Take new parameters from the next chunk on (the system is rebuilt; an FD state moves
        onto a new grid when p changes).

        The speed law keeps its anchor (a running brake continues) unless ``restart_speed``:
        then v0 = params.v and a = params.decel from now. Changing dt re-anchors time so the
        clock stays continuous.
        """
        _, _, sigma = self.speed()
        old, old_system = self.par, self.system
        system = old_system.rebuild(params)
        self.check_step(system)  # before anything changes: a refused dt leaves the run as it was
        if params.dt != self.params.dt:
            self.t0, self.steps = self.t, 0
        self.state = system.convert(self.state, old_system)
        self.system = system
        if restart_speed:
            self.par = system.with_speed_law(params.v, params.decel, self.t, sigma)
        else:
            self.par = system.with_speed_law(old[V0], old[DECEL], old[T_REF], old[S_REF])

    def brake(self, decel: float) -> None:
        """Start a deceleration ``decel`` from the current speed, now."""
        v, _, sigma = self.speed()
        self.par = self.system.with_speed_law(v, decel, self.t, sigma)

    def row(self) -> np.ndarray:
        """The trace row of the current state."""
        return self.system.trace_row(self.t, self.state, self.par)

    def field_values(self) -> dict[str, np.ndarray]:
        """The system's declared fields now (FD: W and W' at the nodes)."""
        return self.system.field_values(self.state, self.t)

    def advance(self, n_steps: int) -> Chunk:
        """Run n_steps RK4 steps in one compiled call; raise `BlowUp` on divergence."""
        system, every = self.system, self.sample_every
        n_rows = (self.steps + n_steps) // every - self.steps // every
        out, fields = np.empty((n_rows, N_CH)), np.empty((n_rows, system.n_fields))
        state0, steps0 = self.state.copy(), self.steps
        done, rows, bad = system.chunk(
            self.state, self.t0, self.steps, self.params.dt, n_steps, every, self.par, out, fields, MAX_ABS
        )
        t_fail = self.t + done * self.params.dt
        self.steps += done
        chunk = Chunk(out[:rows], self.params, {k: fields[:rows, sl] for k, sl in system.fields.items()})
        if bad:
            raise BlowUp(self._blowup_message(bad - 1, state0, steps0, t_fail), chunk)
        return chunk

    def _blowup_message(self, index: int, state0: np.ndarray, steps0: int, t_fail: float) -> str:
        name = self.system.state_names[index]
        if self.system.kind == "fd":
            return (
                f"run stopped at t={t_fail:.6g}: state {name} became non-finite or the state exceeded "
                f"{MAX_ABS:g}; the FD disc is unstable here (see docs/fd.md: frame, stencil, dt)"
            )
        why = diagnose_blowup(self.system, self.par, state0, self.t0, steps0, t_fail)
        if self.params.disc in WHY:
            why += f" ({WHY[self.params.disc]})"
        return f"run stopped at t={t_fail:.6g}: state {name} became non-finite or exceeded {MAX_ABS:g}; {why}"

    def stats(self) -> dict[str, object]:
        """The integrator's counts (`run --json`): RK4 takes 4 evaluations a step and locates no event."""
        steps = {"accepted": self.steps, "rejected": 0}
        return {"integrator": "rk4", "rhs_evals": 4 * self.steps, "steps": steps, "events": 0}

    def check_step(self, system: System) -> None:
        """RK4's dt limit on ``system``'s grid (`System.rk4_check`: ParamError in one line)."""
        if system.rk4_check is not None:
            system.rk4_check(system.params)

    def next_chunk(self, left: int, chunk_steps: int) -> int:
        """The steps of `run`'s next chunk: `tail_chunk` (RK4's rows do not depend on the chunks)."""
        return tail_chunk(left, chunk_steps)

    def steps_said(self) -> str:
        return f"{self.steps:,} steps"

    def run(
        self,
        t_end: float,
        observers: tuple[Observer, ...] = (),
        chunk_steps: int = 200_000,
        should_stop: Callable[[], bool] | None = None,
    ) -> Result:
        """Integrate until t_end, handing chunks to observers.

        A blow-up or ``should_stop()`` returning True ends the run early with the status saying
        so (Ctrl-C too); observers always get `end`.
        """
        params = self.params
        for o in observers:
            o.start(self)
        if not 0.0 <= t_end / params.dt <= MAX_STEPS:
            raise ParamError(
                f"t_end={t_end:g}: must be in [0, {MAX_STEPS:g} dt] = [0, {MAX_STEPS * params.dt:g}]"
            )
        total = round(t_end / params.dt)
        status, message = Status.OK, ""
        wall0 = time.perf_counter()
        try:
            while self.steps < total:
                if should_stop is not None and should_stop():
                    status, message = Status.INTERRUPTED, f"interrupted at t={self.t:.6g}"
                    break
                try:
                    chunk = self.advance(self.next_chunk(total - self.steps, chunk_steps))
                except BlowUp as exc:
                    for o in observers:
                        o.chunk(exc.chunk)
                    status, message = Status.BLOWUP, exc.message
                    break
                for o in observers:
                    o.chunk(chunk)
        except KeyboardInterrupt:
            status, message = Status.INTERRUPTED, f"interrupted at t={self.t:.6g}"
        if status is Status.OK:
            message = f"reached t={self.t:g} after {self.steps_said()} ({params.friction} friction law)"
        result = Result(
            params=params,
            trace=np.empty((0, N_CH)),
            status=status,
            message=message,
            steps=self.steps,
            wall_s=time.perf_counter() - wall0,
            final_state=self.state.copy(),
            t_end=self.t,
            stats=self.stats(),
        )
        for o in observers:
            o.end(result)
        return result


def tail_chunk(left: int, chunk_steps: int) -> int:
    """The next chunk's steps: ``chunk_steps``, and the last ``chunk_steps`` in halves (down to a
    sixteenth), so that an observer drawing on its own thread (the recorder) is left with a small
    last piece when the kernel ends, not a whole chunk (~27 ms of drawing per 4000 rows)."""
    if left > chunk_steps:
        return chunk_steps
    if left > 2 * max(chunk_steps // TAIL_PARTS, 1):
        return left // 2
    return left


@dataclass
class Result:
    """What `simulate` returns: the trace (if kept), status and timing."""

    params: Params
    trace: np.ndarray
    status: Status
    message: str
    steps: int
    wall_s: float
    final_state: np.ndarray
    t_end: float
    channels: tuple[str, ...] = field(default=CHANNELS)
    stats: Mapping[str, object] = field(default_factory=dict)  # the integrator's (`Simulator.stats`)

    def __getitem__(self, name: str) -> np.ndarray:
        """A channel's column, by its paper symbol (``x1``, ``P2``, ``W``: `layout.SYMBOLS`) or its
        internal name (``x_u``)."""
        return self.trace[:, channel(name)]

    @property
    def pads(self) -> Pads:
        """Each pad's channels: ``result.pads.upper.x`` is x1, ``result.pads.lower.stick`` stick2."""
        return Pads.of(self.trace)

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    @property
    def steps_per_s(self) -> float:
        return self.steps / self.wall_s if self.wall_s > 0 else float("inf")


class TraceRecorder:
    """Observer that keeps every chunk in memory."""

    def __init__(self) -> None:
        self.parts: list[np.ndarray] = []

    def start(self, sim: Simulator) -> None:
        self.parts = [sim.row()[None, :]]

    def chunk(self, chunk: Chunk) -> None:
        if len(chunk.rows):
            self.parts.append(chunk.rows.copy())

    def end(self, result: Result) -> None:
        result.trace = self.array()

    def array(self) -> np.ndarray:
        return np.concatenate(self.parts) if self.parts else np.empty((0, N_CH))


class AdaptiveSimulator(Simulator):
    """A `Simulator` that integrates with an adaptive pair, the stick law event-driven
    (`integration.adaptive`; the reduced model, or the FD disc under the tanh law): a chunk of n grid
    steps covers n dt and writes RK4's rows and the system's fields."""

    def __init__(self, system: System, stepper: AdaptiveStepper, state: np.ndarray | None = None,
                 t: float = 0.0, sample_every: int = 100) -> None:  # fmt: skip
        super().__init__(system, state=state, t=t, sample_every=sample_every)
        self.stepper = stepper

    def check_step(self, system: System) -> None:
        """None: the pair's steps follow its error test; dt is only the sample grid."""

    def next_chunk(self, left: int, chunk_steps: int) -> int:
        """Whole chunks: a chunk's end is a step's end, so its place moves the step sequence."""
        return min(left, chunk_steps)

    def set_params(self, params: Params, restart_speed: bool = False) -> None:
        super().set_params(params, restart_speed)
        self.stepper.reset_modes()

    def brake(self, decel: float) -> None:
        super().brake(decel)
        self.stepper.reset_modes()

    def advance(self, n_steps: int) -> Chunk:
        every, dt = self.sample_every, self.params.dt
        first, last = self.steps // every + 1, (self.steps + n_steps) // every
        sample_t = self.t0 + (np.arange(first, last + 1) * every) * dt  # RK4's t0 + step * dt, exactly
        t_end = self.t0 + (self.steps + n_steps) * dt
        rows, fields, status, t_reached = self.stepper.run(
            self.state, self.par, self.params.friction, self.t, t_end, sample_t
        )
        chunk = Chunk(rows, self.params, {k: fields[:, sl] for k, sl in self.system.fields.items()})
        if status:
            self.steps = int((t_reached - self.t0) / dt)
            raise BlowUp(self.stepper.failure(status, t_reached, self.system.state_names), chunk)
        self.steps += n_steps
        return chunk

    def stats(self) -> dict[str, object]:
        return self.stepper.stats()

    def steps_said(self) -> str:
        s = self.stepper.stats()
        return f"{s['steps']['accepted']:,} {self.stepper.integrator} steps, {s['events']:,} events"  # type: ignore[index]


def simulate(
    params: Params,
    t_end: float | None = None,
    observers: tuple[Observer, ...] = (),
    sample_every: int = 100,
    chunk_steps: int = 200_000,
    state: np.ndarray | None = None,
    keep_trace: bool = True,
    should_stop: Callable[[], bool] | None = None,
    integrator: str = "rk4",
    rtol: float = RTOL,
    atol: float = ATOL,
) -> Result:
    """Build the system of ``params`` and integrate it from t = 0 to t_end (default params.t_end).

    ``integrator``: "rk4" (fixed step params.dt, the paper's) or an adaptive pair of
    `integration.adaptive` ("dopri5", "dop853") with the error test's ``rtol`` and ``atol``.
    """
    system = build(params)
    sim: Simulator
    if integrator == "rk4":
        sim = Simulator(system, state=state, sample_every=sample_every)
    else:
        stepper = AdaptiveStepper(system, integrator, rtol, atol)
        sim = AdaptiveSimulator(system, stepper, state=state, sample_every=sample_every)
    keep: tuple[Observer, ...] = (TraceRecorder(),) if keep_trace else ()
    t_end = params.t_end if t_end is None else t_end
    return sim.run(t_end, keep + tuple(observers), chunk_steps=chunk_steps, should_stop=should_stop)


__all__ = [
    "AdaptiveSimulator",
    "BlowUp",
    "Chunk",
    "Observer",
    "Result",
    "Simulator",
    "Status",
    "TraceRecorder",
    "simulate",
]
