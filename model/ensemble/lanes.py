"""The ensemble kernel: many runs (parameter points) advanced together, structure of arrays.

Lane j of every array is one run: ``state[:, j]`` its 14 states, ``par[:, j]`` its
packed parameters (`stickslip.model.systems.reduced.pack`). One step of a block of lanes (the RK4
step, the acceptance test and the statistics) is one loop over its lanes that LLVM
vectorises (8 lanes per AVX-512 instruction); blocks run in parallel (``prange``).
The equations are the lead's own: `pad_rhs`, `derivs` (Eqs. 4a-f, 9), `kinematics`
and `rk4_step` are recompiled here from their Python source with only the
elementary functions swapped for the polynomial ones below (libm calls stop the
vectoriser); Eq. (6) and the sign law get branch-free twins. After the transient every lane collects, in the
kernel, its Fig. 8 samples (x_u where dx_u/dt = 0), min/max of x_u, its stick
time and the two half-window amplitudes; `summarize_lanes` turns those into
amplitude, stick fraction, dominant frequency, growth rate and regime.
"""

from __future__ import annotations

import math
import types as types_mod
from dataclasses import dataclass

import numpy as np
from llvmlite import ir as llvm_ir
from numba import get_num_threads, njit, prange, set_num_threads
from numba.core import types
from numba.extending import intrinsic

from stickslip.model.analysis.regime import STEADY_AMPLITUDE, STICK_FRACTION_MIN
from stickslip.model.description.friction import FAST, STICK, TANH, make_sign_law
from stickslip.model.integration.rk4 import make_step
from stickslip.model.jit import kernel
from stickslip.model.systems import reduced
from stickslip.model.systems.layout import CH, N_CH
from stickslip.model.systems.reduced import EXPO, LAW, N_PAR, N_STATE, make_equations

#: Lanes per parallel block; runs are padded to a multiple of it (8 doubles = one AVX-512 vector).
BLOCK = 16
#: Fig. 8 samples kept per lane (the last ones of the record window).
RING = 128
#: A lane stops (status "blowup") when a state leaves (-MAX_ABS, MAX_ABS) or is not finite.
MAX_ABS = 1e8

# --- per-lane accumulators: rows of ``acc`` -------------------------------------
# fmt: off
(
    A_ALIVE, A_FAIL_STEP, A_XMIN, A_XMAX, A_XMIN1, A_XMAX1, A_XMIN2, A_XMAX2,
    A_STICK, A_NREC, A_NSAMP, A_PREV_X, A_PREV_XD,
) = range(13)
# fmt: on
N_ACC = 13


# --- vectorisable elementary functions (libm calls stop LLVM's loop vectoriser) ---
#: How the helpers are compiled: inlined into the cached kernels, so never cached themselves.
VEC = njit(inline="always", error_model="numpy", fastmath=FAST)


@intrinsic
def _as_float(typingctx, bits):
    """Reinterpret an int64 as the float64 with the same bits."""

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], llvm_ir.DoubleType())

    return types.float64(types.int64), codegen


@intrinsic
def _as_int(typingctx, x):
    """Reinterpret a float64 as the int64 with the same bits."""

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], llvm_ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def _wide_vectors(typingctx):
    """Mark the calling kernel "prefer-vector-width"="512": LLVM's default for AVX-512 CPUs is 256."""

    def codegen(context, builder, signature, args):
        set.add(builder.function.attributes, '"prefer-vector-width"="512"')  # llvmlite knows no such name
        return context.get_dummy_value()

    return types.none(), codegen


_LN2_HI, _LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10  # fdlibm's split of ln 2
_INV_LN2 = 1.0 / math.log(2.0)
_SHIFTER = 1.5 * 2.0**52  # x + _SHIFTER - _SHIFTER rounds x to an integer (|x| < 2**51)
# pi/2 in three 33-bit parts (fdlibm): k * part is exact for |k| < 2**20
_PIO2_1, _PIO2_2, _PIO2_3 = 1.57079632673412561417e00, 6.07710050630396597660e-11, 2.02226624871116645580e-21
_TWO_OVER_PI = 2.0 / math.pi
# fdlibm's kernel polynomials for sin and cos on [-pi/4, pi/4] (error < 2**-58)
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
_E = tuple(1.0 / math.factorial(n) for n in range(18))  # Taylor coefficients of exp
_L = tuple(1.0 / (2 * n + 1) for n in range(12))  # of atanh(f) / f in f**2


