"""The stick law as modes: each pad's smooth field per mode, and the region a state lies in.

The stick law (`friction.sign_value`) gives each pad one of three formulas for its sign variable s:
inside the band |v_r| < v_stick with |s_req| <= 1 the pad is STUCK (s = s_req, the constraint
x'' = dv/dt + v_r / tau of the switch model); otherwise it slips with s = +1 (SLIP_UP) or -1
(SLIP_DOWN): sgn(v_r) outside the band, sgn(s_req) inside it (Leine & Nijmeijer's switch model).
The field is discontinuous where a pad enters the band and has a kink where |s_req| reaches 1, so
an integrator that steps across either loses its order. Here each pad's mode is frozen for a step:

* `FROZEN` are Eqs. (4a-f), (9) with each pad's formula read from the last two entries of the
  packed coefficients (`frozen_pack` appends them to either system's pack): STUCK uses s_req
  unclipped, whatever the band says, so the field is smooth inside a mode and a step may look
  past a switch (the root finder needs it);
* `region(t, y, par, v_stick)` is where the law puts a state: per pad its mode, whether it lies in
  the band |v_r| < v_stick and whether it touches the disc (contact loss is a kink of P), as one
  code, (mode * 2 + band) * 2 + contact (`code_mode` takes the mode back). A step whose end lies in
  another region than its start holds an event. The band is part of the region even where the mode
  does not change (a pad that enters the band with |s_req| > 1 slips on): its entry is then
  located exactly, and the mode decided there, so a stuck phase that would start at the entry and
  last less than a step is not missed (the corner of the stick law's branch, docs/continuation.md).

The tanh law has no modes (TANH for both pads); its events are contact changes only. The FD disc
has the same: `FROZEN`'s pad equations in `systems.fd`'s field (`fd_frozen_rhs`), and `fd_region`,
each pad's contact with the beam under it and, under the stick law, its mode and band.
"""

from __future__ import annotations

import math

import numpy as np

from stickslip.model.description.friction import SGN, STICK, TANH, stribeck_mu
from stickslip.model.jit import inline, leaf
from stickslip.model.systems.fd import B_DX, B_HALF, B_P, make_fd_rhs, under_pads, write_row
from stickslip.model.systems.fd_grid import load_weights, window_start
from stickslip.model.systems.layout import IM, IX, IY, N_DOF
from stickslip.model.systems.reduced import N_PAR, disc_motion, make_equations

STUCK = STICK  # s = s_req (unclipped)
SLIP_UP, SLIP_DOWN = 3, 4  # s = +1, s = -1
#: Entries after the packed coefficients, the frozen pack's last two: the frozen mode of the upper
#: pad, then the lower's (MODE_U, MODE_L where the pack is the reduced model's).
MODE_U, MODE_L = N_PAR, N_PAR + 1
N_FROZEN = N_PAR + 2
_XD = N_DOF + IX  # x_u' (x_l' at _XD + 1)
FD_XD = 6  # x_u' in the FD state (`systems.fd`: the pads' positions, then their velocities)


@inline
def frozen_law(par: np.ndarray, side: float) -> float:
    """The frozen mode of the pad on ``side`` (`make_equations`' pad_law): the pack's last two entries."""
    return par[par.size - 2] if side > 0.0 else par[par.size - 1]


@inline
def put_modes(par: np.ndarray, m_u: float, m_l: float) -> tuple[float, float]:
    """Set each pad's frozen mode (the frozen pack's last two entries); returns those it held."""
    iu = par.size - 2
    held = par[iu], par[iu + 1]
    par[iu], par[iu + 1] = m_u, m_l
    return held


@inline
def frozen_sign(v_r: float, law: int, eps: float, v_stick: float, s_req: float) -> tuple[float, bool]:
    """The sign variable of one frozen mode (the sign law of `FROZEN`)."""
    if law == STUCK:
        return s_req, True
    if law == SLIP_UP:
        return 1.0, False
    if law == SLIP_DOWN:
        return -1.0, False
    if law == TANH:
        return math.tanh(v_r / eps), False
    return (1.0 if v_r > 0.0 else (-1.0 if v_r < 0.0 else 0.0)), False


#: Eqs. (4a-f), (9) with each pad's mode frozen (libm's elementary functions, as `reduced.EQUATIONS`).
FROZEN = make_equations(stribeck_mu, frozen_sign, pad_law=frozen_law)
frozen_kinematics, frozen_derivs = FROZEN.kinematics, FROZEN.derivs


def frozen_pack(par: np.ndarray, law: int) -> np.ndarray:
    """The packed coefficients with the two mode entries appended (both pads' modes unset: -1), the
    last two entries of either system's pack (MODE_U, MODE_L of the reduced model's)."""
    if law not in (TANH, STICK):
        raise ValueError(f"law code {law}: the event-driven integrator runs the tanh and stick laws")
    out = np.full(par.size + 2, -1.0)
    out[: par.size] = par
    if law == TANH:
        out[-2:] = TANH
    return out


@inline
def mode_of(v_r: float, s_req: float, v_stick: float) -> int:
    """The stick law's mode of one pad (`friction.sign_value`'s cases)."""
    if abs(v_r) < v_stick:
        if abs(s_req) <= 1.0:
            return STUCK
        return SLIP_UP if s_req > 0.0 else SLIP_DOWN
    return SLIP_UP if v_r > 0.0 else SLIP_DOWN


@inline
def code_mode(code: int) -> int:
    """The frozen mode of a region code (`region`)."""
    return code // 4


