"""The ensemble kernel: many runs (parameter points) advanced together, structure of arrays.

Lane j of every array is one run: ``state[:, j]`` its 14 states, ``par[:, j]`` its packed
parameters (`systems.reduced.pack`). The equations are the reduced model's own
(`systems.reduced.make_equations`) on the vectorisable elementary functions of
`ensemble.vecmath`, stepped by the one RK4 step (`schemes.rk4.make_step`). In vector code
both sides of every branch are computed, so the lane step comes in two variants: the general
one, and a fast one for the sgn and stick laws with the Tustin exponent (`lane_step`).

One step of a block of BLOCK lanes (the RK4 step, the acceptance test and the statistics) is
one loop over its lanes that LLVM vectorises (8 lanes per AVX-512 instruction); blocks run in
parallel (``prange``). Inside a block every array is flat, row r of lane i at r * BLOCK + i:
each access is then a unit-stride vector load at a constant offset (`ensemble.block`).
`make_step_block` builds the block step of one variant. After the transient every lane
collects its statistics (`ensemble.summary`); `run_lanes` is the driver.

Sweeps too narrow to fill a block run each lane through the single-run kernel instead
(`ensemble.narrow.advance_lanes_narrow`), so their numbers are, to rounding, those of `simulate`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numba import get_num_threads, njit, prange, set_num_threads

from stickslip.model.analysis.limits import MAX_ABS
from stickslip.model.description.friction import STICK, TANH, make_sign_law, sign_slip
from stickslip.model.ensemble.block import (
    BLOCK,
    choose,
    inside,
    lane_kin,
    lane_par,
    lane_state,
    store_kin,
    store_state,
)
from stickslip.model.ensemble.narrow import advance_lanes_narrow
from stickslip.model.ensemble.summary import (
    A_ALIVE,
    A_FAIL_STEP,
    A_NREC,
    A_NSAMP,
    A_PREV_X,
    A_PREV_XD,
    A_STICK,
    A_XMAX,
    A_XMAX1,
    A_XMAX2,
    A_XMIN,
    A_XMIN1,
    A_XMIN2,
    N_ACC,
    RING,
    EnsembleRun,
    LaneSummary,
    ensemble_run,
    fig8_sample,
    new_accumulators,
    regime_of,
    summarize_lanes,
)
from stickslip.model.ensemble.vecmath import (
    no_tanh,
    sincos_poly,
    sincos_tilt,
    stribeck_mu_poly,
    stribeck_mu_tustin,
    tanh_poly,
    wide_vectors,
)
from stickslip.model.jit import OPTIONS, inline, kernel
from stickslip.model.schemes.rk4 import make_step
from stickslip.model.systems import reduced
from stickslip.model.systems.layout import AUX_NAMES, IX, N_DOF
from stickslip.model.systems.reduced import EXPO, LAW, N_PAR, N_STATE, make_equations

N_KIN = 4  # the clock's values: (v, dv/dt, shape, wave) of `kinematics`
_X, _XD = IX, N_DOF + IX  # x_u and x_u' in the state
_STICK_U = AUX_NAMES.index("stick")  # pad u's stick flag in the contact values (pad-major)
NO_WORK = (0.0, 0.0, 0.0)  # the step's work tuple (and 0.0 its spare): a tuple state needs no arrays


# --- the lane step: the reduced equations on vecmath's functions, one RK4 step -----------
def select_sign_law(sign_slip: Callable[..., float]) -> Callable[..., tuple[float, bool]]:
    """`friction.sign_value` as selects (vector code computes every branch anyway), on ``sign_slip``:
    inside the stick band of the stick law, s_req clamped to [-1, 1] and stuck while |s_req| <= 1;
    elsewhere the slip sign, stuck while |v_r| < v_stick."""

    @inline
    def sign_value(v_r: float, law: int, eps: float, v_stick: float, s_req: float) -> tuple[float, bool]:
        slip = sign_slip(v_r, law, eps)
        in_band = abs(v_r) < v_stick
        hold = (law == STICK) & in_band
        s = min(max(s_req, -1.0), 1.0) if hold else slip
        stuck = (abs(s_req) <= 1.0) if hold else in_band
        return s, stuck

    return sign_value


#: The select twin of `friction.sign_value` on libm's tanh (tests compare the two value for value).
sign_value_select = select_sign_law(sign_slip)


def lane_step(tanh: Callable[[float], float], mu: Callable[..., float]) -> tuple[Any, Callable[..., Any]]:
    """The equations (`make_equations`) with ``tanh`` in the sign law and ``mu`` as Eq. (6), and
    their RK4 step (`rk4.make_step`: ``step(s, dt, par, kin0, kin_half, kin1, ws, spare) -> (new, aux)``).

    The block step calls both directly: every helper level that numba inlines copies the IR
    below it once more, and a wrapper here cost ~30 % of the lanes' compile time."""
    sign_value = select_sign_law(make_sign_law(tanh)[0])
    eq = make_equations(mu, sign_value, sincos_tilt, sincos_poly)
    return eq, make_step(eq.rhs, reduced.axpy)