@VEC
def exp_poly(x: float) -> float:
    """e**x: 2**k e**r with |r| <= ln2/2, Taylor to r**13 by Estrin's scheme (~1 ulp); 0 below -708."""
    xc = min(max(x, -708.0), 708.0)
    k = np.floor(xc * _INV_LN2 + 0.5)
    r = (xc - k * _LN2_HI) - k * _LN2_LO
    r2 = r * r
    r4 = r2 * r2
    a0, a1, a2, a3 = 1.0 + r, _E[2] + _E[3] * r, _E[4] + _E[5] * r, _E[6] + _E[7] * r
    a4, a5, a6 = _E[8] + _E[9] * r, _E[10] + _E[11] * r, _E[12] + _E[13] * r
    p = ((a0 + a1 * r2) + (a2 + a3 * r2) * r4) + ((a4 + a5 * r2) + a6 * r4) * (r4 * r4)  # Estrin
    e = p * _as_float((np.int64(k) + 1023) << 52)
    return e if x >= -708.0 else 0.0


@VEC
def exp_neg_poly(x: float) -> float:
    """e**x for x <= 0 (Eq. 6's Stribeck factor): 2**k e**r with k rounded by the 1.5 * 2**52
    shifter (no floor, no float-to-int conversion), Taylor to r**12; e**-40 (4e-18) below -40."""
    xc = max(x, -40.0)
    t = xc * _INV_LN2 + _SHIFTER  # the nearest integer k to xc / ln 2 sits in t's low mantissa bits
    k = t - _SHIFTER
    r = (xc - k * _LN2_HI) - k * _LN2_LO
    r2 = r * r
    r4 = r2 * r2
    a0, a1, a2, a3 = 1.0 + r, _E[2] + _E[3] * r, _E[4] + _E[5] * r, _E[6] + _E[7] * r
    a4, a5, a6 = _E[8] + _E[9] * r, _E[10] + _E[11] * r, _E[12]
    p = ((a0 + a1 * r2) + (a2 + a3 * r2) * r4) + ((a4 + a5 * r2) + a6 * r4) * (r4 * r4)  # Estrin
    return p * _as_float((_as_int(t) + 1023) << 52)  # k + 1023 in [965, 1023]: the exponent of 2**k


@VEC
def expm1_poly(x: float) -> float:
    """e**x - 1 for x <= 0: Taylor to x**17 on (-ln 2, 0], exp_poly(x) - 1 beyond."""
    p = _E[17]
    p = p * x + _E[16]
    p = p * x + _E[15]
    p = p * x + _E[14]
    p = p * x + _E[13]
    p = p * x + _E[12]
    p = p * x + _E[11]
    p = p * x + _E[10]
    p = p * x + _E[9]
    p = p * x + _E[8]
    p = p * x + _E[7]
    p = p * x + _E[6]
    p = p * x + _E[5]
    p = p * x + _E[4]
    p = p * x + _E[3]
    p = p * x + _E[2]
    p = p * x + _E[1]
    small = p * x
    return small if x > -0.6931471805599453 else exp_poly(x) - 1.0


@VEC
def log_poly(x: float) -> float:
    """ln x for normal x > 0: x = 2**e m, m in [sqrt(1/2), sqrt(2)), 2 atanh((m-1)/(m+1)) series."""
    bits = _as_int(x)
    e = (bits >> 52) - 1023
    m = _as_float((bits & 0x000FFFFFFFFFFFFF) | 0x3FF0000000000000)
    big = m > 1.4142135623730951
    m = 0.5 * m if big else m
    ef = float(e + 1) if big else float(e)
    f = (m - 1.0) / (m + 1.0)
    s = f * f
    p = _L[11]
    p = p * s + _L[10]
    p = p * s + _L[9]
    p = p * s + _L[8]
    p = p * s + _L[7]
    p = p * s + _L[6]
    p = p * s + _L[5]
    p = p * s + _L[4]
    p = p * s + _L[3]
    p = p * s + _L[2]
    p = p * s + _L[1]
    p = p * s + _L[0]
    return ef * _LN2_HI + (ef * _LN2_LO + 2.0 * f * p)


@VEC
def pow_poly(r: float, expo: float) -> float:
    """r**expo for r >= 0, expo > 0."""
    return exp_poly(expo * log_poly(r)) if r > 0.0 else 0.0


