"""The FD disc's modal view: ring modes, energy shares, the Eq. (8) part, natural frequencies.

The periodic beam's modes are the sin/cos pairs cos(k_n x), sin(k_n x) with
k_n = 2 pi n / L, n = 0 .. p/2; on the grid they are exact eigenvectors of the
stencils of `stickslip.model.systems.fd`, so the decomposition of the nodal field W_j is a
discrete Fourier transform and the energy splits exactly (Parseval) into
per-mode shares. Everything here takes plain arrays: a field of shape
(n_rows, p) as a chunk's `fields["w"]` holds it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stickslip.model.analysis.differences import central_jacobian
from stickslip.model.analysis.stability import solve_positions
from stickslip.model.description.params import Params
from stickslip.model.systems.fd import (
    B_FRIC,
    B_HALF,
    B_NWIN,
    FRAMES,
    N_PAD_STATE,
    beam_accel,
    beam_coefficients,
    fd_pack,
    fd_rhs,
    position_velocity_indices,
    rhs_array,
    trial_shape,
)
from stickslip.model.systems.fd_grid import load_weights, window_start, window_weight
from stickslip.model.systems.reduced import disc_motion


def mode_numbers(p: int) -> np.ndarray:
    """n = 0 .. p // 2: the ring's mode numbers resolved by p nodes."""
    return np.arange(p // 2 + 1)


def modal_coordinates(w_field: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(a_n, b_n) with W_j = sum_n a_n cos(2 pi n j/p) + b_n sin(2 pi n j/p), for each row.

    Shapes (n_rows, p // 2 + 1); b_0 (and b_{p/2} for even p) are zero.
    """
    w = np.atleast_2d(np.asarray(w_field, dtype=float))
    p = w.shape[1]
    c = np.fft.rfft(w, axis=1) / p
    a, b = 2.0 * c.real, -2.0 * c.imag
    a[:, 0] *= 0.5
    b[:, 0] = 0.0
    if p % 2 == 0:
        a[:, -1] *= 0.5
        b[:, -1] = 0.0
    return a, b


def stiffness_eigenvalues(params: Params) -> np.ndarray:
    """lambda_n of the stationary beam operator (h^2/L^2) D4 + kappa on the grid, n = 0 .. p/2."""
    p, l = int(params.p), params.l
    dx = l / p
    theta = 2.0 * np.pi * mode_numbers(p) / p
    return (params.h / l) ** 2 * ((2.0 - 2.0 * np.cos(theta)) / dx**2) ** 2 + params.groups.kappa


def modal_energy(w_field: np.ndarray, wd_field: np.ndarray, params: Params) -> np.ndarray:
    """Energy of each mode, (n_rows, p // 2 + 1): 1/2 int (W_t^2 + W (b W_xxxx + kappa W)) dx on the grid.

    The shares sum exactly to the discrete beam energy (Parseval).
    """
    a, b = modal_coordinates(w_field)
    ad, bd = modal_coordinates(wd_field)
    p, l = np.atleast_2d(w_field).shape[1], params.l
    weight = np.full(p // 2 + 1, 0.25 * l)  # (1/2)(L/2) for a sin/cos pair
    weight[0] = 0.5 * l
    if p % 2 == 0:
        weight[-1] = 0.5 * l
    lam = stiffness_eigenvalues(params.with_(p=p))
    return weight * (ad**2 + bd**2 + lam * (a**2 + b**2))


def energy_shares(w_field: np.ndarray, wd_field: np.ndarray, params: Params) -> np.ndarray:
    """Share of each mode n in the beam energy averaged over the rows (the window)."""
    e = modal_energy(w_field, wd_field, params).mean(axis=0)
    total = e.sum()
    return e / total if total > 0.0 else e


def trial_projection(w_field: np.ndarray, x_nodes: np.ndarray, l: float) -> np.ndarray:
    """M(t) = (2/L) sum_j phi(x_j) W_j dx: the Galerkin coordinate of Eq. (8) for each row."""
    dx = l / len(x_nodes)
    return (2.0 * dx / l) * np.atleast_2d(w_field) @ trial_shape(np.asarray(x_nodes), l)


def trial_capture(w_field: np.ndarray, x_nodes: np.ndarray, l: float) -> float:
    """Fraction of the mean square of W over the window that M phi (Eq. 8) reproduces."""
    w = np.atleast_2d(w_field)
    phi = trial_shape(np.asarray(x_nodes), l)
    m = trial_projection(w, x_nodes, l)
    total = float(np.sum(w**2))
    return float(np.sum((m[:, None] * phi) ** 2)) / total if total > 0.0 else 0.0


@dataclass(frozen=True)
class ModalReport:
    """The modal view of a window of an FD run."""

    shares: np.ndarray  # energy share of mode n = 0 .. p/2
    first_mode_share: float  # shares[1]
    dominant_mode: int
    trial_capture: float  # mean-square fraction of W in the Eq. (8) trial function
    energy_growth_rate: float  # d ln(E)/dt fitted over the window (E = beam energy)


def modal_report(t: np.ndarray, w_field: np.ndarray, wd_field: np.ndarray, x_nodes: np.ndarray,
                 params: Params) -> ModalReport:  # fmt: skip
    """Energy shares, Eq. (8) capture and energy growth rate over the rows given."""
    shares = energy_shares(w_field, wd_field, params)
    e = modal_energy(w_field, wd_field, params).sum(axis=1)
    keep = e > 0.0
    rate = float(np.polyfit(np.asarray(t)[keep], np.log(e[keep]), 1)[0]) if keep.sum() > 2 else 0.0
    return ModalReport(
        shares=shares,
        first_mode_share=float(shares[1]),
        dominant_mode=int(np.argmax(shares)),
        trial_capture=trial_capture(w_field, x_nodes, params.l),
        energy_growth_rate=rate,
    )


def mode_growth_rates(t: np.ndarray, w_field: np.ndarray, wd_field: np.ndarray, params: Params) -> np.ndarray:
    """d ln(E_n)/dt / 2 (amplitude growth rate) of each mode, fitted over the rows given."""
    e = modal_energy(w_field, wd_field, params)
    logs = np.log(np.maximum(e, 1e-300))
    return 0.5 * np.polyfit(np.asarray(t), logs, 1)[0]


# --- the linear operator and its frequencies ----------------------------------
def dominant_ring_mode(w: np.ndarray) -> np.ndarray:
    """Ring mode number n with the most energy in each (complex) column w of nodal values."""
    p = w.shape[0]
    spec = np.abs(np.fft.fft(w, axis=0)) ** 2
    folded = spec[: p // 2 + 1, :].copy()
    folded[1 : (p + 1) // 2, :] += spec[p - 1 : p // 2 : -1, :]
    return np.argmax(folded, axis=0)


def beam_matrix(params: Params, v: float, vdot: float = 0.0) -> np.ndarray:
    """The FD beam's first-order system matrix A (2p x 2p): d(W, W')/dt = A (W, W'), no pads.

    Built by applying the simulation's own stencil kernel to unit vectors, in the params' variant
    of Eq. (5) (`systems.fd.variant` asks for another).
    """
    p = int(params.p)
    par = fd_pack(params, v0=v, decel=0.0)
    a0, a1, a2, eta1, g1 = beam_coefficients(v, vdot, par)
    a = np.zeros((2 * p, 2 * p))
    a[:p, p:] = np.eye(p)
    zero, unit, dv = np.zeros(p), np.zeros(p), np.zeros(p)
    for j in range(p):
        unit[:] = 0.0
        unit[j] = 1.0
        beam_accel(unit, zero, dv, a0, a1, a2, eta1, g1)
        a[p:, j] = dv
        beam_accel(zero, unit, dv, a0, a1, a2, eta1, g1)
        a[p:, p + j] = dv
    return a


@dataclass(frozen=True)
class BeamModes:
    """Eigenvalues of the FD beam sorted by frequency (upper half plane), with their mode numbers."""

    hz: np.ndarray  # |Im lambda| / 2 pi (cycles per unit dimensionless time)
    growth: np.ndarray  # Re lambda
    mode: np.ndarray  # ring mode number n of each eigenvector


def natural_frequencies(params: Params, v: float) -> BeamModes:
    """The FD beam's natural frequencies and growth rates at speed v (Eq. 5's linear part)."""
    p = int(params.p)
    ev, vec = np.linalg.eig(beam_matrix(params, v, 0.0))
    keep = ev.imag >= -1e-12
    ev, vec = ev[keep], vec[:, keep]
    n = dominant_ring_mode(vec[:p, :])
    order = np.argsort(np.abs(ev.imag))
    return BeamModes(hz=np.abs(ev.imag[order]) / (2 * math.pi), growth=ev.real[order], mode=n[order])


def continuum_frequencies(params: Params, v: float, n: int) -> tuple[float, float]:
    """The continuous ring's two frequencies of mode n (undamped): |v k_n -+ Omega_n| / 2 pi.

    Omega_n^2 = (h^2/L^2) k_n^4 + kappa; in the paper frame the axial terms Doppler-shift
    the pair to v k_n -+ Omega_n, in the material frame both are Omega_n.
    """
    k = 2.0 * math.pi * n / params.l
    om = math.sqrt((params.h / params.l) ** 2 * k**4 + params.groups.kappa)
    shift = FRAMES[params.frame] * v * k
    lo, hi = sorted((abs(shift - om), abs(shift + om)))
    return lo / (2 * math.pi), hi / (2 * math.pi)


def grid_frequencies(params: Params, v: float, n: int) -> tuple[float, float]:
    """The same pair for the FD grid (undamped), from the stencils' symbols; exact for the grid."""
    p, l = int(params.p), params.l
    dx = l / p
    th = 2.0 * math.pi * n / p
    lam = stiffness_eigenvalues(params)[n]
    axial = FRAMES[params.frame]
    s = axial * v * math.sin(th) / dx  # symbol of 2 v D1 / 2
    c2 = (math.sin(th) / dx) ** 2 if params.fd_stencil == "consistent" else (2.0 - 2.0 * math.cos(th)) / dx**2
    disc = s * s - axial * v * v * c2 + lam
    root = math.sqrt(disc) if disc >= 0.0 else 0.0
    lo, hi = sorted((abs(s - root), abs(s + root)))
    return lo / (2 * math.pi), hi / (2 * math.pi)


def reduced_frequency(params: Params, v: float) -> float:
    """Eq. (9)'s disc frequency: sqrt(Omega_1^2 - v^2 k_1^2) / 2 pi (0 if it diverges)."""
    k = 2.0 * math.pi / params.l
    om2 = (params.h / params.l) ** 2 * k**4 + params.groups.kappa - v * v * k * k
    return math.sqrt(om2) / (2 * math.pi) if om2 > 0.0 else 0.0


__all__ = [
    "BeamModes",
    "ModalReport",
    "beam_matrix",
    "contact_weights",
    "continuum_frequencies",
    "energy_shares",
    "follower_coefficient",
    "follower_matrix",
    "follower_rates",
    "grid_frequencies",
    "modal_coordinates",
    "modal_energy",
    "modal_report",
    "mode_growth_rates",
    "mode_numbers",
    "natural_frequencies",
    "reduced_frequency",
    "stiffness_eigenvalues",
    "trial_capture",
    "trial_projection",
]


# --- the coupled system linearised at the relative equilibrium -------------------
@dataclass(frozen=True)
class CoupledModes:
    """Eigen analysis of the coupled FD model, the contact frozen at sigma (as `model.analysis.stability`)."""

    v: float
    sigma: float
    state: np.ndarray  # the relative equilibrium (12 + 2p, velocities zero)
    eigenvalues: np.ndarray  # largest real part first
    vectors: np.ndarray  # columns, same order
    mode: np.ndarray  # dominant ring mode number of each eigenvector's W part
    beam_fraction: np.ndarray  # share of each eigenvector's norm in W, W'


def _frozen_par(params: Params, v: float, sigma: float, friction_term: bool) -> np.ndarray:
    par = fd_pack(params.with_(friction="sgn"), v0=v, decel=0.0, t_ref=0.0, sigma_ref=sigma)
    if not friction_term:
        par[B_FRIC] = 0.0
    return par


def coupled_equilibrium(
    params: Params, v: float, sigma: float = 0.0, friction_term: bool = True
) -> np.ndarray:
    """The FD model's relative equilibrium at speed v with the contact frozen at sigma
    (`stability.solve_positions` from the pads pressed by the preload, the disc flat)."""

    p = int(params.p)
    par = _frozen_par(params, v, sigma, friction_term)
    guess = np.zeros(N_PAD_STATE + 2 * p)
    guess[2], guess[3] = -params.y_static, params.y_static
    positions, velocities = position_velocity_indices(p)
    return solve_positions(rhs_array, par, positions, velocities, guess, f"the FD model at v={v}")


def coupled_modes(params: Params, v: float, sigma: float = 0.0, friction_term: bool = True) -> CoupledModes:
    """Eigenvalues of the coupled FD model (pads + beam) linearised at its relative equilibrium.

    ``friction_term=False`` drops Eq. (5)'s eta6 sum F s W_x load (to show what it does); the
    contact (point or distributed over the pad length b) is params.fd_contact.
    """

    p = int(params.p)
    par = _frozen_par(params, v, sigma, friction_term)
    s0 = coupled_equilibrium(params, v, sigma, friction_term)
    jac = central_jacobian(lambda s: rhs_array(0.0, s, par), s0)
    ev, vec = np.linalg.eig(jac)
    order = np.lexsort((-ev.imag, -ev.real))
    ev, vec = ev[order], vec[:, order]
    w = vec[N_PAD_STATE : N_PAD_STATE + p, :]
    beam = np.linalg.norm(vec[N_PAD_STATE:, :], axis=0) / np.linalg.norm(vec, axis=0)
    return CoupledModes(v, sigma, s0, ev, vec, dominant_ring_mode(w), beam)


# --- the friction-slope (follower) load of Eq. (5), mode by mode -----------------------
def contact_weights(params: Params, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """(nodes, weights) of the FD contact (params.fd_contact) at sigma: Fig. 3's split or the
    pad-length window."""

    p, dx = int(params.p), params.l / int(params.p)
    if params.fd_contact == "point":
        e, th = load_weights(sigma, dx, p)
        return np.array([e, (e + 1) % p]), np.array([1.0 - th, th])
    par = fd_pack(params)
    half, n_win = par[B_HALF], int(par[B_NWIN])
    j0, u0 = window_start(sigma, dx, p, half)
    nodes = (j0 + np.arange(n_win)) % p
    return nodes, np.array([window_weight(u0 - i * dx, half, dx) for i in range(n_win)])


def follower_coefficient(params: Params, v: float, sigma: float = 0.0) -> float:
    """f = eta5 eta6 (F1 s1 + F2 s2) of Eq. (5) at the frozen relative equilibrium (`coupled_equilibrium`)."""

    s0 = coupled_equilibrium(params, v, sigma)
    par = _frozen_par(params, v, sigma, True)
    aux = fd_rhs(s0, par, disc_motion(0.0, par), np.empty_like(s0))
    return float(par[B_FRIC] * (aux[1] * aux[4] + aux[7] * aux[10]))


def follower_matrix(params: Params, v: float, f: float, sigma: float = 0.0) -> np.ndarray:
    """`beam_matrix` plus Eq. (5)'s follower load f W_x(sigma) delta(x - sigma) alone (no pads).

    The load vector is the contact weights / dx, the slope read back with the same
    weights from the central differences, as `systems.fd.fd_rhs` does.
    """
    p, dx = int(params.p), params.l / int(params.p)
    a = beam_matrix(params, v, 0.0)
    nodes, wts = contact_weights(params, sigma)
    read = np.zeros(p)
    for j, wgt in zip(nodes, wts, strict=True):
        read[(j + 1) % p] += wgt / (2.0 * dx)
        read[(j - 1) % p] -= wgt / (2.0 * dx)
    load = np.zeros(p)
    np.add.at(load, nodes, wts / dx)
    a[p:, :p] += f * np.outer(load, read)
    return a


def follower_rates(params: Params, f: float, sigma: float = 0.0) -> np.ndarray:
    """First-order growth rate of each ring mode n = 0 .. p/2 under Eq. (5)'s follower load.

    For the pair e^{+-i k_n x} the load f W_x(sigma) delta(x - sigma) adds i eps_n to one
    wave's stiffness and -i eps_n to the other's, eps_n = f s_n |w_n|^2 / L, where
    s_n = sin(theta_n)/dx is the slope's symbol and w_n = sum_j w_j e^{i k_n x_j} the
    contact's transform (1 for a point on a node, ~ sinc(k_n b/2) for the pad window).
    Where the pair is split (the contact moves relative to the disc, or the gyroscopic
    term splits it) each wave grows or decays at eps_n / (2 Omega_n): returned here. A
    degenerate pair (contact at rest on the disc) gives a nilpotent block and no growth.
    """
    p, l = int(params.p), params.l
    dx = l / p
    n = mode_numbers(p)
    nodes, wts = contact_weights(params, sigma)
    k = 2.0 * np.pi * n / l
    transform = np.exp(1j * np.outer(k, nodes * dx)) @ wts
    slope = np.sin(2.0 * np.pi * n / p) / dx
    omega = np.sqrt(stiffness_eigenvalues(params))
    return f * slope * np.abs(transform) ** 2 / (2.0 * l * omega)
