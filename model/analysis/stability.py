"""Linear stability of the relative equilibrium (Section 2.2).

The relative equilibrium is solved for (not simulated): velocities zero, the
pads sliding at v_r = v, sign functions positive (as the paper assumes), and the
moving contact frozen at one position sigma. The Jacobian of Eqs. (4, 9) there
gives the complex eigenvalues; the critical speed is where the largest real
part crosses zero, found by root finding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from stickslip.model.description.params import Params
from stickslip.model.systems.layout import N_AUX
from stickslip.model.systems.reduced import IM, IX, IY, N_DOF, N_STATE, rhs
from stickslip.model.systems.states import equilibrium_state, frozen_pack


@dataclass(frozen=True)
class Equilibrium:
    v: float
    state: np.ndarray  # full 14-state (velocities zero)
    jacobian: np.ndarray
    eigenvalues: np.ndarray  # sorted, largest real part first


def jacobian(params: Params, state: np.ndarray, v: float, sigma: float = 0.0) -> np.ndarray:
    """Central-difference Jacobian of the right-hand side at ``state``."""
    par = frozen_pack(params, v, sigma)
    aux = np.zeros(N_AUX)
    jac = np.zeros((N_STATE, N_STATE))
    f_plus, f_minus = np.zeros(N_STATE), np.zeros(N_STATE)
    for j in range(N_STATE):
        step = 1e-7 * max(1.0, abs(state[j]))
        sp, sm = state.copy(), state.copy()
        sp[j] += step
        sm[j] -= step
        rhs(0.0, sp, par, f_plus, aux)
        rhs(0.0, sm, par, f_minus, aux)
        jac[:, j] = (f_plus - f_minus) / (2.0 * step)
    return jac


def analyse(params: Params, v: float | None = None, sigma: float = 0.0) -> Equilibrium:
    """Equilibrium, Jacobian and eigenvalues at speed v."""
    v = params.v if v is None else v
    state = equilibrium_state(params, v, sigma)
    jac = jacobian(params, state, v, sigma)
    ev = np.linalg.eigvals(jac)
    ev = ev[np.lexsort((-ev.imag, -ev.real))]
    return Equilibrium(v=v, state=state, jacobian=jac, eigenvalues=ev)


def max_real_part(params: Params, v: float, sigma: float = 0.0) -> float:
    return float(analyse(params, v, sigma).eigenvalues[0].real)


def critical_speed(params: Params, v_lo: float = 0.2, v_hi: float = 2.0, sigma: float = 0.0) -> float | None:
    """Speed where the largest real part crosses zero (unstable below, stable above).

    Scans [v_lo, v_hi] for the highest sign change and refines it with brentq;
    None when the equilibrium is stable (or unstable) over the whole interval.
    """
    grid = np.linspace(v_lo, v_hi, 40)
    re = np.array([max_real_part(params, v, sigma) for v in grid])
    crossings = np.nonzero((re[:-1] > 0.0) & (re[1:] <= 0.0))[0]
    if crossings.size == 0:
        return None
    k = crossings[-1]
    return float(optimize.brentq(lambda v: max_real_part(params, v, sigma), grid[k], grid[k + 1], xtol=1e-10))


def pad_frequencies_hz(params: Params) -> dict[str, float]:
    """Natural frequencies of one pad in contact with a rigid disc (sgn > 0, no damping).

    Omega_x^2 = (K_x + K_t2) / (M eta0), Omega_y^2 = (K_y + K_en) / (M eta0),
    Omega_phi^2 = K_s / (I_s eta0): the stiffnesses of Eqs. (4a-c) over their masses.
    """
    eta0 = params.groups.eta0
    two_pi = 2.0 * math.pi
    return {
        "x": math.sqrt((params.k_x + params.k_t2) / (params.m * eta0)) / two_pi,
        "y": math.sqrt((params.k_y + params.k_en) / (params.m * eta0)) / two_pi,
        "phi": math.sqrt(params.k_s / (params.i_s * eta0)) / two_pi,
    }


def mode_near(eigenvalues: np.ndarray, omega: float) -> complex:
    """The eigenvalue (upper half plane) whose imaginary part is nearest omega."""
    upper = eigenvalues[eigenvalues.imag >= 0.0]
    return complex(upper[np.argmin(np.abs(upper.imag - omega))])


def x_mode(params: Params, eigenvalues: np.ndarray) -> complex:
    """The pads' horizontal mode: the eigenvalue nearest 2 pi Omega_x."""
    return mode_near(eigenvalues, 2.0 * math.pi * pad_frequencies_hz(params)["x"])


