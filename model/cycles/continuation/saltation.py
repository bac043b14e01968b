"""Saltation-corrected monodromy of a cycle of the stick law (issue 14: non-smooth events handled honestly).

The stick law's field is discontinuous where a pad enters or leaves the band |v_r| < v_stick
(`friction.sign_value`: inside, s = s_req clipped to [-1, 1]; outside, s = sgn(v_r)), and has a kink
(continuous, its derivative not) where |s_req| reaches 1 inside the band. Fixed-step RK4 steps
across both without locating them, so the central difference of the stepped period map is not the
flow's monodromy (its trivial multiplier is 1.0255, docs/continuation.md). Here the period is cut
into segments at the located events (Leine & Nijmeijer, *Dynamics and Bifurcations of Non-smooth
Mechanical Systems*, Ch. 3; the hybrid segments of Dankowicz & Schilder, *Recipes for
Continuation*, Ch. 11-12):

* each pad is in one frozen mode per segment, whose field is smooth across the segment's ends:
  SLIP (s = sgn v_r: the law set to sgn, equal to the stick law outside the band), STUCK (s = s_req
  unclipped: the band everywhere, v_stick = 1e300, with the terms carrying s scaled by K = 1e6, so
  that s_req / K never reaches the clip and (K b_x)(s_req / K) = b_x s_req), or CLIP_UP / CLIP_DOWN
  (s = +1 / -1 fixed, whatever the sign of v_r, which is ~1e-10 when the clip starts). Perturbed
  states then run over exactly [t_a, t_b] in one smooth flow. Segments with both pads SLIP or
  both STUCK run as ensemble lanes (all 29 perturbed states in one `run_lanes` call); the others
  (the pads' events lie ~1e-5 apart: `symmetry`'s leak; and the clipped ~20 steps before the pads
  leave the band) run a numpy RK4 on the field composed per pad (`Modes.field`);
* an event of pad i at state x_e with the indicator h = |v - x_i'| - v_stick has the saltation
  matrix S = I + (f+ - f-) n^T / (n^T f-), n = dh/dx (Leine & Nijmeijer, Ch. 3; only x_i' enters),
  f-, f+ the fields of the modes before and after at x_e;
* the clip at |s_req| = 1 keeps the field continuous: S = I there (the jump is recorded and tested
  to be ~0); it is located all the same, since an RK4 step of the lanes across the kink makes the
  stepped map's derivative wrong by O(dt) (3e-3 here); so is the exit, where CLIP_UP and SLIP agree;
* the monodromy is Phi_last S_k Phi_k ... S_1 Phi_1.

`monodromy` returns it with the events; `located_map` is the event-located flow map itself (each
state its own event times), whose central difference is the cross-check of the tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from stickslip.model.cycles.continuation.period_map import PeriodMap
from stickslip.model.description.friction import SGN, STICK, TANH
from stickslip.model.ensemble.lanes import run_lanes
from stickslip.model.systems import reduced
from stickslip.model.systems.layout import AUX_NAMES, CH, IM, IX, IY, N_DOF, N_STATE
from stickslip.model.systems.reduced import D_F, DECEL, EPS, INV_TAU, LAW, V_STICK, X_T, X_TF, Y_T, Y_TF

HUGE = 1e300  # v_stick of the band mode (the band always active), eps of the s = 0 field (a_x alone)
FD_REL = 1e-6  # the central-difference step of each entry, times its scale (`cycles.SETTINGS.fd_rel`)
ROOT_TOL = 1e-14  # event times are located to this (absolute, in time units)
BRACKET = 3.0  # the search for an event spans the trace's estimate +- this many steps
_XD = N_DOF + IX  # x_u' (x_l' at _XD + 1)
_N_Q = len(AUX_NAMES)
_F, _S = AUX_NAMES.index("F"), AUX_NAMES.index("s")
Mode = tuple[int, int]  # per pad: SLIP, STUCK, CLIP_UP or CLIP_DOWN
SLIP, STUCK, CLIP_UP, CLIP_DOWN = 0, 1, 2, 3
LANE_MODES = (SLIP, STUCK)  # the modes with a packed-parameter form (the clipped ones: numpy RK4)
STUCK_SCALE = 1e6  # K: the stuck mode multiplies the terms carrying s by K, so s_req / K never clips
_SIGN_TERMS = [X_T, X_TF, Y_T, Y_TF, D_F]  # the coefficients of s in Eqs. (4a, b) and (9)


@dataclass(frozen=True)
class Event:
    """A located event: time from the section, pad (0 upper, 1 lower), kind ("enter", "exit": the band's
    edge; "clip": |s_req| = 1 inside it) and the size of the field's jump there (max norm of f+ - f-)."""

    time: float
    pad: int
    kind: str
    jump: float