@inline
def pad_codes(
    vr_u: float, vr_l: float, s_u: float, s_l: float, v_stick: float, contact_u: int, contact_l: int
) -> tuple[int, int]:
    """Each pad's region code, (mode * 2 + band) * 2 + contact, under the stick law."""
    band_u = 2 if abs(vr_u) < v_stick else 0
    band_l = 2 if abs(vr_l) < v_stick else 0
    code_u = mode_of(vr_u, s_u, v_stick) * 4 + band_u + contact_u
    return code_u, mode_of(vr_l, s_l, v_stick) * 4 + band_l + contact_l


@leaf
def region(t: float, y: np.ndarray, par: np.ndarray, law: int, v_stick: float) -> tuple[int, int, int]:
    """(code of the upper pad, of the lower, whether the field was evaluated): code = (mode * 2 + band)
    * 2 + contact.

    ``par`` is a frozen pack; s_req is evaluated (one field evaluation, both pads STUCK) only when a
    pad is inside the band.
    """
    v, vdot, shape, wave = frozen_kinematics(t, par)
    w = y[IM] * shape
    contact_u = 1 if y[IY] - w < 0.0 else 0  # alpha = min(0, y - W) for the upper pad
    contact_l = 1 if y[IY + 1] - w > 0.0 else 0  # max(0, y - W) for the lower
    if law != STICK:
        return TANH * 4 + contact_u, TANH * 4 + contact_l, 0
    vr_u, vr_l = v - y[_XD], v - y[_XD + 1]
    s_u, s_l, evaluated = 0.0, 0.0, 0
    if abs(vr_u) < v_stick or abs(vr_l) < v_stick:
        m_u, m_l = put_modes(par, STUCK, STUCK)
        s = (y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], y[8], y[9], y[10], y[11], y[12], y[13])
        aux = frozen_derivs(s, par, (v, vdot, shape, wave))[1]
        put_modes(par, m_u, m_l)
        s_u, s_l, evaluated = aux[4], aux[10], 1
    code_u, code_l = pad_codes(vr_u, vr_l, s_u, s_l, v_stick, contact_u, contact_l)
    return code_u, code_l, evaluated


#: The FD disc's Eqs. (4a-f), (5) with each pad's mode frozen (the pads' equations of `FROZEN`).
fd_frozen_pad, fd_frozen_rhs = FROZEN.pad_rhs, make_fd_rhs(FROZEN.pad_rhs, "fd.frozen_rhs")


@leaf
def fd_stage_rhs(t, y, par, K, i):  # type: ignore[no-untyped-def]
    """The FD disc's Eqs. (4a-f), (5) in each pad's frozen mode at time t: ds/dt of the state y into
    row i of K (a pair's stage)."""
    fd_frozen_rhs(y, par, disc_motion(t, par), K[i])


@leaf
def fd_stage_row(t, y, par, out_row, fields_row, work):  # type: ignore[no-untyped-def]
    """The FD disc's trace row and fields W, W' of the state y at t (``work``: a scratch state)."""
    write_row(t, y, par, disc_motion(t, par), out_row, fields_row, (work,))


@leaf
def fd_region(t: float, y: np.ndarray, par: np.ndarray, law: int, v_stick: float) -> tuple[int, int, int]:
    """`region` of an FD state: each pad's contact with the beam under it (W by `fd.under_pads`; the
    pads' y sit at IY, IY + 1 in the FD state as in the reduced one) and, under the stick law, its
    mode and band (s_req from `FROZEN`'s pad equations with both pads STUCK, only in the band)."""
    p, dx = int(par[B_P]), par[B_DX]
    v, vdot, sigma = disc_motion(t, par)
    e, th = load_weights(sigma, dx, p)
    j0, u0 = window_start(sigma, dx, p, par[B_HALF])
    w = under_pads(y, par, e, th, j0, u0)[0]
    contact_u = 1 if y[IY] - w < 0.0 else 0
    contact_l = 1 if y[IY + 1] - w > 0.0 else 0
    if law != STICK:
        return TANH * 4 + contact_u, TANH * 4 + contact_l, 0
    vr_u, vr_l = v - y[FD_XD], v - y[FD_XD + 1]
    s_u, s_l, evaluated = 0.0, 0.0, 0
    if abs(vr_u) < v_stick or abs(vr_l) < v_stick:
        m_u, m_l = put_modes(par, STUCK, STUCK)
        s_u = fd_frozen_pad(y[0], y[2], y[4], y[6], y[8], y[10], 1.0, w, v, vdot, par)[9]
        s_l = fd_frozen_pad(y[1], y[3], y[5], y[7], y[9], y[11], -1.0, w, v, vdot, par)[9]
        put_modes(par, m_u, m_l)
        evaluated = 1
    code_u, code_l = pad_codes(vr_u, vr_l, s_u, s_l, v_stick, contact_u, contact_l)
    return code_u, code_l, evaluated


__all__ = [
    "FD_XD",
    "FROZEN",
    "MODE_L",
    "MODE_U",
    "N_FROZEN",
    "SGN",
    "SLIP_DOWN",
    "SLIP_UP",
    "STUCK",
    "code_mode",
    "fd_frozen_rhs",
    "fd_region",
    "fd_stage_rhs",
    "fd_stage_row",
    "frozen_derivs",
    "frozen_kinematics",
    "frozen_pack",
    "mode_of",
    "pad_codes",
    "put_modes",
    "region",
]
