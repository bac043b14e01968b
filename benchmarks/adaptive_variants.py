"""Where an evaluation of dop853's kernel spends its time: the kernel rebuilt with one elementary
function of the frozen equations swapped (docs/integration.md, "Where an evaluation's time goes").

    taskset -c 1 .venv/bin/python benchmarks/adaptive_variants.py [VARIANT ...]

tanh law, v = 1, t = 0 .. 10 at rtol 1e-9 (atol 1e-11), 100 rows; the kernel alone, best of 25.
The variants are `systems.reduced.make_equations`' arguments (and a cached clock): ``same`` ones
give bitwise the same numbers, ``near`` ones round apart, ``bound`` ones are wrong physics that
bound what removing a function would save. The machine's speed drifts: compare with ``base``
measured in the same call. Each variant compiles its own kernel once (~20 s, cached).
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

import numpy as np

from stickslip.model.description.friction import LAW_CODES, TANH, stribeck_mu
from stickslip.model.description.params import Params
from stickslip.model.ensemble import vecmath as vm
from stickslip.model.integration import adaptive as ad
from stickslip.model.integration import modes as md
from stickslip.model.jit import inline
from stickslip.model.schemes.embedded import PAIRS
from stickslip.model.systems import reduced as rd
from stickslip.model.systems.build import build

CELL = 0.2  # the cached clock's grid of angles (rad)
CLK = rd.N_PAR  # its three slots after the packed coefficients, before the two frozen modes: cell, sin, cos


@inline
def tilt_by_products(a):  # type: ignore[no-untyped-def]
    """`sincos_small`'s series with products by reciprocals (same: |tilt| < 0.1 never reaches libm)."""
    z = a * a
    sn = a * (1.0 - z * (1 / 6.0) * (1.0 - z * (1 / 20.0) * (1.0 - z * (1 / 42.0) * (1.0 - z * (1 / 72.0)))))
    cz = 1.0 - z * (1 / 12.0) * (1.0 - z * (1 / 30.0) * (1.0 - z * (1 / 56.0) * (1.0 - z * (1 / 90.0))))
    return sn, 1.0 - z * 0.5 * cz


def sign_with(tanh: Any) -> Any:
    """`modes.frozen_sign` with ``tanh`` for the tanh law."""

    @inline
    def sign(v_r, law, eps, v_stick, s_req):  # type: ignore[no-untyped-def]
        if law == md.STUCK:
            return s_req, True
        if law == md.SLIP_UP:
            return 1.0, False
        if law == md.SLIP_DOWN:
            return -1.0, False
        if law == TANH:
            return tanh(v_r / eps), False
        return (1.0 if v_r > 0.0 else (-1.0 if v_r < 0.0 else 0.0)), False

    return sign


@inline
def tanh_guarded(z):  # type: ignore[no-untyped-def]
    return math.copysign(1.0, z) if abs(z) >= 22.0 else math.tanh(z)  # libm's own +-1 beyond 22


@inline
def tanh_exp(z):  # type: ignore[no-untyped-def]
    """tanh by one exp (libm's tanh goes through expm1, ~3 times the cost): absolute error ~1e-16."""
    e = math.exp(-2.0 * abs(z))
    return math.copysign((1.0 - e) / (1.0 + e), z)


@inline
def tanh_only(par, side):  # type: ignore[no-untyped-def]
    return TANH


@inline
def cached_clock(t, par):  # type: ignore[no-untyped-def]
    """`kinematics` with sin/cos by angle addition from the nearest grid angle (libm, cached in par)."""
    v, vdot, sigma = rd.disc_motion(t, par)
    angle = 2.0 * math.pi * sigma / par[rd.LENGTH] + 0.25 * math.pi
    k = math.floor(angle * (1.0 / CELL) + 0.5)
    if k != par[CLK]:
        par[CLK], par[CLK + 1], par[CLK + 2] = k, math.sin(k * CELL), math.cos(k * CELL)
    d = angle - k * CELL
    z = d * d
    sd = d * (1.0 - z / 6.0 * (1.0 - z / 20.0 * (1.0 - z / 42.0 * (1.0 - z / 72.0 * (1.0 - z / 110.0)))))
    cd = 1.0 - z / 2.0 * (1.0 - z / 12.0 * (1.0 - z / 30.0 * (1.0 - z / 56.0 * (1.0 - z / 90.0))))
    sn, cs = par[CLK + 1] * cd + par[CLK + 2] * sd, par[CLK + 2] * cd - par[CLK + 1] * sd
    return v, vdot, sn, 2.0 * sn * cs


