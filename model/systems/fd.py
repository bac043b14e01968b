"""The finite-difference disc of Section 2.1, coupled to the pads: Eqs. (4a-f), (5), (7).

The annular beam is a periodic ring of p nodes x_j = j dx, dx = L/p (Eq. 7's
continuity is the periodic index j mod p). Eq. (5), dimensionless::

    W_tt + (h^2/L^2) W_xxxx + eta1 W_t + A [2 v W_xt + (v^2 + a) W_xx] + kappa W
        = eta5 [K_en (alpha1 + alpha2) + eta6 sum_i F_i s_i W_x] delta(x - sigma)

with the p boundary springs k of Fig. 4 as the foundation kappa = eta5 p k / L
(k per node over dx), sigma(t) = int v dt the contact position and A = 0 in the
``material`` frame (`Params.frame`, the default: disc-fixed coordinate, the load
moves, no axial terms) or A = 1 in the ``paper`` frame (Eq. 5 as printed: the
load moves *and* the axial terms are there, the motion counted twice). See
docs/fd.md for what each frame means physically.

Space: W_xxxx by the 5-point periodic stencil, W_xt by central differences of
the velocity, W_xx of the axial term by the square of the central first
difference (``consistent``: the discrete (d/dt + v d/dx)^2 stays a perfect
square, so the grid adds no divergence) or the compact 3-point stencil
(``compact``: unstable on the grid for v > 2 sqrt(b)/dx, kept to show it).
The ``point`` contact splits the load between the nodes e, e+1 around sigma by
linear weights (Fig. 3); W and W_x under the pads are read back with the same
weights. The ``distributed`` contact spreads it uniformly over the pad length b
(Table 1), as the paper's P = int (K_en/L) alpha db says: the superposition of
Fig. 3's point splits over [sigma - b/2, sigma + b/2], so the node weights sum
to 1, their first moment is sigma, and b -> 0 gives the point split back. W and
W_x under the pad are read back as the same weighted averages, so the contact
stiffness stays symmetric (`window_weight`).

State layout (length 12 + 2p)::

    [x_u, x_l, y_u, y_l, phi_u, phi_l, x_u', x_l', y_u', y_l', phi_u', phi_l',
     W_0 .. W_{p-1}, W_0' .. W_{p-1}']

i.e. the reduced model's 14-state without M and M' (`PAD_FROM_REDUCED`), then
the beam. Time: the same classical RK4 and the same step dt for pads and beam.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from stickslip.model.description.params import ParamError, Params
from stickslip.model.jit import inline, kernel
from stickslip.model.schemes.rk4 import Ops, make_chunk, make_row
from stickslip.model.systems.fd_grid import load_weights, node_accel, window_start, window_weight, wrap
from stickslip.model.systems.layout import STATE_NAMES, write_channels
from stickslip.model.systems.reduced import FRAMES, N_PAR, disc_motion, pack, pad_rhs

N_PAD_STATE = 12
W0 = N_PAD_STATE  # first beam node in the state
#: FD pad state index i holds reduced-state index PAD_FROM_REDUCED[i].
PAD_FROM_REDUCED = (0, 1, 2, 3, 4, 5, 7, 8, 9, 10, 11, 12)
STENCILS = {"consistent": 0.0, "compact": 1.0}
CONTACTS = {"point": 0.0, "distributed": 1.0}
#: RK4 is stable on the imaginary axis up to |omega dt| = 2 sqrt(2); keep a margin.
RK4_LIMIT = 2.6

# --- the beam's entries, appended to the pads' packed array -----------------
# fmt: off
(
    B_P, B_DX, B_INV_DX, B_BEND, B_KAPPA, B_ETA1, B_AXIAL, B_COMPACT, B_LOAD, B_FRIC, B_L,
    B_PADS, B_FORCE, B_CONTACT, B_HALF, B_NWIN,
) = range(N_PAR, N_PAR + 16)
# fmt: on
N_FPAR = N_PAR + 16


def fd_pack(
    params: Params,
    v0: float | None = None,
    decel: float | None = None,
    t_ref: float = 0.0,
    sigma_ref: float = 0.0,
    coupled: bool = True,
    load: float = 0.0,
) -> np.ndarray:
    """The pads' `pack` array followed by the FD beam's coefficients (Eqs. 3, 5).

    ``coupled=False`` freezes the pads and drops their forces; ``load`` is a constant
    dimensionless force added at sigma (Sec. 2.1's moving load on its own).
    The variant of Eq. (5) is the params' (validated there): ``frame``, ``fd_stencil`` and
    ``fd_contact``, which is ``point`` (Fig. 3's split of a point load) or ``distributed`` (uniform
    over the pad length b, Eq. 2's P = int (K_en/L) alpha db); `variant` asks for another.
    """
    frame, stencil, contact = params.frame, params.fd_stencil, params.fd_contact
    g = params.groups
    p, l = int(params.p), params.l
    dx = l / p
    beam = np.zeros(N_FPAR - N_PAR)
    beam[B_P - N_PAR] = p
    beam[B_DX - N_PAR] = dx
    beam[B_INV_DX - N_PAR] = 1.0 / dx
    beam[B_BEND - N_PAR] = (params.h / l) ** 2 / dx**4
    beam[B_KAPPA - N_PAR] = g.kappa
    beam[B_ETA1 - N_PAR] = g.eta1
    beam[B_AXIAL - N_PAR] = FRAMES[frame]
    beam[B_COMPACT - N_PAR] = STENCILS[stencil]
    beam[B_LOAD - N_PAR] = g.eta5 * params.k_en
    beam[B_FRIC - N_PAR] = g.eta5 * g.eta6
    beam[B_L - N_PAR] = l
    beam[B_PADS - N_PAR] = 1.0 if coupled else 0.0
    beam[B_FORCE - N_PAR] = load
    half = 0.5 * params.b / l  # half the pad length, dimensionless (x = X/L)
    if contact == "distributed" and 2.0 * half + 3.0 * dx >= l:
        raise ParamError(f"b={params.b:g} m: the pad must be shorter than the ring less three cells")
    beam[B_CONTACT - N_PAR] = CONTACTS[contact]
    beam[B_HALF - N_PAR] = half
    beam[B_NWIN - N_PAR] = math.floor(2.0 * half / dx) + 3  # nodes a window can touch
    return np.concatenate([pack(params, v0, decel, t_ref, sigma_ref), beam])


def omega_max(params: Params) -> float:
    """The FD beam's largest |eigenvalue| over the grid's modes (undamped, at v0), from the symbols."""
    frame, stencil = params.frame, params.fd_stencil
    p, l = int(params.p), params.l
    dx = l / p
    th = 2.0 * np.pi * np.arange(p // 2 + 1) / p
    lam = (params.h / l) ** 2 * ((2.0 - 2.0 * np.cos(th)) / dx**2) ** 2 + params.groups.kappa
    axial = FRAMES[frame]
    s = axial * params.v * np.sin(th) / dx
    c2 = (np.sin(th) / dx) ** 2 if stencil == "consistent" else (2.0 - 2.0 * np.cos(th)) / dx**2
    disc = s * s - axial * (params.v**2 + params.decel) * c2 + lam
    root = np.sqrt(np.abs(disc))
    return float(np.max(np.where(disc >= 0.0, np.abs(s) + root, np.hypot(s, root))))


def check_step(params: Params) -> None:
    """Fail loudly when dt is beyond RK4's stability limit for this grid."""
    w = omega_max(params)
    if w * params.dt > RK4_LIMIT:
        raise ParamError(
            f"dt={params.dt:g} is too large for the FD disc at p={params.p}: its fastest mode "
            f"(omega ~ {w:.4g}) needs dt <= {RK4_LIMIT / w:.3g} (set dt or a smaller p)"
        )


# --- kernels -----------------------------------------------------------------
@inline
def beam_coefficients(v: float, vdot: float, par: np.ndarray) -> tuple[float, float, float, float, float]:
    """(a0, a1, a2, eta1, g1): the 5-point stencil of Eq. (5)'s linear terms at speed v."""
    bend, inv_dx = par[B_BEND], par[B_INV_DX]
    c = par[B_AXIAL] * (v * v + vdot)
    g1 = par[B_AXIAL] * v * inv_dx  # 2 v W_xt, central difference of W_t
    a0 = -6.0 * bend - par[B_KAPPA]
    a1 = 4.0 * bend
    a2 = -bend
    if par[B_COMPACT] == 1.0:  # W_xx = (W+ - 2 W + W-)/dx^2
        a0 += 2.0 * c * inv_dx * inv_dx
        a1 -= c * inv_dx * inv_dx
    else:  # W_xx = D1(D1 W) = (W++ - 2 W + W--)/(4 dx^2)
        a0 += 0.5 * c * inv_dx * inv_dx
        a2 -= 0.25 * c * inv_dx * inv_dx
    return a0, a1, a2, par[B_ETA1], g1


@inline
def beam_accel(w: np.ndarray, v: np.ndarray, dv: np.ndarray, a0: float, a1: float, a2: float,
               eta1: float, g1: float) -> None:  # fmt: skip
    """dv = W_tt of Eq. (5)'s linear part on the periodic grid (Eq. 7), without the load."""
    p = w.size
    for j in range(2, p - 2):
        dv[j] = (
            a0 * w[j]
            + a1 * (w[j + 1] + w[j - 1])
            + a2 * (w[j + 2] + w[j - 2])
            - eta1 * v[j]
            - g1 * (v[j + 1] - v[j - 1])
        )
    for j in (0, 1, p - 2, p - 1):
        dv[j] = node_accel(w, v, j, p, a0, a1, a2, eta1, g1)


@inline
def under_pads(s: np.ndarray, par: np.ndarray, e: int, th: float, j0: int, u0: float) -> tuple[float, float]:
    """(W, W_x) under the pads at the contact nodes (e, theta of `load_weights`, j0, u0 of
    `window_start`): Fig. 3's linear split between the nodes e, e + 1 around sigma (the ``point``
    contact; W_x the nodal central differences split the same way), or the window-weighted averages
    over the pad length (``distributed``)."""
    p = int(par[B_P])
    dx = par[B_DX]
    if par[B_CONTACT] == 1.0:
        w, wx = 0.0, 0.0
        for i in range(int(par[B_NWIN])):
            j = wrap(j0 + i, p)
            wgt = window_weight(u0 - i * dx, par[B_HALF], dx)
            w += wgt * s[W0 + j]
            wx += wgt * (s[W0 + wrap(j + 1, p)] - s[W0 + wrap(j - 1, p)])
        return w, wx * (0.5 * par[B_INV_DX])
    e1, em1, e2 = wrap(e + 1, p), wrap(e - 1, p), wrap(e + 2, p)
    w = (1.0 - th) * s[W0 + e] + th * s[W0 + e1]
    wx = ((1.0 - th) * (s[W0 + e1] - s[W0 + em1]) + th * (s[W0 + e2] - s[W0 + e])) * (0.5 * par[B_INV_DX])
    return w, wx


def make_fd_rhs(pad_rhs: Any, key: str) -> Any:
    """`fd_rhs` on the pads' equations ``pad_rhs`` (`reduced.make_equations`), a cached kernel ``key``."""

    @kernel(key)
    def fd_rhs(s: np.ndarray, par: np.ndarray, kin: tuple[float, float, float], ds: np.ndarray):
        """Eqs. (4a-f) and (5) on the grid: ds/dt of the coupled state s, with kin = (v, dv/dt, sigma).

        Writes ds; returns aux, the contact values (P, F, mu, v_r, s, stick) of each pad, pad-major,
        then W under the pads (`layout.N_AUX` floats, as the reduced model's `derivs`). It returns
        no array (an array system's ``rhs`` in `schemes.rk4`): an array returned across a call
        costs a reference-count pair every stage.
        """
        p = int(par[B_P])
        dx = par[B_DX]
        v, vdot, sigma = kin
        distributed = par[B_CONTACT] == 1.0
        e, th = load_weights(sigma, dx, p)
        e1 = wrap(e + 1, p)
        j0, u0 = window_start(sigma, dx, p, par[B_HALF])
        n_win = int(par[B_NWIN])
        w, wx = under_pads(s, par, e, th, j0, u0)
        u = pad_rhs(s[0], s[2], s[4], s[6], s[8], s[10], 1.0, w, v, vdot, par)
        lo = pad_rhs(s[1], s[3], s[5], s[7], s[9], s[11], -1.0, w, v, vdot, par)
        pads = par[B_PADS]
        for i in range(6):
            ds[i] = pads * s[6 + i]
        ds[6], ds[7], ds[8], ds[9], ds[10], ds[11] = (
            pads * u[0],
            pads * lo[0],
            pads * u[1],
            pads * lo[1],
            pads * u[2],
            pads * lo[2],
        )
        for j in range(p):
            ds[W0 + j] = s[W0 + p + j]
        a0, a1, a2, eta1, g1 = beam_coefficients(v, vdot, par)
        beam_accel(s[W0 : W0 + p], s[W0 + p : W0 + 2 * p], ds[W0 + p : W0 + 2 * p], a0, a1, a2, eta1, g1)
        # Eq. (5)'s load, per unit length: divided by dx, split (1 - theta, theta) or over the pad
        pad_load = par[B_LOAD] * (u[3] + lo[3]) + par[B_FRIC] * (u[6] * u[9] + lo[6] * lo[9]) * wx
        q = (pads * pad_load + par[B_FORCE]) * par[B_INV_DX]
        if distributed:
            for i in range(n_win):
                ds[W0 + p + wrap(j0 + i, p)] += window_weight(u0 - i * dx, par[B_HALF], dx) * q
        else:
            ds[W0 + p + e] += (1.0 - th) * q
            ds[W0 + p + e1] += th * q
        aux = (
            u[5], u[6], u[7], u[8], u[9], 1.0 if u[10] else 0.0,
            lo[5], lo[6], lo[7], lo[8], lo[9], 1.0 if lo[10] else 0.0,
            w,
        )  # fmt: skip
        return aux

    return fd_rhs


fd_rhs = make_fd_rhs(pad_rhs, "fd.contact_rhs")


# --- what the integrator needs of this system: an array state, work arrays ----------
@inline
def axpy(y: np.ndarray, h: float, k: np.ndarray, out: np.ndarray) -> np.ndarray:
    """out = y + h k (out may be y)."""
    for i in range(y.size):
        out[i] = y[i] + h * k[i]
    return out


@inline
def stage(y: np.ndarray, acc: np.ndarray, k: np.ndarray, b_dt: float, a_dt: float, out: np.ndarray,
          yi: np.ndarray) -> None:  # fmt: skip
    """acc + b_dt k into out and y + a_dt k into yi, in one pass (acc may be y or out)."""
    for i in range(y.size):
        out[i] = acc[i] + b_dt * k[i]
        yi[i] = y[i] + a_dt * k[i]


@inline
def finish(acc: np.ndarray, h: float, k: np.ndarray, ws) -> None:  # type: ignore[no-untyped-def]
    """The step's last accumulation acc += h k, with sum |y| of the result kept in ws[2][0] for
    `first_bad` (one pass over the state instead of two)."""
    total = 0.0
    for i in range(acc.size):
        acc[i] += h * k[i]
        total += abs(acc[i])
    ws[2][0] = total


@inline
def workspace(state: np.ndarray):  # type: ignore[no-untyped-def]
    """(ws, spare): the fixed work arrays (k, the stage state, sum |y| of the new state) and the
    array the next state is accumulated in."""
    n = state.size
    return (np.empty(n), np.empty(n), np.zeros(1)), np.empty(n)


@inline
def load(state: np.ndarray, ws) -> np.ndarray:  # type: ignore[no-untyped-def]
    return state.copy()


@inline
def store(y: np.ndarray, state: np.ndarray) -> None:
    state[:] = y


@inline
def accept(y: np.ndarray, new: np.ndarray, spare: np.ndarray):  # type: ignore[no-untyped-def]
    """The new state (built in ``spare``); the old state's storage becomes the next spare."""
    return new, y


@inline
def first_bad(y: np.ndarray, max_abs: float, ws) -> int:  # type: ignore[no-untyped-def]
    """-1 while sum |y| (kept by `finish`) < max_abs; else the index of the largest (or a
    non-finite) entry."""
    if ws[2][0] < max_abs:  # catches NaN too
        return -1
    bad = 0
    for i in range(y.size):
        if not abs(y[i]) <= abs(y[bad]):
            bad = i
    return bad


@inline
def write_row(t, y, par, kin, row, fields_row, ws) -> None:  # type: ignore[no-untyped-def]
    """One trace row (`layout.CHANNELS`; M is the projection (2/L) sum phi_j W_j dx on Eq. 8's
    trial function phi) and the fields W, W' at the nodes."""
    p = int(par[B_P])
    aux = fd_rhs(y, par, kin, ws[0])
    m, md = 0.0, 0.0
    k = 2.0 * math.pi / p
    for j in range(p):
        phi = math.sin(k * j + 0.25 * math.pi)  # sin(2 pi x_j / L + pi/4), x_j = j L / p
        m += phi * y[W0 + j]
        md += phi * y[W0 + p + j]
        fields_row[j] = y[W0 + j]
        fields_row[p + j] = y[W0 + p + j]
    scale = 2.0 * par[B_DX] / par[B_L]
    s14 = (y[0], y[1], y[2], y[3], y[4], y[5], m * scale, y[6], y[7], y[8], y[9], y[10], y[11], md * scale)
    write_channels(row, t, s14, aux, kin[0], kin[2])


OPS = Ops(
    clock=disc_motion, rhs=fd_rhs, axpy=axpy, workspace=workspace, load=load, store=store,
    accept=accept, first_bad=first_bad, write_row=write_row, stage=stage, finish=finish,
)  # fmt: skip
#: The compiled RK4 chunk and row writer of the FD disc (`schemes.rk4`).
chunk = make_chunk(OPS, "fd.chunk")
row = make_row(OPS, "fd.row")


def trial_shape(x: np.ndarray, l: float) -> np.ndarray:
    """Eq. (8)'s trial function sqrt(2)/2 [sin(2 pi x/L) + cos(2 pi x/L)] = sin(2 pi x/L + pi/4)."""
    return np.sin(2.0 * np.pi * x / l + 0.25 * np.pi)


def position_velocity_indices(p: int) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """(positions, velocities) of the FD state: the pads' x, y, phi and the nodes' W, then their rates."""
    n_pad = N_PAD_STATE // 2
    return (*range(n_pad), *range(W0, W0 + p)), (*range(n_pad, N_PAD_STATE), *range(W0 + p, W0 + 2 * p))


def state_names(p: int) -> tuple[str, ...]:
    """Names of the FD state entries (layout in the module docstring)."""
    pads = tuple(STATE_NAMES[i] for i in PAD_FROM_REDUCED)
    return pads + tuple(f"W[{j}]" for j in range(p)) + tuple(f"Wd[{j}]" for j in range(p))


def from_reduced(state14: np.ndarray, x_nodes: np.ndarray, l: float) -> np.ndarray:
    """An FD state from a reduced 14-state: the pads as they are, W = M phi, W' = M' phi (Eq. 8)."""
    phi = trial_shape(x_nodes, l)
    return np.concatenate(
        [np.asarray(state14, float)[list(PAD_FROM_REDUCED)], state14[6] * phi, state14[13] * phi]
    )


def resample(field_: np.ndarray, p_new: int) -> np.ndarray:
    """A periodic nodal field on p_new nodes (Fourier interpolation, the ring's own basis)."""
    p_old = field_.size
    if p_old == p_new:
        return field_.copy()
    c = np.fft.rfft(field_) / p_old
    n = min(c.size, p_new // 2 + 1)
    c_new = np.zeros(p_new // 2 + 1, dtype=complex)
    c_new[:n] = c[:n]
    return np.fft.irfft(c_new * p_new, n=p_new)


def variant(params: Params, frame: str | None = None, stencil: str | None = None,
            contact: str | None = None) -> Params:  # fmt: skip
    """``params`` for the FD disc (model = fd) with the given variant of Eq. (5) (None: keep params')."""
    keys = (("frame", frame), ("fd_stencil", stencil), ("fd_contact", contact))
    return params.with_(model="fd", **{k: v for k, v in keys if v is not None})


def rhs_array(t: float, s: np.ndarray, par: np.ndarray) -> np.ndarray:
    """ds/dt as a new array (for scipy's solve_ivp and the tests)."""
    ds = np.empty_like(s)
    fd_rhs(s, par, disc_motion(t, par), ds)
    return ds


__all__ = [
    "CONTACTS", "FRAMES", "N_PAD_STATE", "OPS", "STENCILS", "W0", "beam_coefficients", "check_step", "chunk",
    "fd_pack", "fd_rhs", "from_reduced", "make_fd_rhs", "omega_max", "position_velocity_indices", "resample",
    "rhs_array", "row", "state_names", "trial_shape", "under_pads", "variant",
]  # fmt: skip