def disc_mode(eq: Equilibrium) -> complex:
    """The disc's first mode: the eigenvalue whose eigenvector is most in M."""
    ev, vec = np.linalg.eig(eq.jacobian)
    weight = np.abs(vec[IM, :]) / np.linalg.norm(vec, axis=0)
    k = int(np.argmax(np.where(ev.imag >= 0.0, weight, -1.0)))
    return complex(ev[k])


@dataclass(frozen=True)
class Campbell:
    """The oscillating modes of the relative equilibrium against v (a Campbell diagram).

    ``frequency[k, j]`` (cycles per unit dimensionless time, Im(lambda) / 2 pi) and
    ``growth[k, j]`` (Re(lambda), 1 per unit dimensionless time) of mode j at speed
    ``v[k]``; a mode is followed from one speed to the next by the nearest eigenvalue, so a
    line is one mode even where two cross. ``names[j]`` is the coordinate that dominates the
    mode at the lowest speed (x, y, phi of the pads, M of the disc). NaN where the
    equilibrium was not found or a mode is overdamped (real eigenvalues).
    """

    v: np.ndarray
    frequency: np.ndarray
    growth: np.ndarray
    names: tuple[str, ...]
    critical_speed: float | None


def _mode_names(params: Params, lam: np.ndarray, vec: np.ndarray) -> tuple[str, ...]:
    """'disc M' for the mode most in M, else the pad coordinate whose natural frequency
    (`pad_frequencies_hz`) is nearest."""
    weight = np.abs(vec[IM, :]) / np.linalg.norm(vec, axis=0)
    disc = int(np.argmax(weight))
    pad = pad_frequencies_hz(params)
    keys, hz = list(pad), np.array(list(pad.values()))
    names = [f"pads {keys[int(np.argmin(np.abs(hz - z.imag / (2.0 * math.pi))))]}" for z in lam]
    names[disc] = "disc M"
    return tuple(names)


def campbell(params: Params, v_grid: np.ndarray, sigma: float = 0.0) -> Campbell:
    """Eigenvalues of Eqs. (4, 9) at the relative equilibrium over ``v_grid`` (Section 2.2).

    Costs one `analyse` per speed (about a millisecond each once the kernel is compiled).
    """
    from scipy.optimize import linear_sum_assignment

    v_grid = np.asarray(v_grid, dtype=float)
    n = len(v_grid)
    freq, growth = np.full((n, N_DOF), np.nan), np.full((n, N_DOF), np.nan)
    prev: np.ndarray | None = None
    names: tuple[str, ...] = ()
    for k, v in enumerate(v_grid):
        try:
            eq = analyse(params, float(v), sigma)
        except (RuntimeError, ValueError):
            continue
        ev, vec = np.linalg.eig(eq.jacobian)
        upper = ev.imag > 1e-9
        lam, vec = ev[upper][:N_DOF], vec[:, upper][:, :N_DOF]
        if prev is None:
            order = np.argsort(lam.imag)
            lam, vec = lam[order], vec[:, order]
            names = _mode_names(params, lam, vec)
            slots = np.arange(len(lam))
        else:
            cost = np.abs(prev[:, None] - lam[None, :])
            cost[~np.isfinite(cost)] = 1e9
            slots, cols = linear_sum_assignment(cost)
            lam = lam[cols]
        freq[k, slots] = lam.imag / (2.0 * math.pi)
        growth[k, slots] = lam.real
        new = np.full(N_DOF, np.nan + 0j) if prev is None else prev.copy()
        new[slots] = lam
        prev = new
    try:
        v_c = critical_speed(params, sigma=sigma)
    except RuntimeError:
        v_c = None
    width = len(names) or N_DOF
    return Campbell(v_grid, freq[:, :width], growth[:, :width], names or ("?",) * N_DOF, v_c)


__all__ = [
    "IM",
    "IX",
    "IY",
    "Campbell",
    "Equilibrium",
    "analyse",
    "campbell",
    "critical_speed",
    "disc_mode",
    "equilibrium_state",
    "jacobian",
    "max_real_part",
    "pad_frequencies_hz",
    "x_mode",
]
