"""The one simulation entry point: the core owns time and hands chunks to observers.

`Simulator` holds the mutable run (state, time, speed law) for a frozen
`Params`; `advance` runs one compiled chunk of RK4 steps. `simulate` is the loop
that the CLI, the recorder and the tests use; the live scene drives a
`Simulator` from its own thread. Nothing here imports a viewer.

The time step is owned here too: `step_limit` is the largest dt a run allows
(RK4 on the stiffest linear mode, the sticking contact), and `diagnose_blowup`
says why a run diverged (physics, or the step), for the message of `BlowUp`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from stickslip.model.description.params import MAX_STEPS, ParamError, Params
from stickslip.model.integration.rk4 import CH, CHANNELS, N_CH, rk4_chunk, trace_row
from stickslip.model.systems.reduced import (
    DECEL,
    IX,
    IY,
    N_DOF,
    N_STATE,
    S_REF,
    STATE_NAMES,
    T_REF,
    V0,
    disc_motion,
    pack,
)

MAX_ABS = 1e8  # a state beyond this (or non-finite) counts as a numerical blow-up
#: Said of every blow-up of a disc variant whose cause is known from the parameters alone.
WHY = {"literal": "the 'literal' disc (Eq. 9 as printed) has a negative modal stiffness: see docs/model.md"}
#: |lambda| dt inside classical RK4's stability region on both axes (real: 2.785, imaginary: 2 sqrt 2).
RK4_LIMIT = 2.78
#: dt / stick_tau allowed for the stick law. Measured at v = 1 (tests/test_reliability.py): dt =
#: stick_tau / 2 keeps the stick fraction within 7 % of dt = 1e-4; dt = stick_tau loses 35 % of it,
#: though frequency and amplitude agree. (The tanh law is held to RK4_LIMIT on its stuck mode.)
STICK_LIMIT = 0.5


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


@dataclass(frozen=True)
class StepLimit:
    """The largest dt this run allows, and why (`step_limit`)."""

    dt_max: float
    reason: str

    def refusal(self, dt: float) -> str | None:
        """The one-line reason to refuse ``dt``, or None when it is within the limit."""
        if dt <= self.dt_max:
            return None
        return f"dt={dt:g} is above the limit {self.dt_max:.3g} for this run: {self.reason}"


def stuck_rate(params: Params) -> float:
    """|d x''/d x'| of the upper pad while it sticks (v_r = 0, pads at the preload): the contact's stiffness.

    The stick law pulls v_r to 0 at the rate 1/stick_tau; tanh(v_r/eps) has the slope mu P / eps
    there; the sign law as printed (sgn) has none (it chatters instead).
    """
    from stickslip.model.systems.reduced import rhs

    par = pack(params, v0=params.v, decel=0.0)
    s = initial_state(params.with_(init="preload", perturb=0.0))
    j = N_DOF + IX
    h = 0.1 * min(params.v_stick, params.eps)
    ds, aux = np.zeros(N_STATE), np.zeros(13)
    out = []
    for sign in (1.0, -1.0):
        sp = s.copy()
        sp[j] = params.v + sign * h
        rhs(0.0, sp, par, ds, aux)
        out.append(ds[j])
    return abs(out[0] - out[1]) / (2.0 * h)


def step_limit(params: Params, speeds: tuple[float, ...] | None = None) -> StepLimit:
    """The largest stable and accurate dt: RK4 on the stiffest linear mode, and the sticking contact.

    The linear modes are the eigenvalues of the linearisation at each speed (default params.v;
    `stickslip.model.analysis.stability.analyse`): RK4 needs |lambda| dt <= RK4_LIMIT. While a pad sticks, the
    contact adds a fast real mode: the stick law's 1/stick_tau (dt <= STICK_LIMIT stick_tau, an
    accuracy limit) or the tanh law's `stuck_rate` (RK4_LIMIT). The printed sgn law chatters at
    any dt. The FD disc checks its own grid (`stickslip.model.systems.fd`).
    """
    from stickslip.model.analysis.stability import analyse, pad_frequencies_hz

    limits = []
    for v in speeds or (params.v,):
        if v > 0.0:
            lam = float(np.max(np.abs(analyse(params, v).eigenvalues)))
            where = f"the linearisation at v={v:g}"
        else:
            lam = 2.0 * np.pi * max(pad_frequencies_hz(params).values())
            where = "the pads' natural frequencies (v = 0)"
        limits.append(
            StepLimit(
                RK4_LIMIT / lam, f"RK4 needs |lambda| dt <= {RK4_LIMIT}, and {where} has |lambda| = {lam:.4g}"
            )
        )
    if params.friction == "stick":
        limits.append(
            StepLimit(
                STICK_LIMIT * params.stick_tau,
                f"the stick law relaxes v_r at the rate 1/stick_tau = {1.0 / params.stick_tau:.4g}; "
                f"dt <= {STICK_LIMIT} stick_tau keeps the stick phases resolved",
            )
        )
    elif params.friction == "tanh":
        rate = stuck_rate(params)
        limits.append(
            StepLimit(
                RK4_LIMIT / rate,
                f"tanh(v_r/eps) gives the stuck pad a real mode of rate {rate:.4g} (eps = {params.eps:g}); "
                f"RK4 needs rate dt <= {RK4_LIMIT}",
            )
        )
    return min(limits, key=lambda lim: lim.dt_max)


def diagnose_blowup(
    params: Params, par: np.ndarray, state0: np.ndarray, t0: float, steps0: int, t_fail: float
) -> str:
    """Why a run diverged: the physics, RK4's stability limit, or (re-run with dt/2) neither.

    In this order: a real positive eigenvalue of the linearisation at the speed of the failure
    (the disc's static divergence) is physical; |lambda| dt beyond RK4_LIMIT for its stiffest
    mode (or the tanh law's stuck mode) is the step; otherwise the last stretch, from ``state0``
    at step ``steps0`` of the time grid anchored at ``t0``, runs again with dt/2.
    """
    from stickslip.model.analysis.stability import analyse, pad_frequencies_hz

    v, _, _ = disc_motion(t_fail, par)
    dt = params.dt
    ev, vec = np.zeros(0, dtype=complex), np.zeros((N_STATE, 0))
    if v > 0.0:
        try:
            ev, vec = np.linalg.eig(analyse(params, v).jacobian)
        except RuntimeError:  # no relative equilibrium at this speed
            pass
    real = np.nonzero((np.abs(ev.imag) <= 1e-9 * np.abs(ev)) & (ev.real > 0.0))[0]
    if real.size:
        k = real[np.argmax(ev[real].real)]
        name = STATE_NAMES[int(np.argmax(np.abs(vec[:N_DOF, k])))]
        what = "the disc's static divergence" if name == "M" else f"a static divergence, mostly in {name}"
        onset = divergence_speed(params, v)
        above = f"; real eigenvalues appear above v ~ {onset:.3f}" if onset is not None else ""
        return (
            f"the divergence is physical, not numerical: the linearisation at v={v:.4g} has a real "
            f"eigenvalue +{ev[k].real:.4g} ({what}{above}); a smaller dt will not remove it"
        )
    # the stiffest mode: the linearisation's, or (v = 0: no sliding equilibrium) the pads' own
    lam = float(np.max(np.abs(ev))) if ev.size else 2.0 * np.pi * max(pad_frequencies_hz(params).values())
    if params.friction == "tanh":
        lam = max(lam, stuck_rate(params))
    if lam * dt > RK4_LIMIT:
        return (
            f"the step is too large: |lambda| dt = {lam * dt:.3g} is beyond RK4's stability limit "
            f"{RK4_LIMIT} for the stiffest mode at v={v:.4g} (|lambda| = {lam:.4g}); use dt <= "
            f"{RK4_LIMIT / lam:.3g}"
        )
    half = dt / 2.0
    n = 2 * (round((t_fail - (t0 + steps0 * dt)) / dt) + 1)
    state = np.array(state0, dtype=float)
    _, _, bad = rk4_chunk(state, t0, 2 * steps0, half, n, n + 1, par, np.empty((1, N_CH)), MAX_ABS)
    if bad:
        return (
            f"re-running the last stretch with dt={half:.3g} diverges too: the step size is not the cause "
            "(the motion itself grows without bound here)"
        )
    return (
        f"re-running the last stretch with dt={half:.3g} stays finite: the step is too large, "
        f"use dt <= {half:.3g}"
    )


def divergence_speed(params: Params, v_hi: float, tol: float = 1e-3) -> float | None:
    """The lowest speed below v_hi from which the linearisation has a real positive eigenvalue (bisection)."""
    from stickslip.model.analysis.stability import analyse

    def diverges(v: float) -> bool:
        try:
            ev = analyse(params, v).eigenvalues
        except RuntimeError:
            return False
        return bool(np.any((np.abs(ev.imag) <= 1e-9 * np.abs(ev)) & (ev.real > 0.0)))

    lo, hi = 0.0, v_hi
    for v in np.linspace(v_hi, 0.0, 21)[1:-1]:  # the highest speed below v_hi that does not diverge
        if not diverges(float(v)):
            lo = float(v)
            break
        hi = float(v)
    else:
        return None
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if diverges(mid) else (mid, hi)
    return hi


class Observer(Protocol):
    def start(self, sim: Simulator) -> None: ...
    def chunk(self, chunk: Chunk) -> None: ...
    def end(self, result: Result) -> None: ...


def initial_state(params: Params) -> np.ndarray:
    """The selected initial state (``init``): pressed by the preload, or the equilibrium."""
    s = np.zeros(N_STATE)
    if params.init == "equilibrium" and params.v > 0.0:
        from stickslip.model.analysis.stability import equilibrium_state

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
        state0, steps0 = self.state.copy(), self.steps
        done, rows, bad = rk4_chunk(
            self.state, self.t0, self.steps, self.params.dt, n_steps, every, self.par, out, MAX_ABS
        )
        t_fail = self.t + done * self.params.dt
        self.steps += done
        chunk = Chunk(out[:rows], self.params)
        if bad:
            name = STATE_NAMES[bad - 1]
            why = diagnose_blowup(self.params, self.par, state0, self.t0, steps0, t_fail)
            if self.params.disc in WHY:
                why += f" ({WHY[self.params.disc]})"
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
        from stickslip.model.systems.fd import FDSimulator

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
    if not 0.0 <= t_end / params.dt <= MAX_STEPS:
        raise ParamError(
            f"t_end={t_end:g}: must be in [0, {MAX_STEPS:g} dt] = [0, {MAX_STEPS * params.dt:g}]"
        )
    total = round(t_end / params.dt)
    status, message = "ok", ""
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
    if status == "ok":
        message = f"reached t={sim.t:g} after {sim.steps:,} steps ({params.friction} friction law)"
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
