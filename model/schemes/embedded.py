"""Embedded Runge-Kutta pairs with dense output, as data, and the compiled pieces of an adaptive step.

An `Embedded` pair is its extended Butcher tableau: the stages of a step (row ``n_stages`` is the
FSAL stage f(t + h, y_new), whose row of ``a`` is ``b``), then the extra stages its dense output
needs, the error weights, and the dense output written as polynomials in theta = (t - t_n)/h:
y(t_n + theta h) = y_n + h sum_i K_i sum_p dense[i, p] theta^(p + 1). Two pairs:

* `DOPRI5`: Dormand & Prince's 5(4) pair with Shampine's quartic dense output (Hairer, Norsett &
  Wanner, *Solving ODEs I*, Sec. II.5 and II.6; scipy's ``RK45`` holds the coefficients);
* `DOP853`: Hairer's 8(5,3) pair with its 7th-order dense output from three extra stages (ibid.,
  Sec. II.10; the coefficients of scipy's ``dop853_coefficients``), whose Horner-like form is
  turned into the polynomial form above once, exactly, at import.

`make_adaptive(tableau, rhs)` builds the compiled helpers of a step for a state held in an array
(``rhs(t, y, par, K, i)`` writes stage i's derivative into row i of K): the stages, the scaled error
norm of each pair (DOP853's combination of its 5th- and 3rd-order estimates, as Hairer's code),
the extra dense stages, the dense output, and the PI step-size factor (Gustafsson's controller as
in Hairer's codes: fac = err^-(1/k - 0.75 beta) err_prev^beta, k = error order + 1).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.integrate._ivp.dop853_coefficients as dop853
from numpy.polynomial import polynomial as npoly
from scipy.integrate import RK45

from stickslip.model.jit import inline, leaf

SAFETY = 0.9  # the step-size factor's safety
MIN_FACTOR, MAX_FACTOR = 0.2, 10.0  # the most a step may shrink or grow at once
ERR_FLOOR = 1e-4  # the smallest previous error the PI controller remembers (Hairer's facold)


@dataclass(frozen=True, eq=False)
class Embedded:
    """An explicit embedded pair with dense output (see the module docstring); checks itself."""

    name: str
    order: int  # of the propagated solution
    error_order: int  # of the error estimate
    n_stages: int  # stages of one step, the FSAL stage not counted
    a: np.ndarray  # (n_ext, n_ext), strictly lower triangular
    c: np.ndarray  # (n_ext,)
    e: np.ndarray  # (n_stages + 1,): the error estimate h sum e_i K_i (DOP853: the 5th-order one)
    dense: np.ndarray  # (n_ext, degree)
    e3: np.ndarray | None = None  # DOP853's 3rd-order estimate, which its error norm combines
    beta: float = 0.04  # the PI controller's memory

    def __post_init__(self) -> None:
        n_ext = self.c.size
        if self.a.shape != (n_ext, n_ext) or np.any(np.triu(self.a) != 0.0):
            raise ValueError(f"{self.name}: a must be ({n_ext}, {n_ext}) strictly lower triangular")
        if np.max(np.abs(self.a.sum(axis=1) - self.c)) > 1e-14:
            raise ValueError(f"{self.name}: the rows of a must sum to c")
        if abs(self.b.sum() - 1.0) > 1e-14 or self.c[self.n_stages] != 1.0:
            raise ValueError(f"{self.name}: the weights must sum to 1 and the FSAL stage sit at c = 1")
        if np.max(np.abs(self.dense.sum(axis=1)[: self.n_stages] - self.b)) > 1e-13:
            raise ValueError(f"{self.name}: the dense output at theta = 1 must be the step")

    @property
    def b(self) -> np.ndarray:
        """The weights of the propagated solution (the FSAL stage's row of a)."""
        return self.a[self.n_stages, : self.n_stages]

    @property
    def n_ext(self) -> int:
        """Stages the dense output uses, the FSAL one included."""
        return self.c.size


def _dopri5() -> Embedded:
    s = RK45.n_stages
    a = np.zeros((s + 1, s + 1))
    a[:s, : s - 1], a[s, :s] = RK45.A, RK45.B
    c = np.append(RK45.C, 1.0)
    return Embedded("dopri5", 5, 4, s, a, c, np.array(RK45.E, dtype=float), np.array(RK45.P, dtype=float))


def _dop853_dense() -> np.ndarray:
    """DOP853's dense output (Hairer's contd8, scipy's Dop853DenseOutput) as polynomial weights.

    Its F_0 .. F_6 are linear in the stages (F_0 = dy, F_1 = h f_0 - dy, F_2 = 2 dy - h (f_0 + f_new),
    F_3.. = h D K) and y - y_n = sum_j F_j w_j(theta) with w_j from its nested product in theta and
    1 - theta; here w_j is expanded once and the weights collected per stage.
    """
    n_ext, s = dop853.N_STAGES_EXTENDED, dop853.N_STAGES
    b = np.zeros(n_ext)
    b[:s] = dop853.B
    unit = np.eye(n_ext)
    f_of_k = [b, unit[0] - b, 2.0 * b - unit[0] - unit[s], *dop853.D]  # F_j = h f_of_k[j] . K
    n_f = len(f_of_k)
    dense = np.zeros((n_ext, n_f + 1))
    for j in range(n_f):  # w_j: the nested product with F_j = 1, the others 0
        w: np.ndarray = np.zeros(1)
        for i, k in enumerate(reversed(range(n_f))):
            w = npoly.polyadd(w, [1.0 if k == j else 0.0])
            w = npoly.polymul(w, [0.0, 1.0] if i % 2 == 0 else [1.0, -1.0])
        w = np.pad(w, (0, n_f + 1 - w.size))
        dense += np.outer(f_of_k[j], w)
    if np.max(np.abs(dense[:, 0])) > 1e-15:
        raise ValueError("DOP853's dense output must vanish at theta = 0")
    return np.ascontiguousarray(dense[:, 1:])


def _dop853() -> Embedded:
    n_ext, s = dop853.N_STAGES_EXTENDED, dop853.N_STAGES
    a = np.array(dop853.A[:n_ext, :n_ext], dtype=float)
    e5, e3 = np.array(dop853.E5, dtype=float), np.array(dop853.E3, dtype=float)
    return Embedded("dop853", 8, 7, s, a, np.array(dop853.C, dtype=float), e5, _dop853_dense(), e3)


#: The pairs by name (`integrator` of `simulate`).
DOPRI5 = _dopri5()
DOP853 = _dop853()
PAIRS = {"dopri5": DOPRI5, "dop853": DOP853}


def nonzero_columns(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(columns, counts) of a 2-D array: each row's nonzero columns in ascending order (padded with
    0) and how many."""
    mask = rows != 0.0
    counts = mask.sum(axis=1).astype(np.int64)
    cols = np.zeros((rows.shape[0], max(1, int(counts.max(initial=0)))), dtype=np.int64)
    for i, row in enumerate(mask):
        nz = np.flatnonzero(row)
        cols[i, : nz.size] = nz
    return cols, counts


def make_adaptive(tableau: Embedded, rhs: Callable[..., Any], vectorised: bool = False) -> Any:
    """The compiled helpers of ``tableau`` for ``rhs(t, y, par, K, i)`` (writes row i of K).

    Returns a namespace-like tuple ``(stages, error_norm, dense_at, factor)``:

    * ``stages(t, y, h, par, K, y_stage, lo, hi)``: stages lo .. hi - 1 (stage 0 needs h = 0; the
      step is 1 .. n_stages + 1, the FSAL stage last, so ``y_stage`` ends holding y_new; the dense
      output's extra stages are n_stages + 1 .. n_ext);
    * ``error_norm(y, y_new, h, K, rtol, atol)``: the scaled norm of the step's error (<= 1: accept);
    * ``dense_at(theta, y, h, K, out)``: y(t + theta h) into ``out`` (the extra stages computed);
    * ``factor(err, err_prev)``: the PI controller's step-size factor after an accepted step.

    ``vectorised`` (a long state: the FD disc's 12 + 2p) sums each stage over the tableau's nonzero
    coefficients one stage at a time over the whole state, a loop the compiler vectorises, instead of
    one entry at a time over the stages, a chain of dependent multiply-adds (at p = 50 that chain
    made dop853's evaluation cost twice dopri5's). The terms and their order per entry are the same
    (bitwise equal under NUMBA_DISABLE_JIT); compiled, the fused multiply-adds may round apart, so
    the reduced model keeps the plain sums its tests were fitted on.
    """
    a, c, e = tableau.a, tableau.c, tableau.e
    e3 = np.zeros_like(e) if tableau.e3 is None else tableau.e3
    has_e3 = tableau.e3 is not None
    dense = tableau.dense
    n_dense, degree, n_err = dense.shape[0], dense.shape[1], e.size
    k_exp = 1.0 / (tableau.error_order + 1)
    alpha, beta = k_exp - 0.75 * tableau.beta, tableau.beta
    a_cols, a_count = nonzero_columns(a)

    def plain_stages(t, y, h, par, K, y_stage, lo, hi):  # type: ignore[no-untyped-def]
        n = y.size
        n4 = n - n % 4
        for i in range(lo, hi):
            # four entries at a time: four independent chains of multiply-adds instead of one
            # (each entry's terms in the same order: the same numbers). Its gain is at the noise:
            # one chain per entry measured 0-10 % slower (session 13, docs/integration.md)
            for j in range(0, n4, 4):
                s0, s1, s2, s3 = 0.0, 0.0, 0.0, 0.0
                for m in range(i):
                    aim = a[i, m]
                    s0 += aim * K[m, j]
                    s1 += aim * K[m, j + 1]
                    s2 += aim * K[m, j + 2]
                    s3 += aim * K[m, j + 3]
                y_stage[j] = y[j] + h * s0
                y_stage[j + 1] = y[j + 1] + h * s1
                y_stage[j + 2] = y[j + 2] + h * s2
                y_stage[j + 3] = y[j + 3] + h * s3
            for j in range(n4, n):
                acc = 0.0
                for m in range(i):
                    acc += a[i, m] * K[m, j]
                y_stage[j] = y[j] + h * acc
            rhs(t + c[i] * h, y_stage, par, K, i)

    def vector_stages(t, y, h, par, K, y_stage, lo, hi):  # type: ignore[no-untyped-def]
        n = y.size
        for i in range(lo, hi):
            for j in range(n):
                y_stage[j] = 0.0
            for q in range(a_count[i]):
                m = a_cols[i, q]
                coef = a[i, m]
                for j in range(n):
                    y_stage[j] += coef * K[m, j]
            for j in range(n):
                y_stage[j] = y[j] + h * y_stage[j]
            rhs(t + c[i] * h, y_stage, par, K, i)

    # a leaf, called at each of the kernel's places that need stages, with ``rhs`` compiled into it
    # once (an inline ``rhs`` then costs no call per stage, and no copy per place)
    stages = leaf(vector_stages if vectorised else plain_stages)

    @inline
    def error_norm(y, y_new, h, K, rtol, atol):  # type: ignore[no-untyped-def]
        n = y.size
        sum5, sum3 = 0.0, 0.0
        for j in range(n):
            scale = atol + rtol * max(abs(y[j]), abs(y_new[j]))
            err5, err3 = 0.0, 0.0
            for m in range(n_err):
                err5 += e[m] * K[m, j]
                err3 += e3[m] * K[m, j]
            sum5 += (err5 / scale) ** 2
            sum3 += (err3 / scale) ** 2
        if has_e3:  # Hairer's DOP853: err5^2 / sqrt(err5^2 + 0.01 err3^2), times |h|
            denom = sum5 + 0.01 * sum3
            return 0.0 if denom == 0.0 else abs(h) * sum5 / math.sqrt(denom * n)
        return abs(h) * math.sqrt(sum5 / n)

    @inline
    def dense_at(theta, y, h, K, out):  # type: ignore[no-untyped-def]
        n = y.size
        w = np.empty(n_dense)
        for i in range(n_dense):
            acc = 0.0
            for p in range(degree - 1, -1, -1):
                acc = acc * theta + dense[i, p]
            w[i] = acc * theta
        for j in range(n):
            acc = 0.0
            for i in range(n_dense):
                acc += w[i] * K[i, j]
            out[j] = y[j] + h * acc

    @inline
    def factor(err, err_prev):  # type: ignore[no-untyped-def]
        if err == 0.0:
            return MAX_FACTOR
        fac = SAFETY * err**-alpha * err_prev**beta
        return min(MAX_FACTOR, max(MIN_FACTOR, fac))

    return stages, error_norm, dense_at, factor


@inline
def slope_roots(p0: float, p1: float, m0: float, m1: float) -> tuple[float, float]:
    """The theta in (0, 1) where the cubic Hermite through (p0, slope m0) at 0 and (p1, m1) at 1 has
    zero slope (-1 where there is none): the roots of a theta^2 + b theta + m0."""
    a = 6.0 * (p0 - p1) + 3.0 * (m0 + m1)
    b = -6.0 * (p0 - p1) - 4.0 * m0 - 2.0 * m1
    r1, r2 = -1.0, -1.0
    if a == 0.0:
        if b != 0.0:
            r1 = -m0 / b
    else:
        disc = b * b - 4.0 * a * m0
        if disc >= 0.0:
            q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
            r1 = q / a
            if q != 0.0:
                r2 = m0 / q
    return (r1 if 0.0 < r1 < 1.0 else -1.0), (r2 if 0.0 < r2 < 1.0 else -1.0)


@inline
def hermite(theta: float, p0: float, p1: float, m0: float, m1: float) -> float:
    """The cubic Hermite through (p0, m0) at 0 and (p1, m1) at 1, at theta."""
    t2, t3 = theta * theta, theta * theta * theta
    return (
        (2.0 * t3 - 3.0 * t2 + 1.0) * p0
        + (t3 - 2.0 * t2 + theta) * m0
        + (3.0 * t2 - 2.0 * t3) * p1
        + (t3 - t2) * m1
    )


__all__ = [
    "DOP853",
    "DOPRI5",
    "PAIRS",
    "Embedded",
    "hermite",
    "make_adaptive",
    "nonzero_columns",
    "slope_roots",
]
