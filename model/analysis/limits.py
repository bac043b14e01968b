"""The time step a run allows, and why a run diverged.

`step_limit` is the largest dt a run allows (RK4 on the stiffest linear mode, the sticking
contact); `diagnose_blowup` says why a run diverged (the physics, or the step), for the message
of `integration.simulate.BlowUp`. Both work on the reduced model's linearisation
(`analysis.stability`); the FD disc checks its own grid (`systems.fd.check_step`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from stickslip.model.analysis.stability import analyse, pad_frequencies_hz
from stickslip.model.description.params import Params
from stickslip.model.systems.layout import IX, N_AUX, N_CH, N_DOF, N_STATE, STATE_NAMES
from stickslip.model.systems.reduced import disc_motion, pack, rhs
from stickslip.model.systems.states import initial_state

if TYPE_CHECKING:
    from stickslip.model.systems.system import System

#: A state beyond this (or non-finite) counts as a numerical blow-up (every system, the ensemble too).
MAX_ABS = 1e8
#: |lambda| dt inside classical RK4's stability region on both axes (real: 2.785, imaginary: 2 sqrt 2).
RK4_LIMIT = 2.78
#: dt / stick_tau allowed for the stick law. Measured at v = 1 (tests/test_reliability.py), material
#: frame: dt = stick_tau / 4 keeps the stick fraction within 1 % of dt = 1e-4 (0.1035 vs 0.104);
#: dt = stick_tau / 2 loses 27 % of it (0.076), though frequency and amplitude agree to 1e-5.
#: (The tanh law is held to RK4_LIMIT on its stuck mode.)
STICK_LIMIT = 0.25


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

    par = pack(params, v0=params.v, decel=0.0)
    s = initial_state(params.with_(init="preload", perturb=0.0))
    j = N_DOF + IX
    h = 0.1 * min(params.v_stick, params.eps)
    ds, aux = np.zeros(N_STATE), np.zeros(N_AUX)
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
    system: System, par: np.ndarray, state0: np.ndarray, t0: float, steps0: int, t_fail: float
) -> str:
    """Why a run diverged: the physics, RK4's stability limit, or (re-run with dt/2) neither.

    In this order: a real positive eigenvalue of the linearisation at the speed of the failure
    (the disc's static divergence) is physical; |lambda| dt beyond RK4_LIMIT for its stiffest
    mode (or the tanh law's stuck mode) is the step; otherwise the last stretch, from ``state0``
    at step ``steps0`` of the time grid anchored at ``t0``, runs again with dt/2.
    """

    params = system.params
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
    out, fields = np.empty((1, N_CH)), np.empty((1, system.n_fields))
    _, _, bad = system.chunk(state, t0, 2 * steps0, half, n, n + 1, par, out, fields, MAX_ABS)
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


__all__ = [
    "MAX_ABS",
    "RK4_LIMIT",
    "STICK_LIMIT",
    "StepLimit",
    "diagnose_blowup",
    "divergence_speed",
    "step_limit",
]
