"""Fixed-step RK4 (the paper's integrator) for the reduced model.

`rk4_chunk` advances many steps in one compiled call and fills a decimated
trace; it stops before a step that would leave a state non-finite or beyond
``max_abs`` and says which state it was. The state lives in registers (a
tuple) inside the loop; the disc kinematics at t + dt/2 is shared by the two
middle stages and the one at t + dt is reused by the next step.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from stickslip.model.systems.reduced import (
    KERNEL,
    N_AUX,
    N_STATE,
    STATE_NAMES,
    as_tuple,
    axpy,
    derivs,
    disc_motion,
    kinematics,
)

AUX_NAMES = ("P", "F", "mu", "vr", "s", "stick")
CHANNELS: tuple[str, ...] = (
    "t",
    *STATE_NAMES,
    *(f"{name}_{pad}" for name in AUX_NAMES for pad in ("u", "l")),
    "v",
    "sigma",
    "w",
)
CH = {name: i for i, name in enumerate(CHANNELS)}
N_CH = len(CHANNELS)
_AUX0 = 1 + N_STATE


@KERNEL
def rk4_step(s, dt: float, par: np.ndarray, kin0, kin_half, kin1):
    """One classical RK4 step of `derivs`, with the kinematics at t, t + dt/2, t + dt."""
    half = 0.5 * dt
    k1 = derivs(s, par, kin0)[0]
    k2 = derivs(axpy(s, half, k1), par, kin_half)[0]
    k3 = derivs(axpy(s, half, k2), par, kin_half)[0]
    k4 = derivs(axpy(s, dt, k3), par, kin1)[0]
    sixth = dt / 6.0
    return (
        s[0] + sixth * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0]),
        s[1] + sixth * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1]),
        s[2] + sixth * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2]),
        s[3] + sixth * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3]),
        s[4] + sixth * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4]),
        s[5] + sixth * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5]),
        s[6] + sixth * (k1[6] + 2.0 * (k2[6] + k3[6]) + k4[6]),
        s[7] + sixth * (k1[7] + 2.0 * (k2[7] + k3[7]) + k4[7]),
        s[8] + sixth * (k1[8] + 2.0 * (k2[8] + k3[8]) + k4[8]),
        s[9] + sixth * (k1[9] + 2.0 * (k2[9] + k3[9]) + k4[9]),
        s[10] + sixth * (k1[10] + 2.0 * (k2[10] + k3[10]) + k4[10]),
        s[11] + sixth * (k1[11] + 2.0 * (k2[11] + k3[11]) + k4[11]),
        s[12] + sixth * (k1[12] + 2.0 * (k2[12] + k3[12]) + k4[12]),
        s[13] + sixth * (k1[13] + 2.0 * (k2[13] + k3[13]) + k4[13]),
    )


@KERNEL
def write_row(t: float, s, par: np.ndarray, row: np.ndarray) -> None:
    """One trace row: t, the state, per-pad P, F, mu, v_r, s, stick, then v, sigma, W."""
    aux = derivs(s, par, kinematics(t, par))[1]
    row[0] = t
    for j in range(N_STATE):
        row[1 + j] = s[j]
    for q in range(6):
        for i in range(2):
            row[_AUX0 + 2 * q + i] = aux[6 * i + q]
    v, _, sigma = disc_motion(t, par)
    row[_AUX0 + 12] = v
    row[_AUX0 + 13] = sigma
    row[_AUX0 + 14] = aux[12]


@njit(cache=True, error_model="numpy", nogil=True)
def rk4_chunk(
    state: np.ndarray,
    t_origin: float,
    step0: int,
    dt: float,
    n_steps: int,
    every: int,
    par: np.ndarray,
    out: np.ndarray,
    max_abs: float,
) -> tuple[int, int, int]:
    """Advance ``state`` in place by up to n_steps RK4 steps.

    ``step0`` steps of the run are already done: step n of this call runs from
    t_origin + (step0 + n) dt, so chunking never changes the time grid. A row goes
    to ``out`` after every ``every``-th step of the run.
    Returns (steps done, rows written, 1 + index of the failing state or 0).
    """
    s = as_tuple(state)
    rows = 0
    countdown = every - step0 % every  # steps until the next row (no division in the loop)
    kin0 = kinematics(t_origin + step0 * dt, par)
    for n in range(n_steps):
        t = t_origin + (step0 + n) * dt
        kin_half = kinematics(t + 0.5 * dt, par)
        kin1 = kinematics(t_origin + (step0 + n + 1) * dt, par)
        new = rk4_step(s, dt, par, kin0, kin_half, kin1)
        for j in range(N_STATE):
            if not abs(new[j]) < max_abs:  # catches NaN too
                for i in range(N_STATE):
                    state[i] = s[i]
                return n, rows, j + 1
        s = new
        kin0 = kin1
        countdown -= 1
        if countdown == 0:
            countdown = every
            write_row(t_origin + (step0 + n + 1) * dt, s, par, out[rows])
            rows += 1
    for i in range(N_STATE):
        state[i] = s[i]
    return n_steps, rows, 0


@njit(cache=True, error_model="numpy")
def _row(t: float, state: np.ndarray, par: np.ndarray, row: np.ndarray) -> None:
    write_row(t, as_tuple(state), par, row)


def trace_row(t: float, state: np.ndarray, par: np.ndarray) -> np.ndarray:
    """A single trace row (for the initial state)."""
    row = np.empty(N_CH)
    _row(t, state, par, row)
    return row


__all__ = ["CH", "CHANNELS", "N_AUX", "N_CH", "rk4_chunk", "rk4_step", "trace_row"]
