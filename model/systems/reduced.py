"""The reduced 7-DOF model: Eqs. (4a-f) for the pads and Eq. (9) for the disc.

The state is the 14 entries of `layout` (pads an axis of length 2, side sign +1, -1);
Eqs. (4a-c) and (4d-f) are written once, in `pad_rhs`. The parameters travel to the
kernels as one flat float64 array built by `pack`: the coefficients of each equation
already divided by its mass, so the kernels do no divisions.

The equations are built by `make_equations` from the elementary functions they use
(Eq. 6's Stribeck law, the sign law, the sine and cosine of the tilt and of the contact
angle): libm's here (`EQUATIONS`), vectorisable polynomials in the ensemble's lanes.
`OPS` is what the one integrator (`schemes.rk4`) needs of this system: the state is
a 14-tuple that stays in registers.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import SimpleNamespace

import numpy as np

from stickslip.model.description.friction import LAW_CODES, STICK, sign_value, stribeck_mu
from stickslip.model.description.params import Params
from stickslip.model.jit import inline, kernel
from stickslip.model.schemes.rk4 import Ops, make_chunk, make_row
from stickslip.model.systems.layout import (
    IM,
    IPHI,
    IX,
    IY,
    N_AUX,
    N_DOF,
    N_PAD,
    N_STATE,
    PAD_NAMES,
    PAD_SUFFIX,
    STATE_NAMES,
    write_channels,
)

DISC_CODES = {"paper": 0, "literal": 1}
#: The disc's frame (`Params.frame`): the factor on the axial terms of Eqs. (5) and (9).
#: ``material``: pads moving over a disc at rest, sigma = int v dt and no axial terms;
#: ``paper``: Eqs. (5), (9) as printed, sigma moves and -4 pi^2 (v^2 + a) stays (docs/model.md).
FRAMES = {"material": 0.0, "paper": 1.0}

# --- the packed parameter array: one index per entry -------------------------
# fmt: off
(
    # Eq. (4a)/(4d), divided by M eta0
    X_K, X_C, X_P, X_T, X_TF,
    # Eq. (4b)/(4e), divided by M eta0
    Y_K, Y_DELTA, Y_C, Y_P, Y_T, Y_TF,
    # Eq. (4c)/(4f), divided by I_s eta0
    PH_K, PH_C, PH_X, PH_F,
    # Eq. (6) and the sign law
    F_S, F_C, INV_VS, EXPO, LAW, EPS, V_STICK, INV_TAU,
    # Eq. (9), divided by L/2, with the flexible boundary
    D_ETA1, D_K0, D_V, D_F, D_A, LITERAL, LENGTH, KEN,
    # the speed law v(t) = v0 + a (t - t_ref), sigma(t_ref) = sigma_ref
    V0, DECEL, T_REF, S_REF,
) = range(35)
# fmt: on
N_PAR = 35


def pack(
    params: Params,
    v0: float | None = None,
    decel: float | None = None,
    t_ref: float = 0.0,
    sigma_ref: float = 0.0,
) -> np.ndarray:
    """Flatten `params` (and the speed law anchored at t_ref) for the kernels."""
    g = params.groups
    m_eta0, is_eta0, sq, l, h = params.m * g.eta0, params.i_s * g.eta0, g.sqrt_eta0, params.l, params.h
    kt1, kt2 = params.k_t1, params.k_t2
    par = np.zeros(N_PAR)
    par[X_K] = params.k_x / m_eta0
    par[X_C] = params.c_x * sq / m_eta0
    par[X_P] = g.eta6 / m_eta0
    par[X_T] = kt2 / m_eta0
    par[X_TF] = kt2 * g.eta6 / (kt1 * m_eta0)
    par[Y_K] = params.k_y / m_eta0
    par[Y_DELTA] = params.delta
    par[Y_C] = params.c_y * sq / m_eta0
    par[Y_P] = 1.0 / m_eta0
    par[Y_T] = kt2 / (g.eta6 * m_eta0)
    par[Y_TF] = kt2 / (kt1 * m_eta0)
    par[PH_K] = params.k_s / is_eta0
    par[PH_C] = params.c_s * sq / is_eta0
    par[PH_X] = 0.5 * params.q * kt2 * l / is_eta0
    par[PH_F] = 0.5 * params.q * kt2 * h / (kt1 * is_eta0)
    par[F_S], par[F_C] = params.f_s, params.f_c
    par[INV_VS], par[EXPO] = 1.0 / params.v_s, params.stribeck_exp
    par[LAW] = LAW_CODES[params.friction]
    par[EPS], par[V_STICK], par[INV_TAU] = params.eps, params.v_stick, 1.0 / params.stick_tau
    literal = params.disc == "literal"
    par[D_ETA1] = g.eta1
    par[D_K0] = (2.0 / l) * (h * h / (2.0 * l)) * (2.0 * math.pi / l) ** 4 + (0.0 if literal else g.kappa)
    axial = 1.0 if literal else FRAMES[params.frame]  # literal: Eq. (9) exactly as printed
    par[D_V] = axial * (2.0 / l) * 2.0 * math.pi**2 / l  # 0 in the material frame
    par[D_F] = (2.0 / l) * g.eta5 * g.eta6 * math.pi / l
    par[D_A] = (2.0 / l) * g.eta5 * params.k_en
    par[LITERAL] = 1.0 if literal else 0.0
    par[LENGTH] = l
    par[KEN] = params.k_en
    par[V0] = params.v if v0 is None else v0
    par[DECEL] = params.decel if decel is None else decel
    par[T_REF], par[S_REF] = t_ref, sigma_ref
    return par


@inline
def disc_motion(t: float, par: np.ndarray) -> tuple[float, float, float]:
    """Speed v, acceleration dv/dt and contact position sigma = int v dt.

    v(t) = v0 + a (t - t_ref), held at 0 once the disc has stopped.
    """
    v0, a, tau = par[V0], par[DECEL], t - par[T_REF]
    if a < 0.0:
        t_stop = -v0 / a
        if tau >= t_stop:
            return 0.0, 0.0, par[S_REF] + 0.5 * v0 * t_stop
    return v0 + a * tau, a, par[S_REF] + v0 * tau + 0.5 * a * tau * tau


@inline
def sincos_small(a: float) -> tuple[float, float]:
    """(sin a, cos a): Taylor series (error < 1e-16) for |a| < 0.1, the pads' tilt; libm beyond."""
    if abs(a) < 0.1:
        a2 = a * a
        sn = a * (1.0 - a2 / 6.0 * (1.0 - a2 / 20.0 * (1.0 - a2 / 42.0 * (1.0 - a2 / 72.0))))
        cs = 1.0 - a2 / 2.0 * (1.0 - a2 / 12.0 * (1.0 - a2 / 30.0 * (1.0 - a2 / 56.0 * (1.0 - a2 / 90.0))))
        return sn, cs
    return math.sin(a), math.cos(a)


