"""Section crossings of a trace located between its rows: the period of a cycle to ~1e-12.

A coordinate x and its derivative xd sampled on a grid define, between two rows, the cubic
Hermite interpolant (error O(dt^4 x'''')); `crossings` finds where it passes a level, by bisection
on the cubic. The period of a cycle is the spacing of successive crossings in one direction
(`period`). The work-precision study and the convergence tests measure the integrators with it.
"""

from __future__ import annotations

import numpy as np

BISECTIONS = 60  # halvings of a row interval: far below rounding


def _hermite(theta: np.ndarray, x0, x1, d0, d1, dt) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The cubic Hermite interpolant at theta in [0, 1] between rows (x0, d0) and (x1, d1)."""
    t2, t3 = theta * theta, theta * theta * theta
    return (
        (2 * t3 - 3 * t2 + 1) * x0
        + (t3 - 2 * t2 + theta) * dt * d0
        + (-2 * t3 + 3 * t2) * x1
        + (t3 - t2) * dt * d1
    )


def crossings(t: np.ndarray, x: np.ndarray, xd: np.ndarray, level: float, direction: int = -1) -> np.ndarray:
    """Times where x passes ``level`` (direction -1: downwards, +1: upwards), between rows."""
    g = x - level
    i = np.flatnonzero((np.sign(g[:-1]) == -direction) & (np.sign(g[1:]) != -direction))
    if i.size == 0:
        return np.empty(0)
    dt = t[i + 1] - t[i]
    lo, hi = np.zeros(i.size), np.ones(i.size)
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        side = np.sign(_hermite(mid, g[i], g[i + 1], xd[i], xd[i + 1], dt))
        before = side == -direction
        lo, hi = np.where(before, mid, lo), np.where(before, hi, mid)
    return t[i] + 0.5 * (lo + hi) * dt


def period(t: np.ndarray, x: np.ndarray, xd: np.ndarray, level: float, direction: int = -1) -> float:
    """The spacing of the last two crossings of ``level`` (NaN with fewer than two)."""
    times = crossings(t, x, xd, level, direction)
    return float(times[-1] - times[-2]) if times.size >= 2 else float("nan")


__all__ = ["crossings", "period"]
