"""The FD disc's grid: where a contact at sigma sits on the periodic ring of p nodes (Sec. 2.1,
Fig. 3 and Eq. 7), for the point contact and for the contact distributed over the pad length,
and the periodic 5-point stencil at one node.

All are numba helpers inlined into `systems.fd`'s kernels.
"""

from __future__ import annotations

import math

import numpy as np

from stickslip.model.jit import inline


@inline
def load_weights(sigma: float, dx: float, p: int) -> tuple[int, float]:
    """Sec. 2.1, Fig. 3: the load at sigma (mod L) sits between nodes e and e+1 at fraction theta.

    The node forces are (1 - theta, theta) times the load; case (1) C dx = v dt gives
    theta = 0 at every step, case (2) dx = C v dt gives theta = i/C.
    """
    s = sigma / dx
    f = math.floor(s)
    theta = s - f
    e = int(f) % p
    if e < 0:
        e += p
    return e, theta


@inline
def _hat_integral(u: float, dx: float) -> float:
    """int_{-inf}^{u} of Fig. 3's hat max(0, 1 - |x|/dx): the share of a node in a load spread below u."""
    if u <= -dx:
        return 0.0
    if u >= dx:
        return dx
    if u <= 0.0:
        return 0.5 * (u + dx) * (u + dx) / dx
    return dx - 0.5 * (dx - u) * (dx - u) / dx


@inline
def window_start(sigma: float, dx: float, p: int, half: float) -> tuple[int, float]:
    """First node j0 (mod p) a pad spread over [sigma - half, sigma + half] can touch, and
    sigma's distance from that node (sigma - x_j0 in the unwrapped coordinate)."""
    s = (sigma - half) / dx
    f = math.floor(s)
    j0 = int(f) % p
    if j0 < 0:
        j0 += p
    return j0, (s - f) * dx + half


@inline
def window_weight(u: float, half: float, dx: float) -> float:
    """Weight of a node at distance u = sigma - x_j from the pad centre: the distributed contact.

    A uniform load over [sigma - half, sigma + half] (the pad length b = 2 half), each
    of its elements split onto the nodes by Fig. 3's linear rule: (1/2 half) int hat_j.
    The weights sum to 1 and their first moment is sigma (linear interpolation is exact
    for 1 and x); half -> 0 gives the point split (1 - theta, theta).
    """
    return (_hat_integral(u + half, dx) - _hat_integral(u - half, dx)) / (2.0 * half)


@inline
def wrap(j: int, p: int) -> int:
    """j mod p for -p <= j < 2p (Eq. 7's periodic continuity), without a division."""
    if j < 0:
        return j + p
    if j >= p:
        return j - p
    return j


@inline
def node_accel(w: np.ndarray, v: np.ndarray, j: int, p: int, a0: float, a1: float, a2: float,
                eta1: float, g1: float) -> float:  # fmt: skip
    """W_tt at node j from its periodic neighbours (Eq. 5's linear part, Eq. 7's wrap)."""
    jm1, jp1, jm2, jp2 = wrap(j - 1, p), wrap(j + 1, p), wrap(j - 2, p), wrap(j + 2, p)
    return a0 * w[j] + a1 * (w[jp1] + w[jm1]) + a2 * (w[jp2] + w[jm2]) - eta1 * v[j] - g1 * (v[jp1] - v[jm1])


__all__ = ["load_weights", "node_accel", "window_start", "window_weight", "wrap"]
