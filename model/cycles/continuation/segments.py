"""The stick law's monodromy on the event-driven flow: segments between its located switches, with
saltation matrices (issue 23, item 4; Leine & Nijmeijer, Ch. 3; the segments of Dankowicz &
Schilder, Ch. 11-12).

The central differences of the event-driven map (`period_map.EventPeriodMap`, "located") are its
derivative only while every perturbed lane meets the same sequence of switches as the orbit. Near
the stick law's corner (the fold, where the stuck phase is born with zero length: two switches of
|s_req| = 1 merge) a perturbation of the difference step changes that sequence, the differences
straddle the corner's kink: the fold's multiplier came out up to 4e-4 off there. Here instead:

* the orbit's switches are the event-driven kernel's own (`switches`): the times where its count of
  located region changes steps (bisection on the end time to `EVENT_TOL`), with each pad's region
  (`modes.region`: mode, band, contact) before and after;
* each segment between two switches runs in its frozen modes (`modes.FROZEN`: per pad s = s_req
  unclipped, +1 or -1), by `frozen_flow`, fixed DOP853 steps of at most `H_SEG`: a smooth flow with
  the same step sequence in every lane, so the central differences (steps `FD_REL` and half of it of
  each entry's scale, Richardson-combined) are its transition matrix Phi_k, free of switches and of
  step-control noise; each lane runs as its move d about the segment's start c (`about_rhs`, c in
  the segment's pack, `segment_pack`), so its rounding is that of d, not of y's static deflection;
* at a switch where the field jumps (a pad's band edge crossed into or out of STUCK) the saltation
  matrix S = I + (f+ - f-) n^T / (n^T f-), n = grad(|v - x_i'| - v_stick), is applied
  (`saltation.saltation_matrix`); where the field is continuous (the clip |s_req| = 1, a band edge
  crossed slipping on, contact) S = I;
* the monodromy is Phi_last S_k Phi_k ... S_1 Phi_1 (the derivative of phi_T at fixed T).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stickslip.model.cycles.continuation.period_map import EventPeriodMap
from stickslip.model.cycles.continuation.saltation import saltation_matrix
from stickslip.model.description.friction import STICK
from stickslip.model.integration.adaptive import frozen_rhs
from stickslip.model.integration.modes import code_mode, frozen_derivs, frozen_kinematics, frozen_pack
from stickslip.model.jit import kernel, leaf
from stickslip.model.schemes.embedded import PAIRS, Embedded, make_adaptive
from stickslip.model.systems.layout import IX, N_DOF, N_STATE
from stickslip.model.systems.reduced import N_PAR

#: The longest step of the frozen segments' fixed-step DOP853 (half or a quarter of it moves no
#: multiplier by more than 3.6e-7 along the stick law's branches: docs/continuation.md).
H_SEG = 1e-3
#: The central-difference step of each entry, times its scale: Richardson's combination of the
#: differences of steps FD_REL and FD_REL / 2, (4 D(h/2) - D(h)) / 3, whose truncation error is
#: ~FD_REL^4 (the plain one's, ~FD_REL^2, moved a multiplier by 5e-5 from 1e-4 to 3e-4). Twice it
#: is too wide next to the grazing (4e-4 moves a multiplier by 1.8e-5 at v = 2.1085). Rounding
#: bounds it from below; the lanes run about their start (`about_rhs`), so y's static deflection
#: (1.6e5 of its scale) no longer carries it: half the step moves no multiplier by more than 5.1e-7
#: (2.2e-6 median and 4.7e-6 at worst with the lanes summed into y itself).
FD_REL = 2e-4
#: The switches' times are bisected to this (the kernel itself locates them to `adaptive.ROOT_TOL`).
EVENT_TOL = 4e-13
#: A field jump below this share of |f| counts as continuous (the clip's is ~5e-13): S = I.
JUMP_TOL = 1e-9
_XD = N_DOF + IX  # x_u' (x_l' at _XD + 1)


#: Where a segment's start c sits in the frozen pack of `frozen_flow`: after the reduced model's
#: packed coefficients, before the two modes (`segment_pack`).
C0 = N_PAR


@leaf
def about_rhs(t, y, par, K, i):  # type: ignore[no-untyped-def]
    """`frozen_rhs` at the state y + c, c the segment's start in the pack (`C0`): a lane is its move
    y about c, so its own motion is summed in y, not into y's static deflection."""
    s = (
        y[0] + par[C0], y[1] + par[C0 + 1], y[2] + par[C0 + 2], y[3] + par[C0 + 3], y[4] + par[C0 + 4],
        y[5] + par[C0 + 5], y[6] + par[C0 + 6], y[7] + par[C0 + 7], y[8] + par[C0 + 8], y[9] + par[C0 + 9],
        y[10] + par[C0 + 10], y[11] + par[C0 + 11], y[12] + par[C0 + 12], y[13] + par[C0 + 13],
    )  # fmt: skip
    ds = frozen_derivs(s, par, frozen_kinematics(t, par))[0]
    for j in range(N_STATE):
        K[i, j] = ds[j]


