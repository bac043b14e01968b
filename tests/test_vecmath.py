"""The ensemble's vectorisable elementary functions (`ensemble.vecmath`), compiled, against numpy on
their documented ranges: the largest error over many points, and the edge values."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from numba import njit

from stickslip.model.description.friction import stribeck_mu
from stickslip.model.ensemble import vecmath as V

RNG = np.random.default_rng(7)
N = 50_000


@njit
def _apply(f, xs):  # type: ignore[no-untyped-def]
    out = np.empty_like(xs)
    for i in range(xs.size):
        out[i] = f(xs[i])
    return out


@njit
def _apply_pair(f, xs):  # type: ignore[no-untyped-def]
    out = np.empty((2, xs.size))
    for i in range(xs.size):
        out[0, i], out[1, i] = f(xs[i])
    return out


@njit
def _apply2(f, xs, ys):  # type: ignore[no-untyped-def]
    out = np.empty_like(xs)
    for i in range(xs.size):
        out[i] = f(xs[i], ys[i])
    return out


def ulps(got: np.ndarray, want: np.ndarray) -> float:
    """The largest error in units of the last place of the reference."""
    return float(np.max(np.abs(got - want) / np.spacing(np.abs(want))))


def test_exp_on_its_range_and_beyond() -> None:
    x = np.r_[RNG.uniform(-708.0, 708.0, N), RNG.uniform(-1.0, 1.0, N), 0.0, -708.0, 708.0, 1e-300, -1e-300]
    assert ulps(_apply(V.exp_poly, x), np.exp(x)) <= 2.0
    assert _apply(V.exp_poly, np.array([0.0]))[0] == 1.0
    assert np.all(_apply(V.exp_poly, np.array([-708.0001, -800.0, -1e6, -np.inf])) == 0.0)


def test_exp_of_the_negative_axis_floored_at_minus_40() -> None:
    x = np.r_[-RNG.uniform(0.0, 40.0, N), -np.logspace(-300, math.log10(40.0), 500), 0.0, -40.0]
    assert ulps(_apply(V.exp_neg_poly, x), np.exp(np.maximum(x, V.EXP_NEG_FLOOR))) <= 3.0
    beyond = _apply(V.exp_neg_poly, np.array([-40.5, -1e3, -np.inf]))
    assert np.all(beyond == _apply(V.exp_neg_poly, np.array([-40.0])))
    assert _apply(V.exp_neg_poly, np.array([0.0]))[0] == 1.0


def test_expm1_of_the_negative_axis() -> None:
    x = np.r_[-RNG.uniform(0.0, 40.0, N), -np.logspace(-300, 0, 2000), -V.LN2, -np.nextafter(V.LN2, 0.0), 0.0]
    assert ulps(_apply(V.expm1_poly, x), np.expm1(x)) <= 3.0
    assert _apply(V.expm1_poly, np.array([-0.0, 0.0])).tolist() == [0.0, 0.0]


def test_log_of_every_normal_number() -> None:
    x = np.r_[np.exp(RNG.uniform(-700.0, 700.0, N)), RNG.uniform(0.5, 2.0, N), 1.0, 2.0, 0.5]
    x = np.r_[x, np.finfo(float).tiny, np.finfo(float).max, math.sqrt(2.0), np.nextafter(math.sqrt(2.0), 2.0)]
    got, want = _apply(V.log_poly, x), np.log(x)
    assert np.max(np.abs(got - want) / np.maximum(np.abs(want), 1.0)) <= 2.5e-16
    assert _apply(V.log_poly, np.array([1.0]))[0] == 0.0


def test_pow_of_the_stribeck_exponents() -> None:
    r = np.r_[RNG.uniform(0.0, 50.0, N), np.logspace(-12, 2, 1000)]
    expo = RNG.uniform(0.3, 3.0, r.size)
    got, want = _apply2(V.pow_poly, r, expo), r**expo
    assert np.max(np.abs(got - want) / want) < 2e-14  # exp(expo ln r) loses |expo ln r| ulps
    assert _apply2(V.pow_poly, np.array([0.0, 1.0]), np.array([1.5, 1.5])).tolist() == [0.0, 1.0]


@pytest.mark.parametrize("scale", [math.pi / 4, 1.0, 1e2, 3e5])
def test_sin_cos_with_range_reduction(scale: float) -> None:
    a = np.r_[RNG.uniform(-scale, scale, N), 0.0, -0.0]
    sn, cs = _apply_pair(V.sincos_poly, a)
    assert np.max(np.abs(sn - np.sin(a))) < 2.3e-16
    assert np.max(np.abs(cs - np.cos(a))) < 2.3e-16
    assert np.array_equal(_apply(V.sin_poly, a), sn)
    assert np.array_equal(_apply(V.cos_poly, a), cs)


def test_sin_cos_at_the_quadrant_boundaries() -> None:
    k = np.arange(-64, 65, dtype=float)
    a = np.r_[k * (math.pi / 2), k * (math.pi / 2) + math.pi / 4, k * (math.pi / 2) - math.pi / 4]
    sn, cs = _apply_pair(V.sincos_poly, a)
    assert np.max(np.abs(sn - np.sin(a))) < 2.3e-16
    assert np.max(np.abs(cs - np.cos(a))) < 2.3e-16
    assert _apply_pair(V.sincos_poly, np.array([0.0]))[:, 0].tolist() == [0.0, 1.0]


def test_sin_cos_of_the_tilt() -> None:
    a = np.r_[RNG.uniform(-0.1, 0.1, N), np.logspace(-300, -1, 600), -np.logspace(-300, -1, 600)]
    sn, cs = _apply_pair(V.sincos_tilt, a)
    assert ulps(sn, np.sin(a)) <= 2.0
    assert np.max(np.abs(cs - np.cos(a))) < 2.3e-16
    assert _apply_pair(V.sincos_tilt, np.array([0.0]))[:, 0].tolist() == [0.0, 1.0]


def test_tanh_everywhere() -> None:
    z = np.r_[RNG.uniform(-30.0, 30.0, N), np.logspace(-300, 1.5, 2000), -np.logspace(-300, 1.5, 2000)]
    got, want = _apply(V.tanh_poly, z), np.tanh(z)
    assert np.max(np.abs(got - want) / np.maximum(np.abs(want), 1e-300)) < 1e-15
    edges = _apply(V.tanh_poly, np.array([0.0, 20.0, -20.0, 1e3, -np.inf]))
    assert edges.tolist() == [0.0, 1.0, -1.0, 1.0, -1.0]
    assert math.isnan(_apply(V.no_tanh, np.array([0.5]))[0])


@njit
def _mu(f, v_r, expo):  # type: ignore[no-untyped-def]
    out = np.empty_like(v_r)
    for i in range(v_r.size):
        out[i] = f(v_r[i], 0.5, 0.3, 1.0 / 0.7, expo[i])
    return out


@pytest.mark.parametrize(
    ("name", "expo"), [("stribeck_mu_poly", 1.0), ("stribeck_mu_poly", 1.5), ("stribeck_mu_tustin", 1.0)]
)
def test_stribeck_laws_are_eq6(name: str, expo: float) -> None:
    """Eq. (6) on the polynomial exp and pow against `friction.stribeck_mu` (libm), any sign of v_r."""
    f: Callable[..., float] = getattr(V, name)
    v_r = np.r_[RNG.normal(0.0, 3.0, N), np.logspace(-12, 1.5, 500), -np.logspace(-12, 1.5, 500), 0.0]
    e = np.full(v_r.size, expo)
    got, want = _mu(f, v_r, e), _mu(stribeck_mu, v_r, e)
    assert np.max(np.abs(got - want) / want) < 2e-15


@njit
def _bits(x, k):  # type: ignore[no-untyped-def]
    return V.as_int(x), V.as_float(k)


def test_bit_casts_are_numpy_views() -> None:
    for x in (1.0, -2.5, 0.0, -0.0, np.inf, 5e-324):
        k = np.array(x).view(np.int64)[()]
        got_k, got_x = _bits(x, k)
        assert got_k == k
        assert np.array(got_x).view(np.int64)[()] == k