@inline
def libm_sincos(a: float) -> tuple[float, float]:
    return math.sin(a), math.cos(a)


@inline
def law_code(par: np.ndarray, side: float) -> float:
    """The sign law's code (`friction.LAW_CODES`) of the pad on ``side``: par[LAW], both pads."""
    return par[LAW]


def make_equations(
    mu_law: Callable[..., float] = stribeck_mu,
    sign_law: Callable[..., tuple[float, bool]] = sign_value,
    sincos_tilt: Callable[[float], tuple[float, float]] = sincos_small,
    sincos: Callable[[float], tuple[float, float]] = libm_sincos,
    pad_law: Callable[[np.ndarray, float], float] | None = None,
) -> SimpleNamespace:
    """Eqs. (4a-f), (6), (8), (9) built on the given elementary functions: a namespace of the
    helpers ``kinematics``, ``pad_rhs`` and ``derivs``, which is also ``rhs``: the integrator's
    form (no wrapper: each level numba inlines copies the IR below it again). ``pad_law(par, side)``
    gives the sign law's code for one pad (default `law_code`, par[LAW] for both; the event-driven
    integrator freezes each pad's mode of the stick law this way, `integration.modes`)."""
    pad_law = law_code if pad_law is None else pad_law

    @inline
    def kinematics(t: float, par: np.ndarray) -> tuple[float, float, float, float]:
        """(v, dv/dt, shape, wave) at time t.

        shape = sin(2 pi sigma/L + pi/4) is Eq. (8)'s trial function under the pads;
        wave = sin(4 pi sigma/L + pi/2) = 2 sin(.) cos(.) is the factor of Eq. (9)'s
        friction term; both from one angle.
        """
        v, vdot, sigma = disc_motion(t, par)
        angle = 2.0 * math.pi * sigma / par[LENGTH] + 0.25 * math.pi
        sn, cs = sincos(angle)
        return v, vdot, sn, 2.0 * sn * cs

    @inline
    def pad_rhs(
        x: float,
        y: float,
        ph: float,
        xd: float,
        yd: float,
        phd: float,
        side: float,
        w: float,
        v: float,
        vdot: float,
        par: np.ndarray,
    ):
        """Eqs. (4a-c) for the upper pad (side = +1) and (4d-f) for the lower (side = -1).

        Returns (x'', y'', phi'', alpha, gap, P, F, mu, v_r, s, stuck): alpha is
        min(0, y - W) for the upper pad and max(0, y - W) for the lower, gap = y - W.
        """
        gap = y - w
        alpha = side * min(0.0, side * gap)
        p_bar = par[KEN] * alpha  # P = int_0^L (K_en / L) alpha db = K_en alpha
        v_r = v - xd
        mu = mu_law(v_r, par[F_S], par[F_C], par[INV_VS], par[EXPO])
        f_bar = mu * abs(p_bar)
        sph, cph = sincos_tilt(ph)
        a_x = -par[X_K] * x - par[X_C] * xd - par[X_P] * p_bar * sph
        b_x = (-par[X_T] * x + par[X_TF] * f_bar) * cph  # the term carrying sgn(v - x')
        s_req = 0.0
        law = pad_law(par, side)
        if law == STICK and b_x != 0.0:
            s_req = (vdot + v_r * par[INV_TAU] - a_x) / b_x
        sgn, stuck = sign_law(v_r, int(law), par[EPS], par[V_STICK], s_req)
        xdd = a_x + b_x * sgn
        ydd = (
            -par[Y_K] * (y + side * par[Y_DELTA])
            - par[Y_C] * yd
            - par[Y_P] * p_bar * cph
            - (par[Y_T] * x - par[Y_TF] * f_bar) * sgn * sph
        )
        phdd = -par[PH_K] * ph - par[PH_C] * phd - par[PH_X] * x + par[PH_F] * f_bar
        return xdd, ydd, phdd, alpha, gap, p_bar, f_bar, mu, v_r, sgn, stuck

    @inline
    def derivs(s, par: np.ndarray, kin, k_out=None):
        """Eqs. (4a-f) and (9): the time derivative of the state tuple ``s``.

        ``kin`` = (v, dv/dt, shape, wave) from `kinematics`. Returns (ds, aux) with
        aux = (P, F, mu, v_r, s, stick) of each pad, pad-major, then W under the pads.
        ``k_out`` (the integrator's work array) is unused: the state is a tuple.
        """
        v, vdot, shape, wave = kin
        w = s[IM] * shape
        u = pad_rhs(s[0], s[2], s[4], s[7], s[9], s[11], 1.0, w, v, vdot, par)
        lo = pad_rhs(s[1], s[3], s[5], s[8], s[10], s[12], -1.0, w, v, vdot, par)
        if par[LITERAL] == 1.0:  # Eq. (9) as printed: alpha_02 = min(y_2 - W, 0)
            alpha_sum = min(0.0, u[4]) + min(0.0, lo[4])
        else:
            alpha_sum = u[3] + lo[3]
        friction_sum = u[6] * u[9] + lo[6] * lo[9]
        # Eq. (9) divided by L/2, with the flexible boundary of Sec. 2.1 in D_K0
        mdd = (
            -par[D_ETA1] * s[13]
            - (par[D_K0] - par[D_V] * (v * v + vdot)) * s[IM]
            + par[D_F] * friction_sum * wave * s[IM]
            + par[D_A] * shape * alpha_sum
        )
        ds = (s[7], s[8], s[9], s[10], s[11], s[12], s[13], u[0], lo[0], u[1], lo[1], u[2], lo[2], mdd)
        aux = (
            u[5],
            u[6],
            u[7],
            u[8],
            u[9],
            1.0 if u[10] else 0.0,
            lo[5],
            lo[6],
            lo[7],
            lo[8],
            lo[9],
            1.0 if lo[10] else 0.0,
            w,
        )
        return ds, aux

    return SimpleNamespace(kinematics=kinematics, pad_rhs=pad_rhs, derivs=derivs, rhs=derivs)