def segment_pack(par: np.ndarray, law: int, c: np.ndarray, codes: tuple[int, int]) -> np.ndarray:
    """The frozen pack of `frozen_flow`: the reduced model's packed coefficients ``par``, the
    segment's start ``c``, then each pad's mode of the region ``codes`` (the pack's last two)."""
    return _pack_modes(frozen_pack(np.concatenate([par, c]), law), codes)


def make_frozen_flow(pair: Embedded, key: str):  # type: ignore[no-untyped-def]
    """The cached kernel ``flow(states, par, t0, h, n)``: each row of ``states`` (in place), a move
    about the segment's start c of ``par`` (`segment_pack`), after n fixed steps h of ``pair`` on
    Eqs. (4a-f), (9) with the pads' modes frozen (`modes.FROZEN`, the pack's last two entries)."""
    stages = make_adaptive(pair, about_rhs)[0]
    n_s, n_ext = pair.n_stages, pair.n_ext

    @kernel(key, nogil=True)
    def flow(states, par, t0, h, n):  # type: ignore[no-untyped-def]
        d = states.shape[1]
        K = np.zeros((n_ext, d))
        y, y_new, y_s = np.empty(d), np.empty(d), np.empty(d)
        for k in range(states.shape[0]):
            y[:] = states[k]
            t = t0
            stages(t, y, 0.0, par, K, y_s, 0, 1)
            for _ in range(n):
                stages(t, y, h, par, K, y_new, 1, n_s + 1)
                y[:] = y_new
                K[0, :] = K[n_s, :]
                t += h
            states[k] = y

    return flow


frozen_flow = make_frozen_flow(PAIRS["dop853"], "cycles.segments.about_dop853")