@dataclass(frozen=True)
class Saltated:
    """The monodromy of the event-located flow (14 x 14), its events, the segment count, and the
    closure phi_T(x) - x of that flow (the cycle closes the stepped map; the two differ by the RK4
    error of the unlocated steps)."""

    monodromy: np.ndarray
    events: tuple[Event, ...]
    segments: int
    closure: np.ndarray


class Modes:
    """The frozen modes' packed parameters and fields at speed v (module docstring). A pad's mode is
    SLIP (s = sgn v_r), STUCK (s = s_req unclipped) or CLIP_UP / CLIP_DOWN (s = +1 / -1 fixed)."""

    def __init__(self, pmap: PeriodMap, v: float) -> None:
        self.pmap = pmap
        self.v = v
        self.real = pmap.par(v)
        if self.real[DECEL] != 0.0:
            raise ValueError("the saltation needs the constant-speed (autonomous) period map: decel = 0")
        self.stick = self.real[LAW] == STICK
        self.v_stick = float(self.real[V_STICK])
        self.slip = self.real.copy()
        self.slip[LAW] = SGN
        self.stuck = self.real.copy()  # the band everywhere, s_req / K never clipped: (K b_x)(s_req / K)
        self.stuck[V_STICK] = HUGE
        self.stuck[_SIGN_TERMS] *= STUCK_SCALE
        self.free = self.real.copy()  # s = tanh(v_r / 1e300) = 0: the field without friction's sign
        self.free[LAW], self.free[EPS] = TANH, HUGE

    def lanes(self, mode: Mode) -> np.ndarray | None:
        """The packed parameters of a mode the lanes can run (both pads SLIP or both STUCK; any for a
        law without band: the real law), else None."""
        if not self.stick:
            return self.real
        if mode[0] != mode[1] or mode[0] not in LANE_MODES:
            return None
        return self.slip if mode[0] == SLIP else self.stuck

    def field(self, x: np.ndarray, mode: Mode) -> np.ndarray:
        """The field with each pad in its mode, affine in each pad's s (Eqs. 4a, b, 9): the field with
        s = 0 plus, per pad, s times its b_x-part (the sgn law's field less that) in x'' and y'', and
        Eq. (9)'s friction term D_F M wave F s (wave = 1: sigma = 0)."""
        if not self.stick:
            return reduced.field(0.0, x, self.real)[0]
        f, aux = reduced.field(0.0, x, self.free)
        f_slip = reduced.field(0.0, x, self.slip)[0]
        for i, code in enumerate(mode):
            sgn = math.copysign(1.0, self.v - x[_XD + i])
            s = (
                self._s_req(x, i, f, f_slip)
                if code == STUCK
                else {SLIP: sgn, CLIP_UP: 1.0, CLIP_DOWN: -1.0}[code]
            )
            for off in (IX, IY):  # x'' and y'' of pad i
                r = N_DOF + off + i
                f[r] += s * sgn * (f_slip[r] - f[r])
            f[N_DOF + IM] += self.real[D_F] * aux[_N_Q * i + _F] * s * x[IM]
        return f

    def _s_req(self, x: np.ndarray, pad: int, f_free: np.ndarray, f_slip: np.ndarray) -> float:
        a_x = f_free[_XD + pad]
        v_r = self.v - x[_XD + pad]
        b_x = (f_slip[_XD + pad] - a_x) * math.copysign(1.0, v_r)
        return (v_r * self.real[INV_TAU] - a_x) / b_x

    def s_req(self, x: np.ndarray, pad: int) -> float:
        """The stick law's s_req = (v_r / tau - a_x) / b_x of one pad (dv/dt = 0), from the fields
        with s = 0 (a_x) and s = sgn(v_r) (a_x + b_x sgn v_r)."""
        return self._s_req(x, pad, reduced.field(0.0, x, self.free)[0], reduced.field(0.0, x, self.slip)[0])

    def advance(self, states: np.ndarray, mode: Mode, tau: float, n: int) -> np.ndarray:
        """The states (m, 14) after tau in the frozen mode: n RK4 steps of tau / n, ensemble lanes for
        a uniform mode, a numpy RK4 on `field` for a mixed one."""
        states = np.atleast_2d(states)
        if tau <= 0.0:
            return states.copy()
        dt = tau / n
        par = self.lanes(mode)
        if par is not None:
            pars = np.repeat(par[None], len(states), axis=0)
            return run_lanes(states, pars, dt, 0, n, narrow=False, threads=1).final_state
        out = states.copy()
        for k, x in enumerate(out):
            for _ in range(n):
                k1 = self.field(x, mode)
                k2 = self.field(x + 0.5 * dt * k1, mode)
                k3 = self.field(x + 0.5 * dt * k2, mode)
                k4 = self.field(x + dt * k3, mode)
                x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            out[k] = x
        return out

    def indicator(self, x: np.ndarray, pad: int, kind: str) -> float:
        """h of the event: |v_r| - v_stick at the band's edge, |s_req| - 1 at the clip."""
        if kind == "clip":
            return abs(self.s_req(x, pad)) - 1.0
        return abs(self.v - x[_XD + pad]) - self.v_stick

    def clipped(self, x: np.ndarray, pad: int) -> int:
        """The mode of a pad whose s is clipped to sgn(s_req)."""
        return CLIP_UP if self.s_req(x, pad) > 0.0 else CLIP_DOWN

    def code(self, x: np.ndarray, pad: int, inside: bool = False) -> int:
        """The mode the stick law puts a pad in at x (``inside``: take it as inside the band)."""
        if not self.stick or not (inside or abs(self.v - x[_XD + pad]) < self.v_stick):
            return SLIP
        return STUCK if abs(self.s_req(x, pad)) <= 1.0 else self.clipped(x, pad)

    def mode(self, x: np.ndarray) -> Mode:
        return self.code(x, 0), self.code(x, 1)


