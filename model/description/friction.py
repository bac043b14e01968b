"""Friction laws: the Stribeck coefficient of Eq. (6) and three sign laws.

The paper writes the friction force as mu(v_r) |P| sgn(v_r). The sign function is
the discontinuity; we offer it three ways:

* ``sgn``   exactly as printed (discontinuous; sticking shows as chatter),
* ``tanh``  regularised, tanh(v_r / eps): smooth, but it creeps instead of sticking,
* ``stick`` a Karnopp-type switch law: inside the band |v_r| < v_stick the sign
  variable is whatever keeps the pad moving with the disc, as long as that stays
  within [-1, 1] (the tangential force below its static limit); outside it,
  or when the limit is exceeded, the pad slips with sgn(v_r).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from stickslip.model.jit import FAST, inline

SGN, TANH, STICK = 0, 1, 2
LAW_CODES = {"sgn": SGN, "tanh": TANH, "stick": STICK}


@inline
def stribeck_mu(v_r: float, f_s: float, f_c: float, inv_v_s: float, expo: float) -> float:
    """Eq. (6): mu = f_c + (f_s - f_c) exp(-(|v_r|/v_s)**delta); takes 1/v_s."""
    r = abs(v_r) * inv_v_s
    if expo == 1.0:
        return f_c + (f_s - f_c) * math.exp(-r)
    return f_c + (f_s - f_c) * math.exp(-(r**expo))


def make_sign_law(tanh: Callable[[float], float]) -> tuple[Callable[..., Any], Callable[..., Any]]:
    """The sign laws (`sign_slip`, `sign_value`) with ``tanh`` as the regularised sign (libm's
    by default; the ensemble's lanes pass a vectorisable one)."""

    @inline
    def sign_slip(v_r: float, law: int, eps: float) -> float:
        """The sign of the relative velocity for a slipping contact."""
        if law == TANH:
            return tanh(v_r / eps)
        if v_r > 0.0:
            return 1.0
        if v_r < 0.0:
            return -1.0
        return 0.0

    @inline
    def sign_value(v_r: float, law: int, eps: float, v_stick: float, s_req: float) -> tuple[float, bool]:
        """Sign variable s and stick flag for one contact.

        For the stick law, ``s_req`` is the value of s that would hold the pad at the
        disc's (relaxed) velocity; it is used while |v_r| < v_stick and |s_req| <= 1.
        """
        if law == STICK and abs(v_r) < v_stick:
            if abs(s_req) <= 1.0:
                return s_req, True
            return (1.0 if s_req > 0.0 else -1.0), False
        return sign_slip(v_r, law, eps), abs(v_r) < v_stick

    return sign_slip, sign_value


@inline
def _libm_tanh(z: float) -> float:
    return math.tanh(z)


sign_slip, sign_value = make_sign_law(_libm_tanh)

__all__ = [
    "FAST",
    "LAW_CODES",
    "SGN",
    "STICK",
    "TANH",
    "make_sign_law",
    "sign_slip",
    "sign_value",
    "stribeck_mu",
]