@dataclass(frozen=True)
class Switch:
    """A switch of the orbit: its time, the pads' region codes before and after (`modes.region`)."""

    time: float
    before: tuple[int, int]
    after: tuple[int, int]

    def kind(self, pad: int) -> str:
        """What changed for ``pad``: "enter" / "exit" (the band), "stick" / "slip" (the mode inside
        it), "contact", or "" (nothing)."""
        b, a = self.before[pad], self.after[pad]
        if (b // 2) % 2 != (a // 2) % 2:
            return "enter" if (a // 2) % 2 else "exit"
        if code_mode(b) != code_mode(a):
            return "stick" if code_mode(a) == STICK else "slip"
        return "contact" if b != a else ""


@dataclass(frozen=True)
class Segmented:
    """The monodromy (14 x 14) by segments, the switches, the largest entry of S - I over the saltation
    matrices (0: none jumps), and the end state of the segments' own flow and of the event-driven
    kernel (they agree to ~1e-10 of the scale)."""

    monodromy: np.ndarray
    switches: tuple[Switch, ...]
    salt_max: float
    end: np.ndarray
    end_kernel: np.ndarray


def switches(pmap: EventPeriodMap, x: np.ndarray, period: float, v: float) -> tuple[list[Switch], np.ndarray]:
    """The switches the event-driven flow locates in one period from x (time order) and phi_T(x):
    each switch time bisected on the kernel's end time until the count of switches steps within
    EVENT_TOL."""
    end, total, _ = pmap.switches_until(x, period, v)
    out: list[Switch] = []
    lo, n_lo = 0.0, 0
    codes_lo = pmap.switches_until(x, 0.0, v)[2]
    while n_lo < total:
        hi = period
        n_hi, codes_hi = total, pmap.switches_until(x, period, v)[2]
        while hi - lo > EVENT_TOL:
            mid = 0.5 * (lo + hi)
            _, n, codes = pmap.switches_until(x, mid, v)
            if n > n_lo:
                hi, n_hi, codes_hi = mid, n, codes
            else:
                lo, codes_lo = mid, codes
        out.append(Switch(hi, codes_lo, codes_hi))
        lo, n_lo, codes_lo = hi, n_hi, codes_hi
    return out, end


def _pack_modes(par: np.ndarray, codes: tuple[int, int]) -> np.ndarray:
    out = par.copy()
    out[-2], out[-1] = code_mode(codes[0]), code_mode(codes[1])  # the frozen pack's last two entries
    return out


def _field(par: np.ndarray, x: np.ndarray) -> np.ndarray:
    k = np.empty((1, N_STATE))
    frozen_rhs(0.0, np.ascontiguousarray(x, dtype=float), par, k, 0)
    return k[0]


def monodromy(pmap: EventPeriodMap, x: np.ndarray, period: float, v: float, scale: np.ndarray,
              fd_rel: float = FD_REL, h_seg: float = H_SEG) -> Segmented:  # fmt: skip
    """dphi_T/dx at the full state x of the event-driven flow (speed v): segments between its located
    switches in frozen modes, with saltation matrices where the field jumps (module docstring);
    ``scale`` the 14 entries' scales."""
    par = pmap.par(v)
    base = frozen_pack(par, pmap.law)
    found, end_kernel = switches(pmap, x, period, v)
    eps = fd_rel * np.asarray(scale, dtype=float)
    state, mono, t = np.array(x, dtype=float), np.eye(N_STATE), 0.0
    codes = pmap.switches_until(x, 0.0, v)[2]
    salt_max = 0.0
    for sw in [*found, None]:
        t_next = period if sw is None else sw.time
        tau = t_next - t
        if tau > 0.0:
            n = max(1, math.ceil(tau / h_seg))
            steps = np.diag(eps)
            lanes = np.vstack([np.zeros(N_STATE), steps, -steps, 0.5 * steps, -0.5 * steps])  # about state
            frozen_flow(lanes, segment_pack(par, pmap.law, state, codes), t, tau / n, n)
            ends = lanes[1:].reshape(4, N_STATE, N_STATE)  # row j: entry j moved by +h, -h, +h/2, -h/2
            wide, narrow = (ends[0] - ends[1]) / (2.0 * eps[:, None]), (ends[2] - ends[3]) / eps[:, None]
            mono = ((4.0 * narrow - wide) / 3.0).T @ mono  # Richardson: the h^2 terms cancel
            state = lanes[0] + state
        t = t_next
        if sw is None:
            break
        for pad in (0, 1):  # one pad's change at a time (the pads' switches lie ~1e-5 apart)
            pre = sw.before if pad == 0 else (sw.after[0], sw.before[1])
            post = (sw.after[0], sw.before[1]) if pad == 0 else sw.after
            f_minus, f_plus = _field(_pack_modes(base, pre), state), _field(_pack_modes(base, post), state)
            if np.max(np.abs(f_plus - f_minus)) <= JUMP_TOL * np.max(np.abs(f_minus)):
                continue  # continuous: S = I
            if sw.kind(pad) not in ("enter", "exit"):
                raise RuntimeError(f"a switch of pad {pad} at t = {sw.time:.9g} ({sw.kind(pad)}) makes the "
                                   "field jump off the band's edge")  # fmt: skip
            s = saltation_matrix(f_minus, f_plus, pad, v - state[_XD + pad])
            salt_max = max(salt_max, float(np.max(np.abs(s - np.eye(N_STATE)))))
            mono = s @ mono
        codes = sw.after
    return Segmented(mono, tuple(found), salt_max, state, end_kernel)


__all__ = [
    "C0",
    "EVENT_TOL",
    "FD_REL",
    "H_SEG",
    "Segmented",
    "Switch",
    "about_rhs",
    "frozen_flow",
    "monodromy",
    "segment_pack",
    "switches",
]