def predicted_events(
    pmap: PeriodMap, modes: Modes, x: np.ndarray, period: float
) -> list[tuple[float, int, str]]:
    """The events of one period of the stepped stick law from x (`PeriodMap.trace`, a row per step),
    as (estimated time, pad, kind), in time order: an edge where |v_r| - v_stick changes sign
    (linear interpolation), a clip where the stick flag changes inside the band."""
    if not modes.stick:
        return []
    tr = pmap.trace(x, period, modes.v, pmap.steps(period))
    t = tr[:, CH["t"]]
    out = []
    for pad, suffix in enumerate(("u", "l")):
        g = np.abs(tr[:, CH[f"vr_{suffix}"]]) - modes.v_stick
        stuck = tr[:, CH[f"stick_{suffix}"]]
        for j in range(len(t) - 1):
            if (g[j] < 0.0) != (g[j + 1] < 0.0):
                te = t[j] + (t[j + 1] - t[j]) * g[j] / (g[j] - g[j + 1])
                out.append((float(te), pad, "enter" if g[j + 1] < 0.0 else "exit"))
            elif g[j] < 0.0 and g[j + 1] < 0.0 and stuck[j] != stuck[j + 1]:
                out.append((float(0.5 * (t[j] + t[j + 1])), pad, "clip"))
    return sorted(out)


def saltation_matrix(f_minus: np.ndarray, f_plus: np.ndarray, pad: int, v_r: float) -> np.ndarray:
    """S = I + (f+ - f-) n^T / (n^T f-), n = grad of h = |v - x_pad'| - v_stick (Leine & Nijmeijer,
    Ch. 3): n has the one entry -sgn(v_r) at x_pad'."""
    n = np.zeros(N_STATE)
    n[_XD + pad] = -math.copysign(1.0, v_r)
    return np.eye(N_STATE) + np.outer(f_plus - f_minus, n) / float(n @ f_minus)


def _locate(modes: Modes, state: np.ndarray, mode: Mode, t: float, period: float,
            event: tuple[float, int, str]) -> tuple[float, int]:  # fmt: skip
    """(tau, n): the time from t to the event in the frozen mode (brentq on its indicator, n RK4
    steps of tau / n, n fixed over the search so that the map is smooth in tau)."""
    t_guess, pad, kind = event
    dt_max = modes.pmap.dt_max
    lo = max(0.0, t_guess - t - BRACKET * dt_max)
    hi = min(period - t, t_guess - t + BRACKET * dt_max)
    n = max(1, math.ceil(hi / dt_max))

    def h(tau: float) -> float:
        return modes.indicator(modes.advance(state, mode, tau, n)[0], pad, kind)

    h_lo, h_hi = h(lo), h(hi)
    if h_lo * h_hi > 0.0:
        raise RuntimeError(
            f"the {kind} event of pad {pad} near t = {t_guess:.6g} is not bracketed in the located flow"
            f" (h = {h_lo:.3g}, {h_hi:.3g}): the orbit is not a stick-slip cycle of this law"
        )
    return float(optimize.brentq(h, lo, hi, xtol=ROOT_TOL, rtol=4 * np.finfo(float).eps)), n