#: The equations with libm's elementary functions (the single-run path).
EQUATIONS = make_equations()
kinematics, pad_rhs, derivs = EQUATIONS.kinematics, EQUATIONS.pad_rhs, EQUATIONS.derivs


# --- what the integrator needs of this system: a 14-tuple state ---------------
@inline
def axpy(s, h: float, k, out):  # type: ignore[no-untyped-def]
    """s + h k for 14-tuples (kept as a tuple so it stays in registers); ``out`` is unused."""
    return (
        s[0] + h * k[0], s[1] + h * k[1], s[2] + h * k[2], s[3] + h * k[3], s[4] + h * k[4],
        s[5] + h * k[5], s[6] + h * k[6], s[7] + h * k[7], s[8] + h * k[8], s[9] + h * k[9],
        s[10] + h * k[10], s[11] + h * k[11], s[12] + h * k[12], s[13] + h * k[13],
    )  # fmt: skip


@inline
def as_tuple(a: np.ndarray, ws=None):  # type: ignore[no-untyped-def]
    """A 14-array as a 14-tuple."""
    return (a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9], a[10], a[11], a[12], a[13])


@inline
def no_workspace(state: np.ndarray):  # type: ignore[no-untyped-def]
    """The tuple state needs no work arrays: empty ones keep the step's signature (ws, spare)."""
    e = np.empty(0)
    return (e, e, e), e


