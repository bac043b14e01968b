"""The finite-difference disc of Section 2.1, coupled to the pads: Eqs. (4a-f), (5), (7).

The annular beam is a periodic ring of p nodes x_j = j dx, dx = L/p (Eq. 7's
continuity is the periodic index j mod p). Eq. (5), dimensionless::

    W_tt + (h^2/L^2) W_xxxx + eta1 W_t + A [2 v W_xt + (v^2 + a) W_xx] + kappa W
        = eta5 [K_en (alpha1 + alpha2) + eta6 sum_i F_i s_i W_x] delta(x - sigma)

with the p boundary springs k of Fig. 4 as the foundation kappa = eta5 p k / L
(k per node over dx), sigma(t) = int v dt the contact position and A = 1 in the
``paper`` frame (Eq. 5 as printed: the load moves *and* the axial terms are
there) or A = 0 in the ``material`` frame (disc-fixed coordinate: the load moves,
no axial terms). See docs/fd.md for what each frame means physically.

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
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from stickslip.model.description.friction import FAST
from stickslip.model.description.params import ParamError, Params
from stickslip.model.integration.rk4 import CH, N_CH
from stickslip.model.integration.simulate import MAX_ABS, BlowUp, Chunk, initial_state
from stickslip.model.systems.reduced import (
    DECEL,
    KERNEL,
    N_PAR,
    S_REF,
    STATE_NAMES,
    T_REF,
    V0,
    disc_motion,
    pack,
    pad_rhs,
)

N_PAD_STATE = 12
W0 = N_PAD_STATE  # first beam node in the state
#: FD pad state index i holds reduced-state index PAD_FROM_REDUCED[i].
PAD_FROM_REDUCED = (0, 1, 2, 3, 4, 5, 7, 8, 9, 10, 11, 12)
FRAMES = {"paper": 1.0, "material": 0.0}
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

#: Hot kernels: compiled once, cached, not inlined at numba level (LLVM decides).
HOT = njit(cache=True, error_model="numpy", fastmath=FAST)


def fd_pack(
    params: Params,
    v0: float | None = None,
    decel: float | None = None,
    t_ref: float = 0.0,
    sigma_ref: float = 0.0,
    frame: str = "paper",
    stencil: str = "consistent",
    coupled: bool = True,
    load: float = 0.0,
    contact: str = "point",
) -> np.ndarray:
    """The pads' `pack` array followed by the FD beam's coefficients (Eqs. 3, 5).

    ``coupled=False`` freezes the pads and drops their forces; ``load`` is a constant
    dimensionless force added at sigma (Sec. 2.1's moving load on its own).
    ``contact`` is ``point`` (Fig. 3's split of a point load) or ``distributed``
    (uniform over the pad length b, Eq. 2's P = int (K_en/L) alpha db).
    """
    if frame not in FRAMES:
        raise ParamError(f"frame={frame!r} is not allowed: frame must be one of {', '.join(FRAMES)}")
    if stencil not in STENCILS:
        raise ParamError(f"stencil={stencil!r} is not allowed: stencil must be one of {', '.join(STENCILS)}")
    if contact not in CONTACTS:
        raise ParamError(f"contact={contact!r} is not allowed: contact must be one of {', '.join(CONTACTS)}")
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


def omega_max(params: Params, frame: str = "paper", stencil: str = "consistent") -> float:
    """The FD beam's largest |eigenvalue| over the grid's modes (undamped, at v0), from the symbols."""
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


def check_step(params: Params, frame: str = "paper", stencil: str = "consistent") -> None:
    """Fail loudly when dt is beyond RK4's stability limit for this grid."""
    w = omega_max(params, frame, stencil)
    if w * params.dt > RK4_LIMIT:
        raise ParamError(
            f"dt={params.dt:g} is too large for the FD disc at p={params.p}: its fastest mode "
            f"(omega ~ {w:.4g}) needs dt <= {RK4_LIMIT / w:.3g} (set dt or a smaller p)"
        )


# --- kernels -----------------------------------------------------------------
@KERNEL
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


@KERNEL
def _hat_integral(u: float, dx: float) -> float:
    """int_{-inf}^{u} of Fig. 3's hat max(0, 1 - |x|/dx): the share of a node in a load spread below u."""
    if u <= -dx:
        return 0.0
    if u >= dx:
        return dx
    if u <= 0.0:
        return 0.5 * (u + dx) * (u + dx) / dx
    return dx - 0.5 * (dx - u) * (dx - u) / dx


@KERNEL
def window_start(sigma: float, dx: float, p: int, half: float) -> tuple[int, float]:
    """First node j0 (mod p) a pad spread over [sigma - half, sigma + half] can touch, and
    sigma's distance from that node (sigma - x_j0 in the unwrapped coordinate)."""
    s = (sigma - half) / dx
    f = math.floor(s)
    j0 = int(f) % p
    if j0 < 0:
        j0 += p
    return j0, (s - f) * dx + half


@KERNEL
def window_weight(u: float, half: float, dx: float) -> float:
    """Weight of a node at distance u = sigma - x_j from the pad centre: the distributed contact.

    A uniform load over [sigma - half, sigma + half] (the pad length b = 2 half), each
    of its elements split onto the nodes by Fig. 3's linear rule: (1/2 half) int hat_j.
    The weights sum to 1 and their first moment is sigma (linear interpolation is exact
    for 1 and x); half -> 0 gives the point split (1 - theta, theta).
    """
    return (_hat_integral(u + half, dx) - _hat_integral(u - half, dx)) / (2.0 * half)


@KERNEL
def wrap(j: int, p: int) -> int:
    """j mod p for -p <= j < 2p (Eq. 7's periodic continuity), without a division."""
    if j < 0:
        return j + p
    if j >= p:
        return j - p
    return j


@KERNEL
def _node_accel(w: np.ndarray, v: np.ndarray, j: int, p: int, a0: float, a1: float, a2: float,
                eta1: float, g1: float) -> float:  # fmt: skip
    """W_tt at node j from its periodic neighbours (Eq. 5's linear part, Eq. 7's wrap)."""
    jm1, jp1, jm2, jp2 = wrap(j - 1, p), wrap(j + 1, p), wrap(j - 2, p), wrap(j + 2, p)
    return a0 * w[j] + a1 * (w[jp1] + w[jm1]) + a2 * (w[jp2] + w[jm2]) - eta1 * v[j] - g1 * (v[jp1] - v[jm1])


@KERNEL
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


@KERNEL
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
        dv[j] = _node_accel(w, v, j, p, a0, a1, a2, eta1, g1)


@HOT
def fd_rhs(t: float, s: np.ndarray, par: np.ndarray, ds: np.ndarray):
    """Eqs. (4a-f) and (5) on the grid: ds/dt of the coupled state s at time t.

    Returns the contact values (P, F, mu, v_r, s, stick) of each pad, pad-major,
    then W under the pads (13 floats, as the reduced model's `derivs`).
    """
    p = int(par[B_P])
    dx = par[B_DX]
    v, vdot, sigma = disc_motion(t, par)
    distributed = par[B_CONTACT] == 1.0
    e, th = load_weights(sigma, dx, p)
    e1, em1, e2 = wrap(e + 1, p), wrap(e - 1, p), wrap(e + 2, p)
    j0, u0 = window_start(sigma, dx, p, par[B_HALF])
    n_win = int(par[B_NWIN])
    if distributed:
        # W and W_x under the pad: window-weighted averages over the pad length
        w, wx = 0.0, 0.0
        for i in range(n_win):
            j = wrap(j0 + i, p)
            wgt = window_weight(u0 - i * dx, par[B_HALF], dx)
            w += wgt * s[W0 + j]
            wx += wgt * (s[W0 + wrap(j + 1, p)] - s[W0 + wrap(j - 1, p)])
        wx *= 0.5 * par[B_INV_DX]
    else:
        w = (1.0 - th) * s[W0 + e] + th * s[W0 + e1]
        # W_x under the pads: the nodal central differences, interpolated with the same weights
        wx = ((1.0 - th) * (s[W0 + e1] - s[W0 + em1]) + th * (s[W0 + e2] - s[W0 + e])) * (0.5 * par[B_INV_DX])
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
    return (
        u[5], u[6], u[7], u[8], u[9], 1.0 if u[10] else 0.0,
        lo[5], lo[6], lo[7], lo[8], lo[9], 1.0 if lo[10] else 0.0,
        w,
    )  # fmt: skip


@HOT
def write_row(
    t: float, s: np.ndarray, par: np.ndarray, phi: np.ndarray, ds: np.ndarray, row: np.ndarray,
    wrow: np.ndarray, wdrow: np.ndarray,
) -> None:  # fmt: skip
    """One trace row in the reduced model's CHANNELS layout (M = projection on Eq. 8) and W, W'."""
    p = int(par[B_P])
    aux = fd_rhs(t, s, par, ds)
    m, md = 0.0, 0.0
    for j in range(p):
        m += phi[j] * s[W0 + j]
        md += phi[j] * s[W0 + p + j]
        wrow[j] = s[W0 + j]
        wdrow[j] = s[W0 + p + j]
    scale = 2.0 * par[B_DX] / par[B_L]  # (2/L) sum phi_j W_j dx
    row[0] = t
    for i in range(6):
        row[1 + i] = s[i]
        row[8 + i] = s[6 + i]
    row[7], row[14] = m * scale, md * scale
    for q in range(6):
        for i in range(2):
            row[15 + 2 * q + i] = aux[6 * i + q]
    v, _, sigma = disc_motion(t, par)
    row[27], row[28], row[29] = v, sigma, aux[12]


@HOT
def rk4_chunk(
    state: np.ndarray, t0: float, step0: int, dt: float, n_steps: int, every: int, par: np.ndarray,
    phi: np.ndarray, out: np.ndarray, wout: np.ndarray, wdout: np.ndarray, max_abs: float,
) -> tuple[int, int, int]:  # fmt: skip
    """Advance ``state`` in place by up to n_steps classical RK4 steps (pads and beam together).

    Rows go to out/wout/wdout after every ``every``-th step counted from step0.
    Stops before a step whose new state is non-finite or sums beyond max_abs;
    returns (steps done, rows written, 1 + index of the largest bad state or 0).
    """
    n = state.size
    y = state.copy()
    acc = np.empty(n)
    tmp = np.empty(n)
    k = np.empty(n)
    half, sixth, third = 0.5 * dt, dt / 6.0, dt / 3.0
    rows = 0
    for step in range(n_steps):
        t = t0 + step * dt
        fd_rhs(t, y, par, k)
        for i in range(n):
            acc[i] = y[i] + sixth * k[i]
            tmp[i] = y[i] + half * k[i]
        fd_rhs(t + half, tmp, par, k)
        for i in range(n):
            acc[i] += third * k[i]
            tmp[i] = y[i] + half * k[i]
        fd_rhs(t + half, tmp, par, k)
        for i in range(n):
            acc[i] += third * k[i]
            tmp[i] = y[i] + dt * k[i]
        fd_rhs(t + dt, tmp, par, k)
        total = 0.0
        for i in range(n):
            acc[i] += sixth * k[i]
            total += abs(acc[i])
        if not total < max_abs:  # catches NaN too
            bad = 0
            for i in range(n):
                if not abs(acc[i]) <= abs(acc[bad]):
                    bad = i
            state[:] = y
            return step, rows, bad + 1
        y, acc = acc, y
        if (step0 + step + 1) % every == 0:
            write_row(t + dt, y, par, phi, k, out[rows], wout[rows], wdout[rows])
            rows += 1
    state[:] = y
    return n_steps, rows, 0


# --- the simulator -------------------------------------------------------------
@dataclass
class FDChunk(Chunk):
    """A `Chunk` of the FD model: the rows plus W and W' at every node for each row."""

    w_field: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))  # (n_rows, p)
    wd_field: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))  # (n_rows, p)