Predicted = list[tuple[float, int, str]]


def _run(modes: Modes, x: np.ndarray, period: float, predicted: Predicted, eps: np.ndarray | None,
         saltation: bool = True) -> tuple[np.ndarray, np.ndarray, list[Event], int]:  # fmt: skip
    """One period of the event-located flow from x: (end state, monodromy or I, events, segments).
    With ``eps`` each segment's transition matrix comes from central differences of step eps."""
    dt_max = modes.pmap.dt_max
    mode = modes.mode(np.asarray(x, dtype=float))
    t, state, mono = 0.0, np.array(x, dtype=float), np.eye(N_STATE)
    events: list[Event] = []

    def segment(tau: float, n: int) -> np.ndarray:
        nonlocal state, mono
        if eps is None:
            state = modes.advance(state, mode, tau, n)[0]
            return state
        lanes = np.vstack([state, state + np.diag(eps), state - np.diag(eps)])
        ends = modes.advance(lanes, mode, tau, n)
        phi = (ends[1 : 1 + N_STATE] - ends[1 + N_STATE :]).T / (2.0 * eps)
        mono = phi @ mono
        state = ends[0]
        return state

    pending = list(predicted)
    while pending:  # the next event: the earliest located of those the trace puts within the bracket
        near = [e for e in pending if e[0] <= pending[0][0] + BRACKET * dt_max]
        found = [(_locate(modes, state, mode, t, period, e), e) for e in near]
        (tau, n), (t_guess, pad, kind) = min(found, key=lambda c: c[0][0])
        pending.remove((t_guess, pad, kind))
        segment(tau, n)
        t += tau
        if kind == "exit":  # (from CLIP_UP to SLIP at v_r > 0 the field is the same: no jump)
            code = SLIP
        elif kind == "clip":
            code = modes.clipped(state, pad) if mode[pad] == STUCK else STUCK
        else:
            code = modes.code(state, pad, inside=True)
        after = (code, mode[1]) if pad == 0 else (mode[0], code)
        f_minus, f_plus = modes.field(state, mode), modes.field(state, after)
        if saltation:
            mono = saltation_matrix(f_minus, f_plus, pad, modes.v - state[_XD + pad]) @ mono
        events.append(Event(t, pad, kind, float(np.max(np.abs(f_plus - f_minus)))))
        mode = after
    tau = period - t
    segment(tau, max(1, math.ceil(tau / dt_max)))
    return state, mono, events, len(predicted) + 1


def monodromy(pmap: PeriodMap, x: np.ndarray, period: float, v: float, scale: np.ndarray,
              saltation: bool = True) -> Saltated:  # fmt: skip
    """The monodromy of the cycle through the full state x (period T, speed v) of ``pmap``'s law, by
    segments between the located events, with the saltation matrices (module docstring); ``scale``
    the 14 entries' scales (central-difference steps FD_REL of them). ``saltation`` False leaves the
    S out (to show what they do). Without band events (tanh, a slipping cycle) this is the central
    difference of the period map itself."""
    modes = Modes(pmap, v)
    predicted = predicted_events(pmap, modes, x, period)
    end, mono, events, segments = _run(modes, x, period, predicted, FD_REL * np.asarray(scale), saltation)
    return Saltated(mono, tuple(events), segments, end - x)


def located_map(pmap: PeriodMap, xs: np.ndarray, period: float, v: float, x_ref: np.ndarray) -> np.ndarray:
    """phi_T of each state (rows of xs) by the event-located flow, each with its own event times
    (the events as predicted from the trace through x_ref)."""
    modes = Modes(pmap, v)
    predicted = predicted_events(pmap, modes, x_ref, period)
    return np.array([_run(modes, x, period, predicted, None)[0] for x in np.atleast_2d(xs)])


__all__ = ["Event", "Modes", "Saltated", "located_map", "monodromy", "predicted_events", "saltation_matrix"]
