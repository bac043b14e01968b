"""The Hopf point of the stick-slip cycles in the pads' symmetric subspace Fix(S) (issue 14).

The relative equilibrium and the field's Jacobian on Fix(S) coordinates (`period_map.PeriodMap`),
and `hopf_point`: where the symmetric Jacobian's leading pair crosses the imaginary axis, with its
eigenvector, from which `cycles` starts the branch of small cycles (docs/continuation.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize

from stickslip.model.analysis.differences import central_jacobian
from stickslip.model.analysis.stability import critical_speed, solve_positions
from stickslip.model.cycles.continuation.period_map import PeriodMap
from stickslip.model.cycles.continuation.ranges import HOPF_BRACKET
from stickslip.model.description.params import ParamError
from stickslip.model.systems.states import equilibrium_state


def symmetric_equilibrium(pmap: PeriodMap, v: float) -> np.ndarray:
    """The relative equilibrium in Fix(S) coordinates: the symmetric part of Eqs. (4, 9) with the
    velocities zero, solved for the 3 symmetric positions (`stability.solve_positions`, from the
    projected full equilibrium)."""
    n_pos = pmap.e_sym.shape[1] // 2
    guess = pmap.e_sym.T @ equilibrium_state(pmap.params, v)
    what = f"the symmetric subspace at v = {v:g}"
    return solve_positions(lambda _t, u, _par: pmap.field(u, v), np.array([v]), range(n_pos),
                           range(n_pos, 2 * n_pos), guess, what)  # fmt: skip


def symmetric_jacobian(pmap: PeriodMap, u: np.ndarray, v: float) -> np.ndarray:
    """Central-difference Jacobian of the field in Fix(S) coordinates."""
    return central_jacobian(lambda x: pmap.field(x, v), u)


@dataclass(frozen=True)
class Hopf:
    """The Hopf point of the symmetric subspace: speed, frequency, eigenvector, equilibrium there."""

    v: float
    omega: float
    q: np.ndarray  # eigenvector of i omega (Fix(S) coordinates)
    u_eq: np.ndarray
    v_eig: float | None  # `stability.critical_speed` of the full model (stickslip eig)


def hopf_point(pmap: PeriodMap, v_lo: float, v_hi: float) -> Hopf:
    """Where the largest real part of the symmetric Jacobian's eigenvalues crosses zero (brentq, in
    the critical speed +- HOPF_BRACKET)."""
    v_eig = critical_speed(pmap.params, v_lo, v_hi)

    def growth(v: float) -> float:
        return float(
            np.max(np.linalg.eigvals(symmetric_jacobian(pmap, symmetric_equilibrium(pmap, v), v)).real)
        )

    centre = v_eig if v_eig is not None else 0.5 * (v_lo + v_hi)
    lo, hi = centre - HOPF_BRACKET, centre + HOPF_BRACKET
    if not growth(lo) > 0.0 > growth(hi):
        raise ParamError(
            f"no Hopf point of the symmetric cycles near v = {centre:.4g}: v_min..v_max must hold one"
        )
    v_h = float(optimize.brentq(growth, lo, hi, xtol=1e-12))
    u_eq = symmetric_equilibrium(pmap, v_h)
    lam, vec = np.linalg.eig(symmetric_jacobian(pmap, u_eq, v_h))
    k = int(np.argmax(np.where(lam.imag > 0.0, -np.abs(lam.real), -np.inf)))
    return Hopf(v_h, float(lam[k].imag), vec[:, k], u_eq, v_eig)


__all__ = ["Hopf", "hopf_point", "symmetric_equilibrium", "symmetric_jacobian"]