EQ_VEC, rk4_step_vec = lane_step(tanh_poly, stribeck_mu_poly)
EQ_FAST, rk4_step_fast = lane_step(no_tanh, stribeck_mu_tustin)
derivs_vec, derivs_fast, kinematics_vec = EQ_VEC.derivs, EQ_FAST.derivs, EQ_VEC.kinematics


@njit(**OPTIONS)
def kinematics_block(t: float, par: np.ndarray, kin: np.ndarray) -> None:
    """`kinematics` (v, dv/dt, Eq. 8's shape and Eq. 9's wave) of BLOCK lanes at time t."""
    wide_vectors()
    for i in range(BLOCK):
        store_kin(kin, i, kinematics_vec(t, lane_par(par, i)))


# rows of the crossing block written by the block step: flag, x_u and x_u' before the step
C_FLAG, C_X0, C_XD0 = range(3)
N_CROSS = 3


def make_step_block(eq: Any, rk4_step: Callable[..., Any]) -> Callable[..., int]:
    """The block step of one lane-step variant: ``step_block(s, par, k0, loc, cross, dt, t_half, t1,
    max_abs, step, rec, first_half) -> crossings``, one RK4 step of BLOCK lanes in one vectorised
    lane loop (the kinematics of ``eq`` and the four stages of ``rk4_step``), the acceptance and,
    if ``rec``, the statistics (rows of ``loc`` as those of ``acc``).

    A lane takes its new state if it is finite and inside (-max_abs, max_abs); otherwise it keeps
    its last good state and stops. k0 (the kinematics at t) becomes those at t1. While recording:
    min/max of x_u over the window and the current half of it, the stick time of pad u (its state
    at the step's start), and in ``cross`` the lanes whose x_u' changed sign, with x_u and x_u'
    before the step (`sample_block` interpolates those). Returns how many lanes crossed.
    """

    kinematics = eq.kinematics

    @njit(**OPTIONS)
    def step_block(s, par, k0, loc, cross, dt, t_half, t1, max_abs, step, rec, first_half):  # type: ignore[no-untyped-def]
        wide_vectors()
        rec1 = rec and first_half
        rec2 = rec and not first_half
        step_f = float(step)
        n_cross = 0
        for i in range(BLOCK):
            s0 = lane_state(s, i)
            p_i = lane_par(par, i)
            kin1 = kinematics(t1, p_i)
            new, aux = rk4_step(s0, dt, p_i, lane_kin(k0, i), kinematics(t_half, p_i), kin1, NO_WORK, 0.0)
            stuck = aux[_STICK_U]
            alive = loc[A_ALIVE * BLOCK + i] == 1.0
            ok = alive & inside(new, max_abs)  # NaN fails too
            s1 = choose(ok, new, s0)
            store_state(s, i, s1)
            store_kin(k0, i, kin1)
            loc[A_ALIVE * BLOCK + i] = 1.0 if ok else 0.0
            fail = loc[A_FAIL_STEP * BLOCK + i]
            loc[A_FAIL_STEP * BLOCK + i] = step_f if alive != ok else fail
            live, live1, live2 = ok & rec, ok & rec1, ok & rec2
            x, xd = s1[_X], s1[_XD]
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

    return step_block


step_block_vec = make_step_block(EQ_VEC, rk4_step_vec)
step_block_fast = make_step_block(EQ_FAST, rk4_step_fast)


@njit(**OPTIONS)
def sample_block(
    s: np.ndarray, cross: np.ndarray, loc: np.ndarray, t: float, dt: float, ring: np.ndarray, lo: int
) -> None:
    """Fig. 8: x_u where dx_u/dt = 0, interpolated in the step [t, t + dt], for the lanes the block
    step flagged (rare, scalar), into the ring of the last RING samples."""
    for i in range(BLOCK):
        if cross[C_FLAG * BLOCK + i] == 1.0:
            n = int(loc[A_NSAMP * BLOCK + i])
            x0, xd0 = cross[C_X0 * BLOCK + i], cross[C_XD0 * BLOCK + i]
            fig8_sample(ring, lo + i, n, x0, xd0, s[_X * BLOCK + i], s[_XD * BLOCK + i], t, dt)
            loc[A_NSAMP * BLOCK + i] += 1.0


