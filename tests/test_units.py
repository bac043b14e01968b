"""model.description.units: dimensionless units against hand-computed SI values, following Params."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from stickslip.model.description.params import Params
from stickslip.model.description.units import Units


def hand_sqrt_eta0(e: float, i: float, rho: float, a: float, l: float, h: float) -> float:
    """√η0 = √(EI / (ρ A L² h²)) of Eq. (3), written out again by hand."""
    return math.sqrt(e * i / (rho * a * l**2 * h**2))


def test_table1_values_by_hand() -> None:
    u = Units.of(Params())
    # Table 1: E = 196 GPa, I = 1.7e-8 m^4, rho = 7800 kg/m^3, A = 8e-4 m^2, L = 1 m, h = 16 mm
    assert u.sqrt_eta0 == pytest.approx(hand_sqrt_eta0(196e9, 1.7e-8, 7.8e3, 8e-4, 1.0, 0.016), rel=1e-12)
    assert u.second_per_unit == pytest.approx(0.6924e-3, rel=1e-3)  # "about 0.69 ms"
    assert u.seconds(100.0) == pytest.approx(69.24e-3, rel=1e-3)  # a t_end = 100 run: 69 ms
    assert u.hz(3.09) == pytest.approx(4463, rel=1e-3)  # the v = 1 stick-slip: ~4.46 kHz, squeal
    assert u.rate_per_s(0.22) == pytest.approx(0.22 * 1444.2, rel=1e-4)
    assert u.x_mm(0.0556) == pytest.approx(55.6, rel=1e-12)  # x = X/L, L = 1 m
    assert u.y_mm(1e-3) == pytest.approx(0.016, rel=1e-12)  # y = Y/h, h = 16 mm
    assert u.speed_m_s(1.0) == pytest.approx(1444.2, rel=1e-4)  # v = 1 is ~1444 m/s of surface speed


def test_force_scale_is_the_papers_h() -> None:
    """Eq. (3): P̄ = P/h. At the preload the pad's spring K_y and the contact spring K_en are in
    series, squeezed by Δ·h in all, so each carries K_y K_en / (K_y + K_en) · Δ h newtons: with
    Table 1's K_y = K_en = 3.0e4 kN/m, Δ = 14.59 and h = 16 mm that is 1.5e7 · 0.23344 = 3.5016 MN.
    The model's P̄ there (K_en times the contact's y_static) must convert to exactly that."""
    p = Params()
    u = Units.of(p)
    p_bar = p.k_en * p.y_static  # what the kernels compute at the preload (N per m of h)
    assert u.force_n(p_bar) == pytest.approx(3.5016e6, rel=1e-4)
    assert u.force_kn(p_bar) == pytest.approx(3501.6, rel=1e-4)
    # the same force from Eq. (4b)'s other side: the pad's spring K_y (Δ - y_static) h, in N
    assert u.force_n(p_bar) == pytest.approx(p.k_y * (p.delta - p.y_static) * p.h, rel=1e-12)
    assert u.force_n(np.array([1.0, -2.0])) == pytest.approx([0.016, -0.032], rel=1e-12)


def test_round_trip_of_time_and_frequency() -> None:
    u = Units.of(Params())
    # a period of T units is T/sqrt(eta0) s; its frequency 1/T per unit is sqrt(eta0)/T Hz
    assert u.hz(1.0 / 0.3236) * u.seconds(0.3236) == pytest.approx(1.0, rel=1e-14)


@pytest.mark.parametrize(
    "change",
    [{"l": 0.5}, {"h": 0.008}, {"e": 98e9}, {"rho": 2.7e3}, {"i_beam": 3.4e-8}, {"area": 4e-4}],
)
def test_conversions_follow_params(change: dict[str, float]) -> None:
    base, p = Units.of(Params()), Units.of(Params(change))
    v = {"e": 196e9, "i": 1.7e-8, "rho": 7.8e3, "a": 8e-4, "l": 1.0, "h": 0.016}
    key = {"i_beam": "i", "area": "a"}
    for k, val in change.items():
        v[key.get(k, k)] = val
    s = hand_sqrt_eta0(**v)
    assert p.sqrt_eta0 == pytest.approx(s, rel=1e-12)
    assert p.seconds(1.0) == pytest.approx(1.0 / s, rel=1e-12)
    assert p.hz(3.09) == pytest.approx(3.09 * s, rel=1e-12)
    assert p.x_mm(0.1) == pytest.approx(0.1 * v["l"] * 1e3, rel=1e-12)
    assert p.y_mm(0.1) == pytest.approx(0.1 * v["h"] * 1e3, rel=1e-12)
    assert p.speed_m_s(1.0) == pytest.approx(v["l"] * s, rel=1e-12)
    assert p.force_n(1.0) == pytest.approx(v["h"], rel=1e-12)  # P = P̄ h (Eq. 3)
    assert p.force_kn(1.0) == pytest.approx(v["h"] * 1e-3, rel=1e-12)
    assert (p.sqrt_eta0 != base.sqrt_eta0) or (p.length != base.length)


def test_scalings_by_hand() -> None:
    """√η0 ∝ √E / (L h √ρ): halving L doubles every frequency, a lighter disc rings higher."""
    base = Units.of(Params())
    assert Units.of(Params({"l": 0.5})).hz(1.0) == pytest.approx(2.0 * base.hz(1.0), rel=1e-12)
    assert Units.of(Params({"h": 0.008})).hz(1.0) == pytest.approx(2.0 * base.hz(1.0), rel=1e-12)
    assert Units.of(Params({"e": 4 * 196e9})).seconds(1.0) == pytest.approx(base.seconds(1.0) / 2, rel=1e-12)
    assert Units.of(Params({"rho": 7.8e3 / 4})).hz(1.0) == pytest.approx(2.0 * base.hz(1.0), rel=1e-12)


def test_docs_units_table_matches_the_code() -> None:
    """docs/model.md's "Physical units" numbers (marked <!-- units:KEY -->) are recomputed here."""
    from stickslip.model.analysis.regime import summarize
    from tests.conftest import cached_run

    u = Units.of(Params())
    r = cached_run(1.0)  # the limit cycle test_docs checks (3.089 cycles per unit)
    lc = summarize(r["t"], r["x_u"], r["stick_u"]).dominant_hz
    compute = {
        "unit_ms": u.second_per_unit * 1e3,
        "lc_khz": u.hz(lc) / 1e3,
        "v1_m_s": u.speed_m_s(1.0),
        "preload_kn": u.force_kn(Params().k_en * Params().y_static),
    }
    text = (Path(__file__).resolve().parents[1] / "docs" / "model.md").read_text()
    shown = dict(re.findall(r"<!-- units:(\w+) --> ([0-9.]+)", text))
    assert set(shown) == set(compute)
    for key, value in compute.items():
        decimals = len(shown[key].split(".")[1]) if "." in shown[key] else 0
        assert f"{value:.{decimals}f}" == shown[key], f"{key}: docs say {shown[key]}, code gives {value}"
