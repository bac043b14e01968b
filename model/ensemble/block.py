"""Lane access to the ensemble's flat block arrays: row r of lane i at r * BLOCK + i.

Every access is written out at a constant offset (r * BLOCK folds to a constant), so each is a
unit-stride vector load or store across the lanes of a block, and the lane loop vectorises. A
loop over a tuple's entries (or numba's `to_fixed_tuple` on a strided view) indexes the tuple
at run time and stops the vectoriser: measured 9x slower (`benchmarks/ab_ensemble.py`). The
widths are the reduced model's: N_STATE = 14 states, N_PAR = 35 packed parameters, 4 clock
values; a test checks them against `systems.reduced` and `systems.layout`.
"""

from __future__ import annotations

import numpy as np

from stickslip.model.jit import inline

#: Lanes per parallel block; runs are padded to a multiple of it (two AVX-512 vectors of doubles).
BLOCK = 16
B = BLOCK
#: The widths written out below (checked against the model by tests/test_ensemble.py).
WIDTHS = {"state": 14, "par": 35, "kin": 4}


@inline
def lane_state(a: np.ndarray, i: int):  # type: ignore[no-untyped-def]
    """Lane i's 14 states as a tuple."""
    return (
        a[0 * B + i],
        a[1 * B + i],
        a[2 * B + i],
        a[3 * B + i],
        a[4 * B + i],
        a[5 * B + i],
        a[6 * B + i],
        a[7 * B + i],
        a[8 * B + i],
        a[9 * B + i],
        a[10 * B + i],
        a[11 * B + i],
        a[12 * B + i],
        a[13 * B + i],
    )


@inline
def lane_par(a: np.ndarray, i: int):  # type: ignore[no-untyped-def]
    """Lane i's 35 packed parameters as a tuple."""
    return (
        a[0 * B + i],
        a[1 * B + i],
        a[2 * B + i],
        a[3 * B + i],
        a[4 * B + i],
        a[5 * B + i],
        a[6 * B + i],
        a[7 * B + i],
        a[8 * B + i],
        a[9 * B + i],
        a[10 * B + i],
        a[11 * B + i],
        a[12 * B + i],
        a[13 * B + i],
        a[14 * B + i],
        a[15 * B + i],
        a[16 * B + i],
        a[17 * B + i],
        a[18 * B + i],
        a[19 * B + i],
        a[20 * B + i],
        a[21 * B + i],
        a[22 * B + i],
        a[23 * B + i],
        a[24 * B + i],
        a[25 * B + i],
        a[26 * B + i],
        a[27 * B + i],
        a[28 * B + i],
        a[29 * B + i],
        a[30 * B + i],
        a[31 * B + i],
        a[32 * B + i],
        a[33 * B + i],
        a[34 * B + i],
    )


@inline
def lane_kin(a: np.ndarray, i: int):  # type: ignore[no-untyped-def]
    """Lane i's 4 clock values as a tuple."""
    return (
        a[0 * B + i],
        a[1 * B + i],
        a[2 * B + i],
        a[3 * B + i],
    )


@inline
def store_state(a: np.ndarray, i: int, v) -> None:  # type: ignore[no-untyped-def]
    """Lane i's 14 states from the tuple v."""
    a[0 * B + i] = v[0]
    a[1 * B + i] = v[1]
    a[2 * B + i] = v[2]
    a[3 * B + i] = v[3]
    a[4 * B + i] = v[4]
    a[5 * B + i] = v[5]
    a[6 * B + i] = v[6]
    a[7 * B + i] = v[7]
    a[8 * B + i] = v[8]
    a[9 * B + i] = v[9]
    a[10 * B + i] = v[10]
    a[11 * B + i] = v[11]
    a[12 * B + i] = v[12]
    a[13 * B + i] = v[13]


@inline
def store_kin(a: np.ndarray, i: int, v) -> None:  # type: ignore[no-untyped-def]
    """Lane i's 4 clock values from the tuple v."""
    a[0 * B + i] = v[0]
    a[1 * B + i] = v[1]
    a[2 * B + i] = v[2]
    a[3 * B + i] = v[3]


@inline
def inside(v, m: float) -> bool:  # type: ignore[no-untyped-def]
    """Every one of the 14 states finite and inside (-m, m) (NaN fails)."""
    return (
        (abs(v[0]) < m)
        & (abs(v[1]) < m)
        & (abs(v[2]) < m)
        & (abs(v[3]) < m)
        & (abs(v[4]) < m)
        & (abs(v[5]) < m)
        & (abs(v[6]) < m)
        & (abs(v[7]) < m)
        & (abs(v[8]) < m)
        & (abs(v[9]) < m)
        & (abs(v[10]) < m)
        & (abs(v[11]) < m)
        & (abs(v[12]) < m)
        & (abs(v[13]) < m)
    )


@inline
def choose(ok: bool, new, old):  # type: ignore[no-untyped-def]
    """The 14 states of ``new`` if ok, else those of ``old`` (selects, no branch)."""
    return (
        new[0] if ok else old[0],
        new[1] if ok else old[1],
        new[2] if ok else old[2],
        new[3] if ok else old[3],
        new[4] if ok else old[4],
        new[5] if ok else old[5],
        new[6] if ok else old[6],
        new[7] if ok else old[7],
        new[8] if ok else old[8],
        new[9] if ok else old[9],
        new[10] if ok else old[10],
        new[11] if ok else old[11],
        new[12] if ok else old[12],
        new[13] if ok else old[13],
    )


__all__ = [
    "BLOCK",
    "WIDTHS",
    "choose",
    "inside",
    "lane_kin",
    "lane_par",
    "lane_state",
    "store_kin",
    "store_state",
]