@njit(**OPTIONS)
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
    general: bool,
) -> None:
    """Lanes lo .. lo + BLOCK - 1 of `advance_lanes` (one parallel block), on flat local copies."""
    s, p, loc = np.empty(N_STATE * BLOCK), np.empty(N_PAR * BLOCK), np.empty(N_ACC * BLOCK)
    for i in range(BLOCK):
        for r in range(N_STATE):
            s[r * BLOCK + i] = state[r, lo + i]
        for r in range(N_PAR):
            p[r * BLOCK + i] = par[r, lo + i]
        for r in range(N_ACC):
            loc[r * BLOCK + i] = acc[r, lo + i]
    k0, cross = np.empty(N_KIN * BLOCK), np.empty(N_CROSS * BLOCK)
    kinematics_block(t_origin + step0 * dt, p, k0)
    for n in range(n_steps):
        step = step0 + n
        t = t_origin + step * dt
        t1 = t_origin + (step + 1) * dt
        rec, first = step >= rec_step, step < mid_step
        if general:
            n_cross = step_block_vec(s, p, k0, loc, cross, dt, t + 0.5 * dt, t1, max_abs, step, rec, first)
        else:
            n_cross = step_block_fast(s, p, k0, loc, cross, dt, t + 0.5 * dt, t1, max_abs, step, rec, first)
        if n_cross > 0:
            sample_block(s, cross, loc, t, dt, ring, lo)
    for i in range(BLOCK):
        for r in range(N_STATE):
            state[r, lo + i] = s[r * BLOCK + i]
        for r in range(N_ACC):
            acc[r, lo + i] = loc[r * BLOCK + i]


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
    general: bool,
) -> None:
    """Advance every lane by n_steps RK4 steps; steps >= rec_step feed the statistics.

    As the single-run chunk: step n of this call runs from t_origin + (step0 + n) dt.
    ``state`` (14, n), ``par`` (N_PAR, n), ``acc`` (N_ACC, n) and ``ring`` (3, n, RING: x, t,
    +1 at a maximum / -1 at a minimum) are updated in place; n is a multiple of BLOCK. A lane
    whose next state leaves (-max_abs, max_abs) keeps its last good state and stops
    (acc[A_ALIVE] = 0). Blocks of BLOCK lanes run in parallel; a lane's numbers do not depend
    on the others. ``general`` picks the lane step for every block (`needs_general`): the two
    variants agree to rounding, not bitwise, so the caller decides once for all its lanes.
    """
    for b in prange(state.shape[1] // BLOCK):
        lo = b * BLOCK
        advance_block(
            state, par, lo, t_origin, step0, dt, n_steps, rec_step, mid_step, max_abs, acc, ring, general
        )


def needs_general(pars: np.ndarray) -> bool:
    """Whether any of these packed parameter sets (n, N_PAR) needs the general lane step: the
    tanh law, or a Stribeck exponent other than 1 (the fast step computes neither)."""
    pars = np.atleast_2d(pars)
    return bool(np.any((pars[:, LAW] == TANH) | (pars[:, EXPO] != 1.0)))


def run_lanes(
    states: np.ndarray,
    pars: np.ndarray,
    dt: float,
    n_transient: int,
    n_record: int,
    t_origin: float = 0.0,
    slice_steps: int = 200_000,
    threads: int | None = None,
    progress: Callable[[int], object] | None = None,
    narrow: bool | None = None,
    general: bool | None = None,
) -> EnsembleRun:
    """Integrate n runs side by side: states (n, 14), pars (n, N_PAR), one dt for all.

    The kernel is called in slices of ``slice_steps`` steps; ``progress(steps)`` (optional) hears
    how many steps per lane are done. ``threads`` sets numba's thread count for the call (1:
    serial). ``narrow`` (default: fewer than BLOCK lanes) runs each lane through the single-run
    kernel instead of padding a vector block; the two agree to rounding (~1e-13 after 40 time
    units), so a sweep chooses one for all its lanes. ``general`` (default: `needs_general` of
    these lanes) picks the vector lane step likewise.
    """
    states = np.atleast_2d(np.asarray(states, dtype=float))
    pars = np.atleast_2d(np.asarray(pars, dtype=float))
    n = states.shape[0]
    if pars.shape != (n, N_PAR) or states.shape != (n, N_STATE):
        raise ValueError(
            f"states must be (n, {N_STATE}) and pars (n, {N_PAR}); got {states.shape}, {pars.shape}"
        )
    narrow = n < BLOCK if narrow is None else narrow
    general = needs_general(pars) if general is None else general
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
            args = (state, par, t_origin, done, dt, k, n_transient, mid, MAX_ABS, acc, ring)
            if narrow:
                advance_lanes_narrow(*args)
            else:
                advance_lanes(*args, general)
            done += k
            if progress is not None:
                progress(done)
    finally:
        set_num_threads(old_threads)
    return ensemble_run(state, acc, ring, n, dt, t_origin, total)


__all__ = [
    "BLOCK",
    "MAX_ABS",
    "RING",
    "EnsembleRun",
    "LaneSummary",
    "advance_lanes",
    "advance_lanes_narrow",
    "derivs_fast",
    "derivs_vec",
    "kinematics_vec",
    "lane_step",
    "make_step_block",
    "needs_general",
    "regime_of",
    "run_lanes",
    "select_sign_law",
    "summarize_lanes",
]