@inline
def store(s, state: np.ndarray) -> None:  # type: ignore[no-untyped-def]
    for i in range(N_STATE):
        state[i] = s[i]


@inline
def accept(s, new, spare):  # type: ignore[no-untyped-def]
    return new, spare


@inline
def first_bad(s, max_abs: float, ws) -> int:  # type: ignore[no-untyped-def]
    """The first entry that is non-finite or beyond max_abs, or -1."""
    for j in range(N_STATE):
        if not abs(s[j]) < max_abs:  # catches NaN too
            return j
    return -1


@inline
def write_row(t, s, par, kin, row, fields_row, ws) -> None:  # type: ignore[no-untyped-def]
    """One trace row (`layout.CHANNELS`); the reduced model has no fields."""
    aux = derivs(s, par, kin)[1]
    v, _, sigma = disc_motion(t, par)
    write_channels(row, t, s, aux, v, sigma)


OPS = Ops(
    clock=kinematics, rhs=EQUATIONS.rhs, axpy=axpy, workspace=no_workspace, load=as_tuple, store=store,
    accept=accept, first_bad=first_bad, write_row=write_row,
)  # fmt: skip
#: The compiled RK4 chunk and row writer of the reduced model (`schemes.rk4`).
chunk = make_chunk(OPS, "reduced.chunk")
row = make_row(OPS, "reduced.row")


@kernel("reduced.rhs")
def rhs(t: float, s: np.ndarray, par: np.ndarray, ds: np.ndarray, aux: np.ndarray) -> None:
    """Array form of `derivs` at time t: ds/dt into ``ds``, the contact values into ``aux``."""
    d, a = derivs(as_tuple(s), par, kinematics(t, par))
    for j in range(N_STATE):
        ds[j] = d[j]
    for j in range(N_AUX):
        aux[j] = a[j]


def field(t: float, state: np.ndarray, par: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`rhs` with its outputs returned: (ds/dt, the contact values aux) at time t (Eqs. 4, 9)."""
    ds, aux = np.empty(N_STATE), np.empty(N_AUX)
    rhs(t, np.ascontiguousarray(state, dtype=float), par, ds, aux)
    return ds, aux


__all__ = [
    "EQUATIONS",
    "IM",
    "IPHI",
    "IX",
    "IY",
    "N_AUX",
    "N_DOF",
    "N_PAD",
    "N_STATE",
    "OPS",
    "PAD_NAMES",
    "PAD_SUFFIX",
    "STATE_NAMES",
    "chunk",
    "derivs",
    "disc_motion",
    "field",
    "kinematics",
    "make_equations",
    "pack",
    "pad_rhs",
    "rhs",
    "row",
]  # fmt: skip