@VEC
def sincos_poly(a: float) -> tuple[float, float]:
    """(sin a, cos a): a = k pi/2 + r (Cody-Waite, k rounded by the shifter), fdlibm's kernels on r,
    quadrant by select."""
    t = a * _TWO_OVER_PI + _SHIFTER
    k = t - _SHIFTER
    r = ((a - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    z = r * r
    z2 = z * z
    z4 = z2 * z2
    sn = r + r * z * ((_S1 + _S2 * z) + (_S3 + _S4 * z) * z2 + (_S5 + _S6 * z) * z4)  # Estrin
    hz = 0.5 * z
    w = 1.0 - hz
    cs = w + (((1.0 - w) - hz) + z2 * ((_C1 + _C2 * z) + (_C3 + _C4 * z) * z2 + (_C5 + _C6 * z) * z4))
    q = _as_int(t) & 3  # k mod 4 (two's complement in the low bits)
    s_sel = cs if (q & 1) == 1 else sn
    c_sel = sn if (q & 1) == 1 else cs
    return (-s_sel if (q & 2) == 2 else s_sel), (-c_sel if ((q + 1) & 2) == 2 else c_sel)


_TS = tuple((-1.0) ** n / math.factorial(2 * n + 1) for n in range(1, 5))  # sin's Taylor coefficients
_TC = tuple((-1.0) ** n / math.factorial(2 * n) for n in range(1, 6))  # cos's


@VEC
def sincos_tilt(a: float) -> tuple[float, float]:
    """`model.systems.reduced.sincos_small`'s Taylor series (error < 1e-16 for |a| < 0.1), branch-free and
    by Horner with stored coefficients: the pads' tilt is ~1e-4, far below 0.1."""
    z = a * a
    sn = a + (a * z) * (_TS[0] + z * (_TS[1] + z * (_TS[2] + z * _TS[3])))
    cs = 1.0 + z * (_TC[0] + z * (_TC[1] + z * (_TC[2] + z * (_TC[3] + z * _TC[4]))))
    return sn, cs


@VEC
def sin_poly(a: float) -> float:
    return sincos_poly(a)[0]


@VEC
def cos_poly(a: float) -> float:
    return sincos_poly(a)[1]


@VEC
def tanh_poly(z: float) -> float:
    """tanh z = -expm1(-2|z|) / (2 + expm1(-2|z|)), signed; 1 beyond |z| = 20."""
    em = expm1_poly(-2.0 * min(abs(z), 20.0))
    t = -em / (2.0 + em)
    return t if z >= 0.0 else -t


@VEC
def stribeck_mu_poly(v_r: float, f_s: float, f_c: float, inv_v_s: float, expo: float) -> float:
    """Eq. (6) as `stickslip.model.description.friction.stribeck_mu`, with the polynomial exp and pow."""
    r = abs(v_r) * inv_v_s
    y = r if expo == 1.0 else pow_poly(r, expo)
    return f_c + (f_s - f_c) * exp_neg_poly(-y)


@VEC
def stribeck_mu_tustin(v_r: float, f_s: float, f_c: float, inv_v_s: float, expo: float) -> float:
    """Eq. (6) with delta = 1 (Tustin), the fast variant's: no pow to compute and throw away."""
    return f_c + (f_s - f_c) * exp_neg_poly(-(abs(v_r) * inv_v_s))


@VEC
def _no_tanh(z: float) -> float:
    """The fast variant's tanh: its lanes never use the tanh law (NaN if one did)."""
    return math.nan


def _generated(name: str, src: str):
    ns: dict = {}
    exec(compile(src, f"<stickslip.model.ensemble.lanes.{name}>", "exec"), ns)
    return VEC(ns[name])


# The reduced model's equations (`systems.reduced.make_equations`) on vectorisable elementary
# functions, stepped by the one RK4 step (`integration.rk4.make_step`). In vector code both sides
# of every branch are computed, so there are two variants: the general one, and a fast one for
# the sgn and stick laws with the Tustin exponent.
@VEC
def sincos_angle(a: float) -> tuple[float, float]:
    return sincos_poly(a)


def _lane_step(tanh, mu):
    sign_slip = make_sign_law(tanh)[0]

    @VEC
    def sign_value(v_r: float, law: int, eps: float, v_stick: float, s_req: float) -> tuple[float, bool]:
        """`friction.sign_value` as selects (vector code computes every branch anyway)."""
        slip = sign_slip(v_r, law, eps)
        in_band = abs(v_r) < v_stick
        hold = (law == STICK) & in_band
        s = min(max(s_req, -1.0), 1.0) if hold else slip
        stuck = (abs(s_req) <= 1.0) if hold else in_band
        return s, stuck

    eq = make_equations(mu, sign_value, sincos_tilt, sincos_angle)
    step = make_step(eq.rhs, reduced.axpy)
    kinematics = eq.kinematics

    @VEC
    def rk4_lane(s, dt: float, par, kin0, t_half: float, t1: float):  # type: ignore[no-untyped-def]
        """One RK4 step of one lane with the kinematics at t_half and t1; returns the new state,
        the stick flag of pad u at s and the kinematics at t1."""
        kin_half = kinematics(t_half, par)
        kin1 = kinematics(t1, par)
        new, aux = step(s, dt, par, kin0, kin_half, kin1, (0.0, 0.0, 0.0))
        return new, aux[5], kin1

    return eq, rk4_lane


EQ_VEC, rk4_lane_vec = _lane_step(tanh_poly, stribeck_mu_poly)
EQ_FAST, rk4_lane_fast = _lane_step(_no_tanh, stribeck_mu_tustin)
derivs_vec, derivs_fast, kinematics_vec = EQ_VEC.derivs, EQ_FAST.derivs, EQ_VEC.kinematics


# --- block kernels: BLOCK lanes in flat arrays, one vectorised lane loop per step -------
def _helpers(block: int) -> dict:
    """Lane gather/scatter for flat block arrays (row r of lane i at r * block + i), as straight-line
    code, so every access is a unit-stride vector load at a constant offset."""

    def rows(n_rows: int) -> str:
        return ", ".join(f"a[{r * block} + i]" for r in range(n_rows))

    def stores(n_rows: int) -> str:
        return "".join(f"    a[{r * block} + i] = v[{r}]\n" for r in range(n_rows))

    inside = " & ".join(f"(abs(v[{r}]) < m)" for r in range(N_STATE))
    choose = ", ".join(f"a[{r}] if ok else b[{r}]" for r in range(N_STATE))
    return {
        "_lane_par": _generated("lane_par", f"def lane_par(a, i):\n    return ({rows(N_PAR)},)\n"),
        "_lane_state": _generated("lane_state", f"def lane_state(a, i):\n    return ({rows(N_STATE)},)\n"),
        "_lane_kin": _generated("lane_kin", f"def lane_kin(a, i):\n    return ({rows(4)},)\n"),
        "_store_state": _generated("store_state", "def store_state(a, i, v):\n" + stores(N_STATE)),
        "_store_kin": _generated("store_kin", "def store_kin(a, i, v):\n" + stores(4)),
        "_inside": _generated("inside", f"def inside(v, m):\n    return {inside}  # NaN fails too\n"),
        "_choose": _generated("choose", f"def choose(ok, a, b):\n    return ({choose},)\n"),
    }


@VEC
def fig8_sample(ring: np.ndarray, lane: int, n: int, x0: float, xd0: float, x: float, xd: float, t: float,
                dt: float) -> None:  # fmt: skip
    """Sample n of a lane (slot n mod RING): x_u where x_u' crossed zero in the step [t, t + dt]
    from (x0, xd0) to (x, xd), linearly interpolated; kind +1 at a maximum, -1 at a minimum."""
    w = xd0 / (xd0 - xd)
    k = n % ring.shape[2]
    ring[0, lane, k] = x0 + w * (x - x0)
    ring[1, lane, k] = t + w * dt
    ring[2, lane, k] = 1.0 if xd0 > 0.0 else -1.0


# rows of the crossing block written by `step_block`: flag, x_u and x_u' before the step
C_FLAG, C_X0, C_XD0 = range(3)
N_CROSS = 3


def kinematics_block(t: float, par: np.ndarray, kin: np.ndarray) -> None:
    """`kinematics` (v, dv/dt, Eq. 8's shape and Eq. 9's wave) of BLOCK lanes at time t."""
    _wide_vectors()
    for i in range(BLOCK):
        _store_kin(kin, i, kinematics_vec(t, _lane_par(par, i)))


def step_block(
    s: np.ndarray,
    par: np.ndarray,
    k0: np.ndarray,
    loc: np.ndarray,
    cross: np.ndarray,
    dt: float,
    t_half: float,
    t1: float,
    max_abs: float,
    step: int,
    rec: bool,
    first_half: bool,
) -> int:
    """One RK4 step of BLOCK lanes in one vectorised lane loop: `rk4_lane` (kinematics and
    the four stages), the acceptance and, if ``rec``, the statistics (rows of ``loc`` as ``acc``).

    A lane takes its new state if it is finite and inside (-max_abs, max_abs); otherwise it
    keeps its last good state and stops. k0 (kinematics at t) becomes those at t1. While
    recording: min/max of x_u over the window and the current half of it, the stick time of
    pad u (its state at the step's start), and in ``cross`` the lanes whose x_u' changed sign,
    with x_u and x_u' before the step (`sample_block` interpolates those). Returns how many.
    """
    _wide_vectors()
    rec1 = rec and first_half
    rec2 = rec and not first_half
    step_f = float(step)
    n_cross = 0
    for i in range(BLOCK):
        s0 = _lane_state(s, i)
        new, stuck, kin1 = rk4_lane_block(s0, dt, _lane_par(par, i), _lane_kin(k0, i), t_half, t1)
        alive = loc[A_ALIVE * BLOCK + i] == 1.0
        ok = alive & _inside(new, max_abs)
        s1 = _choose(ok, new, s0)
        _store_state(s, i, s1)
        _store_kin(k0, i, kin1)
        loc[A_ALIVE * BLOCK + i] = 1.0 if ok else 0.0
        fail = loc[A_FAIL_STEP * BLOCK + i]
        loc[A_FAIL_STEP * BLOCK + i] = step_f if alive != ok else fail
        live, live1, live2 = ok & rec, ok & rec1, ok & rec2
        x, xd = s1[0], s1[7]
        lo, hi = loc[A_XMIN * BLOCK + i], loc[A_XMAX * BLOCK + i]
        loc[A_XMIN * BLOCK + i] = min(lo, x) if live else lo
        loc[A_XMAX * BLOCK + i] = max(hi, x) if live else hi
        lo, hi = loc[A_XMIN1 * BLOCK + i], loc[A_XMAX1 * BLOCK + i]
        loc[A_XMIN1 * BLOCK + i] = min(lo, x) if live1 else lo
        loc[A_XMAX1 * BLOCK + i] = max(hi, x) if live1 else hi
        lo, hi = loc[A_XMIN2 * BLOCK + i], loc[A_XMAX2 * BLOCK + i]
        loc[A_XMIN2 * BLOCK + i] = min(lo, x) if live2 else lo
        loc[A_XMAX2 * BLOCK + i] = max(hi, x) if live2 else hi
        loc[A_STICK * BLOCK + i] += stuck if live else 0.0
        x0, xd0, n_rec = loc[A_PREV_X * BLOCK + i], loc[A_PREV_XD * BLOCK + i], loc[A_NREC * BLOCK + i]
        crossed = live & (n_rec > 0.0) & (xd0 * xd < 0.0)
        cross[C_FLAG * BLOCK + i] = 1.0 if crossed else 0.0
        cross[C_X0 * BLOCK + i] = x0
        cross[C_XD0 * BLOCK + i] = xd0
        n_cross += 1 if crossed else 0
        loc[A_PREV_X * BLOCK + i] = x if rec else x0
        loc[A_PREV_XD * BLOCK + i] = xd if rec else xd0
        loc[A_NREC * BLOCK + i] = n_rec + 1.0 if live else n_rec
    return n_cross


def sample_block(
    s: np.ndarray, cross: np.ndarray, loc: np.ndarray, t: float, dt: float, ring: np.ndarray, lo: int
) -> None:
    """Fig. 8: x_u where dx_u/dt = 0, interpolated in the step [t, t + dt], for the lanes
    `step_block` flagged (rare, scalar), into the ring of the last RING samples."""
    for i in range(BLOCK):
        if cross[C_FLAG * BLOCK + i] == 1.0:
            n = int(loc[A_NSAMP * BLOCK + i])
            x0, xd0 = cross[C_X0 * BLOCK + i], cross[C_XD0 * BLOCK + i]
            fig8_sample(ring, lo + i, n, x0, xd0, s[i], s[7 * BLOCK + i], t, dt)
            loc[A_NSAMP * BLOCK + i] += 1.0


def advance_block(
    state: np.ndarray,
    par: np.ndarray,
    lo: int,
    t_origin: float,
    step0: int,
    dt: float,
    n_steps: int,
    rec_step: int,
    mid_step: int,
    max_abs: float,
    acc: np.ndarray,
    ring: np.ndarray,
) -> None:
    """Lanes lo .. lo + BLOCK - 1 of `advance_lanes` (one parallel block), on flat local copies."""
    s, p, loc = np.empty(N_STATE * BLOCK), np.empty(N_PAR * BLOCK), np.empty(N_ACC * BLOCK)
    general = False
    for i in range(BLOCK):
        for r in range(N_STATE):
            s[r * BLOCK + i] = state[r, lo + i]
        for r in range(N_PAR):
            p[r * BLOCK + i] = par[r, lo + i]
        for r in range(N_ACC):
            loc[r * BLOCK + i] = acc[r, lo + i]
        general = general or par[LAW, lo + i] == TANH or par[EXPO, lo + i] != 1.0
    k0, cross = np.empty(4 * BLOCK), np.empty(N_CROSS * BLOCK)
    kinematics_block(t_origin + step0 * dt, p, k0)
    for n in range(n_steps):
        step = step0 + n
        t = t_origin + step * dt
        t1 = t_origin + (step + 1) * dt
        rec, first = step >= rec_step, step < mid_step
        if general:
            n_cross = step_block(s, p, k0, loc, cross, dt, t + 0.5 * dt, t1, max_abs, step, rec, first)
        else:
            n_cross = step_block_fast(s, p, k0, loc, cross, dt, t + 0.5 * dt, t1, max_abs, step, rec, first)
        if n_cross > 0:
            sample_block(s, cross, loc, t, dt, ring, lo)
    for i in range(BLOCK):
        for r in range(N_STATE):
            state[r, lo + i] = s[r * BLOCK + i]
        for r in range(N_ACC):
            acc[r, lo + i] = loc[r * BLOCK + i]


_NOCACHE = {"error_model": "numpy", "fastmath": FAST}  # compiled into the cached kernels that call them
_BLOCK_FUNCS = (
    ("kinematics_block", kinematics_block, {}),
    ("step_block", step_block, {"rk4_lane_block": "rk4_lane_vec"}),
    ("step_block_fast", step_block, {"rk4_lane_block": "rk4_lane_fast"}),
    ("sample_block", sample_block, {}),
    ("advance_block", advance_block, {}),
)


def build_block_kernels(block: int) -> dict:
    """The block kernels compiled for ``block`` lanes (BLOCK: the vectorised ones)."""
    ns = {**globals(), **_helpers(block), "BLOCK": block}
    for name, fn, rename in _BLOCK_FUNCS:
        glb = {**ns, **{k: ns[v] for k, v in rename.items()}}
        ns[name] = njit(**_NOCACHE)(types_mod.FunctionType(fn.__code__, glb, name))
    return ns


rk4_lane_block = rk4_lane_fast  # rebound per variant by the builder
step_block_fast = step_block  # the builder's namespace names both variants
# module-level names of the wide kernels (the builder's namespace overrides them per width)
(_lane_par, _lane_state, _lane_kin, _store_state, _store_kin, _inside, _choose) = _helpers(BLOCK).values()
WIDE = build_block_kernels(BLOCK)
_advance_wide = WIDE["advance_block"]


@kernel("ensemble.advance_lanes", parallel=True)
def advance_lanes(
    state: np.ndarray,
    par: np.ndarray,
    t_origin: float,
    step0: int,
    dt: float,
    n_steps: int,
    rec_step: int,
    mid_step: int,
    max_abs: float,
    acc: np.ndarray,
    ring: np.ndarray,
) -> None:
    """Advance every lane by n_steps RK4 steps; steps >= rec_step feed the statistics.

    As `rk4_chunk`: step n of this call runs from t_origin + (step0 + n) dt.
    ``state`` (14, n), ``par`` (N_PAR, n), ``acc`` (N_ACC, n) and ``ring``
    (3, n, RING: x, t, +1 at a maximum / -1 at a minimum) are updated in place;
    n is a multiple of BLOCK. A lane whose next state leaves (-max_abs, max_abs)
    keeps its last good state and stops (acc[A_ALIVE] = 0). Blocks of BLOCK
    lanes run in parallel; a lane's numbers do not depend on the others.
    """
    for b in prange(state.shape[1] // BLOCK):
        _advance_wide(
            state, par, b * BLOCK, t_origin, step0, dt, n_steps, rec_step, mid_step, max_abs, acc, ring
        )


NARROW_SLICE = 2048  # steps per call of the single-run kernel in a narrow lane
_X, _XD, _STICK = CH["x_u"], CH["xd_u"], CH["stick_u"]


@kernel("ensemble.advance_lanes_narrow", parallel=True)
def advance_lanes_narrow(
    state: np.ndarray,
    par: np.ndarray,
    t_origin: float,
    step0: int,
    dt: float,
    n_steps: int,
    rec_step: int,
    mid_step: int,
    max_abs: float,
    acc: np.ndarray,
    ring: np.ndarray,
) -> None:
    """`advance_lanes` for sweeps too narrow to fill vector blocks: one lane per core.

    Each lane runs the single-run kernel itself (`stickslip.model.integration.rk4.rk4_chunk`, a
    trace row after every step), so its numbers are exactly those of `simulate`;
    the statistics are the same as in `advance_block`.
    """
    for j in prange(state.shape[1]):
        s = state[:, j].copy()
        p = par[:, j].copy()
        out = np.empty((NARROW_SLICE, N_CH))
        no_fields = np.empty((NARROW_SLICE, 0))
        done = 0
        while done < n_steps and acc[A_ALIVE, j] == 1.0:
            k = min(NARROW_SLICE, n_steps - done)
            n_ok, rows, bad = reduced.chunk(s, t_origin, step0 + done, dt, k, 1, p, out, no_fields, max_abs)
            for r in range(rows):
                step = step0 + done + r
                if step < rec_step:
                    continue
                x, xd, t = out[r, _X], out[r, _XD], out[r, 0] - dt
                acc[A_XMIN, j] = min(acc[A_XMIN, j], x)
                acc[A_XMAX, j] = max(acc[A_XMAX, j], x)
                h = A_XMIN1 if step < mid_step else A_XMIN2
                acc[h, j] = min(acc[h, j], x)
                acc[h + 1, j] = max(acc[h + 1, j], x)
                acc[A_STICK, j] += out[r, _STICK]
                xd0 = acc[A_PREV_XD, j]
                if acc[A_NREC, j] > 0.0 and xd0 * xd < 0.0:
                    fig8_sample(ring, j, int(acc[A_NSAMP, j]), acc[A_PREV_X, j], xd0, x, xd, t, dt)
                    acc[A_NSAMP, j] += 1.0
                acc[A_PREV_X, j] = x
                acc[A_PREV_XD, j] = xd
                acc[A_NREC, j] += 1.0
            if bad:
                acc[A_ALIVE, j] = 0.0
                acc[A_FAIL_STEP, j] = step0 + done + n_ok
            done += n_ok
        state[:, j] = s


def new_accumulators(n: int) -> np.ndarray:
    """Fresh accumulators for n lanes (alive, no failure, empty min/max)."""
    acc = np.zeros((N_ACC, n))
    acc[A_ALIVE] = 1.0
    acc[A_FAIL_STEP] = -1.0
    acc[[A_XMIN, A_XMIN1, A_XMIN2]] = np.inf
    acc[[A_XMAX, A_XMAX1, A_XMAX2]] = -np.inf
    return acc


@dataclass(frozen=True)
class LaneSummary:
    """What one lane reports over its record window (the measures of `model.analysis.regime.Summary`)."""

    regime: str  # "stick-slip", "oscillating", "steady" or "blowup"
    amplitude: float  # half peak-to-peak of x_u
    stick_fraction: float
    dominant_hz: float  # from the period between successive maxima of x_u above its mid-level
    growth_rate: float  # ln(amplitude of 2nd half / 1st half) / (half window)
    x_min: float
    x_max: float
    fail_time: float  # nan unless the lane blew up


def regime_of(amplitude: float, stick_fraction: float) -> str:
    """The classification of `stickslip.model.analysis.regime.summarize`, from the same thresholds."""
    if amplitude > STEADY_AMPLITUDE:
        return "stick-slip" if stick_fraction >= STICK_FRACTION_MIN else "oscillating"
    return "steady"


def fig8_of(ring: np.ndarray, n_samples: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One lane's ring buffer (3, RING) in time order: (x, t, kind)."""
    cap = ring.shape[1]
    n = min(n_samples, cap)
    order = (np.arange(n_samples - n, n_samples)) % cap
    return ring[0, order], ring[1, order], ring[2, order]


def cycle_frequency(x: np.ndarray, t: np.ndarray, kind: np.ndarray, mid: float) -> float:
    """Cycles per unit time from maxima above ``mid``, each after a minimum below it (hysteresis)."""
    armed, times = False, []
    for xi, ti, ki in zip(x, t, kind, strict=True):
        if ki < 0 and xi < mid:
            armed = True
        elif ki > 0 and xi > mid and armed:
            times.append(ti)
            armed = False
    if len(times) < 3:
        return 0.0
    return (len(times) - 1) / (times[-1] - times[0])


def summarize_lanes(acc: np.ndarray, ring: np.ndarray, dt: float, t_origin: float = 0.0) -> list[LaneSummary]:
    """The per-lane measures from the kernel's accumulators and Fig. 8 samples."""
    out = []
    for j in range(acc.shape[1]):
        a = acc[:, j]
        n_rec = a[A_NREC]
        if a[A_ALIVE] != 1.0:
            fail = t_origin + a[A_FAIL_STEP] * dt if a[A_FAIL_STEP] >= 0 else math.nan
            out.append(LaneSummary("blowup", math.nan, math.nan, 0.0, math.nan, math.nan, math.nan, fail))
            continue
        amp = 0.5 * (a[A_XMAX] - a[A_XMIN]) if n_rec > 0 else 0.0
        frac = a[A_STICK] / n_rec if n_rec > 0 else 0.0
        amp1, amp2 = 0.5 * (a[A_XMAX1] - a[A_XMIN1]), 0.5 * (a[A_XMAX2] - a[A_XMIN2])
        growth = math.nan
        if np.isfinite(amp1) and np.isfinite(amp2) and amp1 > 0.0 and amp2 > 0.0:
            growth = math.log(amp2 / amp1) / (0.5 * n_rec * dt)
        hz = 0.0
        if amp > STEADY_AMPLITUDE:
            x, t, kind = fig8_of(ring[:, j], int(a[A_NSAMP]))
            hz = cycle_frequency(x, t, kind, 0.5 * (a[A_XMAX] + a[A_XMIN]))
        out.append(LaneSummary(regime_of(amp, frac), amp, frac, hz, growth, a[A_XMIN], a[A_XMAX], math.nan))
    return out


@dataclass
class EnsembleRun:
    """The outcome of `run_lanes`: final states, summaries and Fig. 8 samples per lane."""

    final_state: np.ndarray  # (n, 14)
    summaries: list[LaneSummary]
    fig8: list[np.ndarray]  # x_u at dx_u/dt = 0, time ordered, the last RING of the window
    fig8_t: list[np.ndarray]  # their times
    fig8_kind: list[np.ndarray]  # +1 at a maximum of x_u, -1 at a minimum
    steps: int  # RK4 steps per lane


def run_lanes(
    states: np.ndarray,
    pars: np.ndarray,
    dt: float,
    n_transient: int,
    n_record: int,
    t_origin: float = 0.0,
    slice_steps: int = 200_000,
    threads: int | None = None,
    progress=None,
    narrow: bool | None = None,
) -> EnsembleRun:
    """Integrate n runs side by side: states (n, 14), pars (n, N_PAR), one dt for all.

    The kernel is called in slices of ``slice_steps`` steps; ``progress(steps)``
    (optional) hears how many steps per lane are done. ``threads`` sets numba's
    thread count for the call (1: serial). ``narrow`` (default: fewer than BLOCK
    lanes) runs each lane through the single-run kernel instead of padding a vector
    block; the two agree to rounding (~1e-13 after 40 time units), so a sweep
    chooses one for all its lanes.
    """
    states = np.atleast_2d(np.asarray(states, dtype=float))
    pars = np.atleast_2d(np.asarray(pars, dtype=float))
    n = states.shape[0]
    if pars.shape != (n, N_PAR) or states.shape != (n, N_STATE):
        raise ValueError(
            f"states must be (n, {N_STATE}) and pars (n, {N_PAR}); got {states.shape}, {pars.shape}"
        )
    narrow = n < BLOCK if narrow is None else narrow
    kernel = advance_lanes_narrow if narrow else advance_lanes
    width = n if narrow else -(-n // BLOCK) * BLOCK
    pad = np.r_[np.arange(n), np.full(width - n, n - 1)]  # padding lanes repeat the last run
    state = np.ascontiguousarray(states[pad].T)
    par = np.ascontiguousarray(pars[pad].T)
    acc = new_accumulators(width)
    ring = np.zeros((3, width, RING))
    total = n_transient + n_record
    mid = n_transient + n_record // 2
    old_threads = get_num_threads()
    if threads is not None:
        set_num_threads(max(1, min(threads, old_threads)))
    try:
        done = 0
        while done < total:
            k = min(slice_steps, total - done)
            kernel(state, par, t_origin, done, dt, k, n_transient, mid, MAX_ABS, acc, ring)
            done += k
            if progress is not None:
                progress(done)
    finally:
        set_num_threads(old_threads)
    summaries = summarize_lanes(acc[:, :n], ring[:, :n], dt, t_origin)
    samples = [fig8_of(ring[:, j], int(acc[A_NSAMP, j])) for j in range(n)]
    return EnsembleRun(
        final_state=state[:, :n].T.copy(),
        summaries=summaries,
        fig8=[x for x, _, _ in samples],
        fig8_t=[t for _, t, _ in samples],
        fig8_kind=[k for _, _, k in samples],
        steps=total,
    )


__all__ = [
    "BLOCK",
    "RING",
    "EnsembleRun",
    "LaneSummary",
    "advance_lanes",
    "derivs_fast",
    "derivs_vec",
    "kinematics_vec",
    "regime_of",
    "run_lanes",
    "summarize_lanes",
]
