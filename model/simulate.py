"""The one simulation entry point: the core owns time and hands chunks to observers.

`Simulator` holds the mutable run (state, time, speed law) for a frozen
`Params`; `advance` runs one compiled chunk of RK4 steps. `simulate` is the loop
that the CLI, the recorder and the tests use; the live scene drives a
`Simulator` from its own thread. Nothing here imports a viewer.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from model.integrate import CH, CHANNELS, N_CH, rk4_chunk, trace_row
from model.params import Params
from model.reduced import (
    DECEL,
    IX,
    IY,
    N_STATE,
    S_REF,
    STATE_NAMES,
    T_REF,
    V0,
    disc_motion,
    pack,
)

MAX_ABS = 1e8  # a state beyond this (or non-finite) counts as a numerical blow-up
WHY = {
    "M": "the disc mode M diverged (negative modal stiffness: see docs/model.md, 'literal' disc)",
}


class BlowUp(RuntimeError):
    """The integration left the finite range; the message says when and which state."""

    def __init__(self, message: str, chunk: Chunk) -> None:
        super().__init__(message)
        self.message = message
        self.chunk = chunk


@dataclass
class Chunk:
    """Decimated trace rows produced by one `Simulator.advance` call."""

    rows: np.ndarray  # (n, N_CH), columns named by CHANNELS
    params: Params

    def __getitem__(self, name: str) -> np.ndarray:
        return self.rows[:, CH[name]]


class Observer(Protocol):
    def start(self, sim: Simulator) -> None: ...
    def chunk(self, chunk: Chunk) -> None: ...
    def end(self, result: Result) -> None: ...


def initial_state(params: Params) -> np.ndarray:
    """The selected initial state (``init``): pressed by the preload, or the equilibrium."""
    s = np.zeros(N_STATE)
    if params.init == "equilibrium" and params.v > 0.0:
        from model.stability import equilibrium_state

        s = equilibrium_state(params, params.v)
    else:  # pads at rest, x = 0, y at its static value under the preload (Eq. 4b, 4e)
        y_static = params.k_y * params.delta / (params.k_y + params.k_en)
        s[IY], s[IY + 1] = -y_static, y_static
    s[IX] += params.perturb
    s[IX + 1] += params.perturb
    return s


class Simulator:
    """A run in progress: state, time and the speed law, for one parameter set."""

    def __init__(
        self, params: Params, state: np.ndarray | None = None, t: float = 0.0, sample_every: int = 100
    ) -> None:
        if sample_every < 1:
            raise ValueError("sample_every must be >= 1")
        self.params = params
        self.sample_every = int(sample_every)
        self.state = initial_state(params) if state is None else np.array(state, dtype=float)
        self.t0 = t  # time of step 0
        self.steps = 0
        self.par = pack(params, t_ref=t)

    @property
    def t(self) -> float:
        return self.t0 + self.steps * self.params.dt

    def speed(self) -> tuple[float, float, float]:
        """(v, dv/dt, sigma) now."""
        return disc_motion(self.t, self.par)

    def set_params(self, params: Params, restart_speed: bool = False) -> None:
        """Take new parameters from the next chunk on.

        The speed law keeps its anchor (a running brake continues) unless
        ``restart_speed``: then v0 = params.v and a = params.decel from now.
        Changing dt re-anchors time so the clock stays continuous.
        """
        _, _, sigma = self.speed()
        old = self.par
        if params.dt != self.params.dt:
            self.t0, self.steps = self.t, 0
        self.params = params
        if restart_speed:
            self.par = pack(params, v0=params.v, decel=params.decel, t_ref=self.t, sigma_ref=sigma)
        else:
            self.par = pack(params, v0=old[V0], decel=old[DECEL], t_ref=old[T_REF], sigma_ref=old[S_REF])

    def brake(self, decel: float) -> None:
        """Start a deceleration ``decel`` from the current speed, now."""
        v, _, sigma = self.speed()
        self.par = pack(self.params, v0=v, decel=decel, t_ref=self.t, sigma_ref=sigma)

    def row(self) -> np.ndarray:
        return trace_row(self.t, self.state, self.par)

    def advance(self, n_steps: int) -> Chunk:
        """Run n_steps RK4 steps in one compiled call; raise `BlowUp` on divergence."""
        every = self.sample_every
        n_rows = (self.steps + n_steps) // every - self.steps // every
        out = np.empty((n_rows, N_CH))
        done, rows, bad = rk4_chunk(
            self.state, self.t0, self.steps, self.params.dt, n_steps, every, self.par, out, MAX_ABS
        )
        t_fail = self.t + done * self.params.dt
        self.steps += done
        chunk = Chunk(out[:rows], self.params)
        if bad:
            name = STATE_NAMES[bad - 1]
            why = WHY.get(name, "the integration is unstable (try a smaller dt)")
            raise BlowUp(
                f"run stopped at t={t_fail:.6g}: state {name} became non-finite or exceeded "
                f"{MAX_ABS:g}; {why}",
                chunk,
            )
        return chunk


def make_simulator(
    params: Params, state: np.ndarray | None = None, t: float = 0.0, sample_every: int = 100
) -> Simulator:
    """The simulator for ``params.model``: the reduced model or the finite-difference disc."""
    if params.model == "fd":
        from model.fd import FDSimulator

        return FDSimulator(
            params,
            state=state,
            t=t,
            sample_every=sample_every,
            frame=params.fd_frame,
            stencil=params.fd_stencil,
            contact=params.fd_contact,
        )
    return Simulator(params, state=state, t=t, sample_every=sample_every)


@dataclass
class Result:
    """What `simulate` returns: the trace (if kept), status and timing."""

    params: Params
    trace: np.ndarray
    status: str  # "ok", "blowup", "interrupted"
    message: str
    steps: int
    wall_s: float
    final_state: np.ndarray
    t_end: float
    channels: tuple[str, ...] = field(default=CHANNELS)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.trace[:, CH[name]]

    @property
    def ok(self) -> bool:
        return self.status == "ok"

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
        pass

    def array(self) -> np.ndarray:
        return np.concatenate(self.parts) if self.parts else np.empty((0, N_CH))


def simulate(
    params: Params,
    t_end: float | None = None,
    observers: tuple[Observer, ...] = (),
    sample_every: int = 100,
    chunk_steps: int = 200_000,
    state: np.ndarray | None = None,
    keep_trace: bool = True,
    should_stop=None,
) -> Result:
    """Integrate from t = 0 to t_end (default params.t_end), handing chunks to observers.

    A blow-up or ``should_stop()`` returning True ends the run early with the
    status saying so; observers always get `end`.
    """
    t_end = params.t_end if t_end is None else t_end
    sim = make_simulator(params, state=state, sample_every=sample_every)
    recorder = TraceRecorder()
    obs: tuple[Observer, ...] = ((recorder,) if keep_trace else ()) + tuple(observers)
    for o in obs:
        o.start(sim)
    total = round(t_end / params.dt)
    status, message = "ok", f"reached t={t_end:g} ({params.friction} friction law)"
    wall0 = time.perf_counter()
    try:
        while sim.steps < total:
            if should_stop is not None and should_stop():
                status, message = "interrupted", f"interrupted at t={sim.t:.6g}"
                break
            n = min(chunk_steps, total - sim.steps)
            try:
                chunk = sim.advance(n)
            except BlowUp as exc:
                for o in obs:
                    o.chunk(exc.chunk)
                status, message = "blowup", exc.message
                break
            for o in obs:
                o.chunk(chunk)
    except KeyboardInterrupt:
        status, message = "interrupted", f"interrupted at t={sim.t:.6g}"
    wall = time.perf_counter() - wall0
    result = Result(
        params=params,
        trace=recorder.array() if keep_trace else np.empty((0, N_CH)),
        status=status,
        message=message,
        steps=sim.steps,
        wall_s=wall,
        final_state=sim.state.copy(),
        t_end=sim.t,
    )
    for o in obs:
        o.end(result)
    return result
