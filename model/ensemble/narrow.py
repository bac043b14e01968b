"""The ensemble's narrow lanes: sweeps too narrow to fill a vector block run one lane per core.

Each lane runs the single-run kernel itself (`systems.reduced.chunk`), so its numbers are, to rounding,
those of `simulate`; it collects the statistics of `ensemble.summary` from the kernel's trace
rows, as the vector blocks of `ensemble.lanes` do in their step.
"""

from __future__ import annotations

import numpy as np
from numba import prange

from stickslip.model.ensemble.summary import (
    A_ALIVE,
    A_FAIL_STEP,
    A_NREC,
    A_NSAMP,
    A_PREV_X,
    A_PREV_XD,
    A_STICK,
    A_XMAX,
    A_XMIN,
    A_XMIN1,
    A_XMIN2,
    fig8_sample,
)
from stickslip.model.jit import kernel
from stickslip.model.systems import reduced
from stickslip.model.systems.layout import CH, N_CH

NARROW_SLICE = 2048  # steps per call of the single-run kernel in a narrow lane
_CH_X, _CH_XD, _CH_STICK = CH["x_u"], CH["xd_u"], CH["stick_u"]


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

    Each lane runs the single-run kernel itself (`systems.reduced.chunk`, a trace row after every
    step), so its numbers are, to rounding, those of `simulate`; the statistics are those of the block
    step.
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
                x, xd, t = out[r, _CH_X], out[r, _CH_XD], out[r, 0] - dt
                acc[A_XMIN, j] = min(acc[A_XMIN, j], x)
                acc[A_XMAX, j] = max(acc[A_XMAX, j], x)
                h = A_XMIN1 if step < mid_step else A_XMIN2
                acc[h, j] = min(acc[h, j], x)
                acc[h + 1, j] = max(acc[h + 1, j], x)
                acc[A_STICK, j] += out[r, _CH_STICK]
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


__all__ = ["NARROW_SLICE", "advance_lanes_narrow"]