def trial_shape(x: np.ndarray, l: float) -> np.ndarray:
    """Eq. (8)'s trial function sqrt(2)/2 [sin(2 pi x/L) + cos(2 pi x/L)] = sin(2 pi x/L + pi/4)."""
    return np.sin(2.0 * np.pi * x / l + 0.25 * np.pi)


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


class FDSimulator:
    """A run of the FD model with `Simulator`'s interface (advance, set_params, brake, speed, row).

    ``frame``, ``stencil`` and ``contact`` select the variants of Eq. (5) (module docstring);
    ``coupled=False`` with ``load`` runs Sec. 2.1's moving load on its own.
    """

    def __init__(
        self,
        params: Params,
        state: np.ndarray | None = None,
        t: float = 0.0,
        sample_every: int = 100,
        frame: str = "paper",
        stencil: str = "consistent",
        coupled: bool = True,
        load: float = 0.0,
        contact: str = "point",
    ) -> None:
        if sample_every < 1:
            raise ValueError("sample_every must be >= 1")
        self.frame, self.stencil, self.coupled, self.load = frame, stencil, coupled, load
        self.contact = contact
        check_step(params, frame, stencil)
        self.params = params
        self.sample_every = int(sample_every)
        self.p = int(params.p)
        self.x_nodes = np.arange(self.p) * (params.l / self.p)
        self.phi = trial_shape(self.x_nodes, params.l)
        self.t0 = t
        self.steps = 0
        if state is None:
            state = from_reduced(initial_state(params), self.x_nodes, params.l)
        state = np.array(state, dtype=float)
        if state.size == 14:
            state = from_reduced(state, self.x_nodes, params.l)
        if state.size != N_PAD_STATE + 2 * self.p:
            raise ValueError(
                f"state has {state.size} entries: the FD model at p={self.p} needs {12 + 2 * self.p}"
            )
        self.state = state
        self.par = self._pack(params, params.v, params.decel, t, 0.0)

    @property
    def t(self) -> float:
        return self.t0 + self.steps * self.params.dt

    def speed(self) -> tuple[float, float, float]:
        """(v, dv/dt, sigma) now."""
        return disc_motion(self.t, self.par)

    def _pack(self, params: Params, v0: float, decel: float, t_ref: float, sigma_ref: float) -> np.ndarray:
        variant = (self.frame, self.stencil, self.coupled, self.load, self.contact)
        return fd_pack(params, v0, decel, t_ref, sigma_ref, *variant)

    def set_params(self, params: Params, restart_speed: bool = False) -> None:
        """Take new parameters from the next chunk on (as `Simulator.set_params`).

        A new p resamples W and W' onto the new grid.
        """
        check_step(params, self.frame, self.stencil)
        _, _, sigma = self.speed()
        old = self.par
        if params.dt != self.params.dt:
            self.t0, self.steps = self.t, 0
        if int(params.p) != self.p:
            p = int(params.p)
            w, wd = self.state[W0 : W0 + self.p], self.state[W0 + self.p :]
            self.state = np.concatenate([self.state[:W0], resample(w, p), resample(wd, p)])
            self.p = p
            self.x_nodes = np.arange(p) * (params.l / p)
            self.phi = trial_shape(self.x_nodes, params.l)
        self.params = params
        if restart_speed:
            self.par = self._pack(params, params.v, params.decel, self.t, sigma)
        else:
            self.par = self._pack(params, old[V0], old[DECEL], old[T_REF], old[S_REF])

    def brake(self, decel: float) -> None:
        """Start a deceleration ``decel`` from the current speed, now."""
        v, _, sigma = self.speed()
        self.par = self._pack(self.params, v, decel, self.t, sigma)

    def row(self) -> np.ndarray:
        """The trace row of the current state."""
        row, w, wd = np.empty(N_CH), np.empty(self.p), np.empty(self.p)
        write_row(self.t, self.state, self.par, self.phi, np.empty_like(self.state), row, w, wd)
        return row

    def field(self) -> tuple[np.ndarray, np.ndarray]:
        """(W, W') at the nodes now."""
        return self.state[W0 : W0 + self.p].copy(), self.state[W0 + self.p :].copy()

    def advance(self, n_steps: int) -> FDChunk:
        """Run n_steps RK4 steps in one compiled call; raise `BlowUp` on divergence."""
        every = self.sample_every
        n_rows = (self.steps + n_steps) // every - self.steps // every
        out = np.empty((n_rows, N_CH))
        wout, wdout = np.empty((n_rows, self.p)), np.empty((n_rows, self.p))
        done, rows, bad = rk4_chunk(
            self.state, self.t, self.steps, self.params.dt, n_steps, every, self.par, self.phi,
            out, wout, wdout, MAX_ABS,
        )  # fmt: skip
        t_fail = self.t + done * self.params.dt
        self.steps += done
        chunk = FDChunk(out[:rows], self.params, wout[:rows], wdout[:rows])
        if bad:
            name = state_names(self.p)[bad - 1]
            raise BlowUp(
                f"run stopped at t={t_fail:.6g}: state {name} became non-finite or the state exceeded "
                f"{MAX_ABS:g}; the FD disc is unstable here (see docs/fd.md: frame, stencil, dt)",
                chunk,
            )
        return chunk


def rhs_array(t: float, s: np.ndarray, par: np.ndarray) -> np.ndarray:
    """ds/dt as a new array (for scipy's solve_ivp and the tests)."""
    ds = np.empty_like(s)
    fd_rhs(t, s, par, ds)
    return ds


__all__ = [
    "CH",
    "CONTACTS",
    "FRAMES",
    "N_PAD_STATE",
    "STENCILS",
    "W0",
    "FDChunk",
    "FDSimulator",
    "beam_coefficients",
    "check_step",
    "fd_pack",
    "fd_rhs",
    "from_reduced",
    "load_weights",
    "omega_max",
    "rhs_array",
    "rk4_chunk",
    "trial_shape",
    "window_start",
    "window_weight",
]