@inline
def no_clock(a):  # type: ignore[no-untyped-def]
    return 0.7 + 1e-9 * a, 0.7 - 1e-9 * a


@inline
def no_exp(v_r, f_s, f_c, inv_v_s, expo):  # type: ignore[no-untyped-def]
    return f_c + (f_s - f_c) / (1.0 + abs(v_r) * inv_v_s)


@inline
def no_tanh(v_r, law, eps, v_stick, s_req):  # type: ignore[no-untyped-def]
    z = v_r / eps
    return z / math.sqrt(1.0 + z * z), False


VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "base": ("same", {}),
    "tanh-only": ("same", {"pad_law": tanh_only}),
    "tanh-guard": ("same", {"sign_law": sign_with(tanh_guarded)}),
    "tilt-products": ("same", {"sincos_tilt": tilt_by_products}),
    "tanh-exp": ("near", {"sign_law": sign_with(tanh_exp)}),
    "cached-clock": ("near", {"kinematics": cached_clock}),
    "vecmath": (
        "near",
        {"sign_law": sign_with(vm.tanh_poly), "mu_law": vm.stribeck_mu_poly, "sincos": vm.sincos_poly},
    ),
    "no-clock": ("bound", {"sincos": no_clock}),
    "no-tanh": ("bound", {"sign_law": no_tanh}),
    "no-exp": ("bound", {"mu_law": no_exp}),
    "none": ("bound", {"sincos": no_clock, "sign_law": no_tanh, "mu_law": no_exp}),
}


def kernel(name: str, kw: dict[str, Any]) -> Any:
    eq = rd.make_equations(
        kw.get("mu_law", stribeck_mu),
        kw.get("sign_law", md.frozen_sign),
        kw.get("sincos_tilt", rd.sincos_small),
        kw.get("sincos", rd.libm_sincos),
        pad_law=kw.get("pad_law", md.frozen_law),
    )
    kin, derivs = kw.get("kinematics", eq.kinematics), eq.derivs

    def _rhs(t, y, par, K, i):  # type: ignore[no-untyped-def]
        ds = derivs(rd.as_tuple(y), par, kin(t, par))[0]
        for j in range(14):
            K[i, j] = ds[j]

    field = ad.AdaptiveField("reduced", inline(_rhs), md.region, ad.sample_row, ("tanh",), True)
    return ad.make_advance(PAIRS["dop853"], f"bench.variant.{name}", field)


def main() -> None:
    names = sys.argv[1:] or list(VARIANTS)
    base = Params({"friction": "tanh", "v": 1.0, "t_end": 10.0})
    system = build(base)
    sample_t = np.arange(1, 101) * 0.1
    finals: dict[str, np.ndarray] = {}
    for name in names:
        kind, kw = VARIANTS[name]
        advance, best = kernel(name, kw), np.inf
        for _ in range(25):
            par = system.with_speed_law(base.v, base.decel, 0.0, 0.0)
            packed = md.frozen_pack(np.r_[par, np.nan, 0.0, 0.0], LAW_CODES["tanh"])  # modes last
            state, counts = system.initial_state(), np.zeros(ad.N_STATS, dtype=np.int64)
            ctl = np.array([0.0, base.dt, ad.ERR_FLOOR, -1.0, -1.0])
            out = np.empty((sample_t.size, ad.N_CH))
            t0 = time.perf_counter()
            advance(state, ctl, packed, 10.0, sample_t, out, out[:, :0], counts, 1e12, 1e-9, 1e-11)
            best = min(best, time.perf_counter() - t0)
        finals[name] = np.r_[state, out.ravel()]
        same = (
            f"  bitwise as base: {np.array_equal(finals[name], finals['base'])}" if "base" in finals else ""
        )
        print(
            f"{name:14s} ({kind:5s}) {best * 1e3:6.3f} ms  {counts[ad.EVALS]:6d} evaluations"
            f"  {best / counts[ad.EVALS] * 1e9:6.1f} ns each{same}",
            flush=True,
        )


if __name__ == "__main__":
    main()
