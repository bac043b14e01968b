"""Distinguished states of the reduced model: the initial state a run starts from, and the
relative equilibrium (steady sliding at speed v) that stability analysis linearises about.

Both are in the reduced model's 14-state layout; the FD disc maps them onto its grid
(`systems.fd.from_reduced`).
"""

from __future__ import annotations

import numpy as np
from scipy import optimize

from stickslip.model.description.params import Params
from stickslip.model.systems.layout import IX, IY, N_AUX, N_DOF, N_STATE
from stickslip.model.systems.reduced import pack, rhs


def frozen_pack(params: Params, v: float, sigma: float) -> np.ndarray:
    """The packed coefficients of steady sliding: constant speed v, the contact frozen at sigma
    (t = 0), the printed sign law (the pads slide)."""
    return pack(params.with_(friction="sgn"), v0=v, decel=0.0, t_ref=0.0, sigma_ref=sigma)


def equilibrium_state(params: Params, v: float | None = None, sigma: float = 0.0) -> np.ndarray:
    """Solve Eqs. (4, 9) with all velocities zero for the positions."""
    v = params.v if v is None else v
    if v <= 0.0:
        raise ValueError("the relative equilibrium needs v > 0 (the pads must slide)")
    par = frozen_pack(params, v, sigma)
    ds, aux = np.zeros(N_STATE), np.zeros(N_AUX)
    scale = np.ones(N_DOF)

    def residual(q: np.ndarray) -> np.ndarray:
        s = np.concatenate([q * scale, np.zeros(N_DOF)])
        rhs(0.0, s, par, ds, aux)
        return ds[N_DOF:].copy()

    q0 = np.zeros(N_DOF)
    y_static = params.y_static
    q0[IY], q0[IY + 1] = -y_static, y_static
    sol = optimize.root(residual, q0, method="hybr", tol=1e-13)
    force_scale = max(1.0, params.k_y * max(params.delta, 1.0) / (params.m * params.groups.eta0))
    if np.max(np.abs(residual(sol.x))) > 1e-9 * force_scale:
        raise RuntimeError(f"no relative equilibrium found at v={v}: {sol.message}")
    return np.concatenate([sol.x, np.zeros(N_DOF)])


def initial_state(params: Params) -> np.ndarray:
    """The selected initial state (``init``): pressed by the preload, or the equilibrium."""
    s = np.zeros(N_STATE)
    if params.init == "equilibrium" and params.v > 0.0:
        s = equilibrium_state(params, params.v)
    else:  # pads at rest, x = 0, y at its static value under the preload (Eq. 4b, 4e)
        y_static = params.y_static
        s[IY], s[IY + 1] = -y_static, y_static
    s[IX] += params.perturb
    s[IX + 1] += params.perturb
    return s


__all__ = ["equilibrium_state", "frozen_pack", "initial_state"]
