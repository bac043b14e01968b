"""Linear stability of the relative equilibrium (Section 2.2), of any `System`.

The relative equilibrium is solved for (not simulated): velocities zero, the
pads sliding at v_r = v, sign functions positive (as the paper assumes), and the
moving contact frozen at one position sigma (`System.frozen`). The Jacobian of
the system's equations there (Eqs. 4, 9 for the reduced model; 4, 5, 7 for the FD
disc) gives the complex eigenvalues; the critical speed is where the largest real
part crosses zero, found by root finding. A `Params` given instead of a System is
analysed as the paper does, in the reduced model (whatever ``params.model`` says).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import optimize
from scipy.optimize import linear_sum_assignment

from stickslip.model.analysis.differences import central_jacobian
from stickslip.model.description.params import Params
from stickslip.model.systems.build import reduced_system
from stickslip.model.systems.layout import IM, IX, IY
from stickslip.model.systems.states import equilibrium_state
from stickslip.model.systems.system import System

#: What the analysis takes: a System, or Params for the reduced model.
Model = System | Params


def system_of(model: Model) -> System:
    """``model`` itself, or the reduced model (Section 2.2's Eqs. 4, 9) of a Params."""
    return model if isinstance(model, System) else reduced_system(model.with_(model="reduced"))


@dataclass(frozen=True)
class Equilibrium:
    v: float
    state: np.ndarray  # the full state (velocities zero)
    jacobian: np.ndarray
    eigenvalues: np.ndarray  # sorted, largest real part first
    disc: tuple[int, ...] = (IM,)  # the state entries of the disc's displacement (`System.disc`)


def jacobian(model: Model, state: np.ndarray, v: float, sigma: float = 0.0) -> np.ndarray:
    """Central-difference Jacobian of the system's right-hand side at ``state`` (steady sliding at v)."""
    system = system_of(model)
    par = system.frozen(v, sigma)
    return central_jacobian(lambda s: system.derivative(0.0, s, par), state)


def equilibrium(model: Model, v: float | None = None, sigma: float = 0.0) -> np.ndarray:
    """The relative equilibrium at speed v: the reduced model's (`states.equilibrium_state`),
    carried onto the system's state (`System.convert`) and, for any other system, refined by
    solving its accelerations = 0 for the positions."""
    system = system_of(model)
    v = system.params.v if v is None else v
    state = system.convert(equilibrium_state(system.params, v, sigma), None)
    if system.kind == "reduced":
        return state
    return solve_positions(
        system.derivative, system.frozen(v, sigma), system.positions, system.velocities, state,
        f"the {system.kind} model at v={v}",
    )  # fmt: skip


def solve_positions(derivative: Callable[[float, np.ndarray, np.ndarray], np.ndarray], par: np.ndarray,
                    positions: Sequence[int], velocities: Sequence[int], guess: np.ndarray,
                    what: str) -> np.ndarray:  # fmt: skip
    """The state with all velocities zero whose accelerations vanish (scipy's hybr from the
    positions of ``guess``): a relative equilibrium of ``derivative(t, state, par)``."""
    pos, vel = list(positions), list(velocities)

    def full(q: np.ndarray) -> np.ndarray:
        s = np.zeros(guess.size)
        s[pos] = q
        return s

    def residual(q: np.ndarray) -> np.ndarray:
        return derivative(0.0, full(q), par)[vel]

    sol = optimize.root(residual, guess[pos], method="hybr", tol=1e-13)
    if not sol.success and np.max(np.abs(residual(sol.x))) > 1e-6:
        raise RuntimeError(f"no relative equilibrium of {what}: {sol.message}")
    return full(sol.x)


def analyse(model: Model, v: float | None = None, sigma: float = 0.0) -> Equilibrium:
    """Equilibrium, Jacobian and eigenvalues at speed v."""
    system = system_of(model)
    v = system.params.v if v is None else v
    state = equilibrium(system, v, sigma)
    jac = jacobian(system, state, v, sigma)
    ev = np.linalg.eigvals(jac)
    ev = ev[np.lexsort((-ev.imag, -ev.real))]
    return Equilibrium(v=v, state=state, jacobian=jac, eigenvalues=ev, disc=system.disc)


def max_real_part(model: Model, v: float, sigma: float = 0.0) -> float:
    return float(analyse(model, v, sigma).eigenvalues[0].real)


def critical_speed(model: Model, v_lo: float = 0.2, v_hi: float = 2.0, sigma: float = 0.0) -> float | None:
    """Speed where the largest real part crosses zero (unstable below, stable above).

    Scans [v_lo, v_hi] for the highest sign change and refines it with brentq;
    None when the equilibrium is stable (or unstable) over the whole interval.
    """
    system = system_of(model)
    grid = np.linspace(v_lo, v_hi, 40)
    re = np.array([max_real_part(system, v, sigma) for v in grid])
    crossings = np.nonzero((re[:-1] > 0.0) & (re[1:] <= 0.0))[0]
    if crossings.size == 0:
        return None
    k = crossings[-1]
    return float(optimize.brentq(lambda v: max_real_part(system, v, sigma), grid[k], grid[k + 1], xtol=1e-10))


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


def _disc_weight(vec: np.ndarray, disc: tuple[int, ...]) -> np.ndarray:
    """The share of each eigenvector's norm in the disc's displacement."""
    return np.linalg.norm(vec[list(disc), :], axis=0) / np.linalg.norm(vec, axis=0)


def disc_mode(eq: Equilibrium) -> complex:
    """The disc's first mode: the eigenvalue whose eigenvector is most in the disc (M; W)."""
    ev, vec = np.linalg.eig(eq.jacobian)
    weight = _disc_weight(vec, eq.disc)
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


def _mode_names(system: System, lam: np.ndarray, vec: np.ndarray) -> tuple[str, ...]:
    """'disc M' for the mode most in the disc, else the pad coordinate whose natural frequency
    (`pad_frequencies_hz`) is nearest."""
    disc = int(np.argmax(_disc_weight(vec, system.disc)))
    pad = pad_frequencies_hz(system.params)
    keys, hz = list(pad), np.array(list(pad.values()))
    names = [f"pads {keys[int(np.argmin(np.abs(hz - z.imag / (2.0 * math.pi))))]}" for z in lam]
    names[disc] = "disc M"
    return tuple(names)


def campbell(model: Model, v_grid: np.ndarray, sigma: float = 0.0) -> Campbell:
    """Eigenvalues of the system at the relative equilibrium over ``v_grid`` (Section 2.2).

    Costs one `analyse` per speed (about a millisecond each for the reduced model once its
    kernel is compiled).
    """

    system = system_of(model)
    n_dof = len(system.positions)
    v_grid = np.asarray(v_grid, dtype=float)
    n = len(v_grid)
    freq, growth = np.full((n, n_dof), np.nan), np.full((n, n_dof), np.nan)
    prev: np.ndarray | None = None
    names: tuple[str, ...] = ()
    for k, v in enumerate(v_grid):
        try:
            eq = analyse(system, float(v), sigma)
        except (RuntimeError, ValueError):
            continue
        ev, vec = np.linalg.eig(eq.jacobian)
        upper = ev.imag > 1e-9
        lam, vec = ev[upper][:n_dof], vec[:, upper][:, :n_dof]
        if prev is None:
            order = np.argsort(lam.imag)
            lam, vec = lam[order], vec[:, order]
            names = _mode_names(system, lam, vec)
            slots = np.arange(len(lam))
        else:
            cost = np.abs(prev[:, None] - lam[None, :])
            cost[~np.isfinite(cost)] = 1e9
            slots, cols = linear_sum_assignment(cost)
            lam = lam[cols]
        freq[k, slots] = lam.imag / (2.0 * math.pi)
        growth[k, slots] = lam.real
        new = np.full(n_dof, np.nan + 0j) if prev is None else prev.copy()
        new[slots] = lam
        prev = new
    try:
        v_c = critical_speed(system, sigma=sigma)
    except RuntimeError:
        v_c = None
    width = len(names) or n_dof
    return Campbell(v_grid, freq[:, :width], growth[:, :width], names or ("?",) * n_dof, v_c)


__all__ = [
    "IM",
    "IX",
    "IY",
    "Campbell",
    "Equilibrium",
    "Model",
    "analyse",
    "campbell",
    "critical_speed",
    "disc_mode",
    "equilibrium",
    "equilibrium_state",
    "jacobian",
    "max_real_part",
    "pad_frequencies_hz",
    "solve_positions",
    "system_of",
    "x_mode",
]
