"""The one central-difference Jacobian of the project's right-hand sides, with its step chosen here.

The relative equilibrium's linearisation (`stability.jacobian`, Section 2.2), the FD disc's
coupled modes (`modal.coupled_modes`) and the Hopf point's field in Fix(S)
(`cycles.continuation.hopf.symmetric_jacobian`) all differentiate a smooth field this way.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: The relative step of a column: h_j = JACOBIAN_STEP * max(1, |x_j|). Central differences err by
#: ~h² f''' (1e-14) against round-off ~eps |f| / h (1e-9): 1e-7 balances them for fields of order 1.
JACOBIAN_STEP = 1e-7


def central_jacobian(
    f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, step: float = JACOBIAN_STEP
) -> np.ndarray:
    """df/dx at ``x``: column j is (f(x + h_j e_j) - f(x - h_j e_j)) / 2 h_j, h_j = step max(1, |x_j|)."""
    n = x.size
    jac = np.zeros((n, n))
    for j in range(n):
        h = step * max(1.0, abs(float(x[j])))
        xp, xm = x.astype(float, copy=True), x.astype(float, copy=True)
        xp[j] += h
        xm[j] -= h
        jac[:, j] = (f(xp) - f(xm)) / (2.0 * h)
    return jac


__all__ = ["JACOBIAN_STEP", "central_jacobian"]
