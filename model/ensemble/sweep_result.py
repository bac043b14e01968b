"""A sweep's results: every point's measures, the table, and the hysteresis read from them.

`SweepResult` gathers the `PointResult`s of a sweep (`stickslip.model.ensemble.sweep`) with the
linear-theory critical speeds; it answers where stick-slip lasts along a direction (the down and the
up chains differ: the hysteresis of the subcritical Hopf), where the relative equilibrium is seen
unstable, and writes one table row per point. `compare` tells whether two runs of a sweep gave
bit-identical numbers, whatever ran them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from stickslip.model.analysis.regime import Regime
from stickslip.model.analysis.stability import critical_speed
from stickslip.model.ensemble.sweep import DIRECTIONS, PointResult, SweepSpec


@dataclass
class SweepResult:
    """Every point of a sweep, in a fixed order, plus the linear-theory critical speeds."""

    spec: SweepSpec
    points: list[PointResult]
    linear_critical: dict[float | None, float | None]  # second-parameter value -> v_c from the eigenvalues
    executor: str
    wall_s: float
    chunks: int
    #: (direction, v, value) -> (largest nontrivial |Floquet multiplier|, shooting residual, verdict:
    #: stable / unstable / None where the shooting did not converge) of the cycle there
    #: (`stickslip.model.cycles.floquet.add_floquet` fills it)
    cycle_mu: dict[tuple, tuple[float, float, bool | None]] = field(default_factory=dict)
    #: True when the sweep was interrupted: `points` holds only the points finished before that
    partial: bool = False

    def for_direction(self, direction: str, value: float | None = None) -> list[PointResult]:
        return sorted(
            (p for p in self.points if p.direction == direction and p.value == value), key=lambda p: p.v
        )

    def max_stick_slip_speed(self, direction: str, value: float | None = None) -> float | None:
        """The highest speed still in stick-slip along a direction (None if there is none)."""
        vs = [p.v for p in self.for_direction(direction, value) if p.regime == Regime.STICK_SLIP]
        return max(vs) if vs else None

    def onset_speed(self, direction: str, value: float | None = None) -> float | None:
        """The highest speed where the relative equilibrium is seen unstable (`unstable`).

        On a down sweep this is the simulation's critical speed (the first grid speed
        below the linear one, where stick-slip may not have had time to build up).
        """
        vs = [p.v for p in self.for_direction(direction, value) if unstable(p)]
        return max(vs) if vs else None

    def rows(self) -> list[dict[str, object]]:
        """The table: one row per point, sorted by direction, second parameter and speed."""
        out = []
        for p in sorted(self.points, key=_order):
            v_c = self.linear_critical.get(p.value)
            row: dict[str, object] = {"direction": p.direction, "v": p.v}
            if self.spec.param_key:
                row[self.spec.param_key] = p.value
            row.update(
                regime=p.regime,
                amplitude=p.amplitude,
                stick_fraction=p.stick_fraction,
                dominant_hz=p.dominant_hz,
                growth_rate=p.growth_rate,
                x_min=p.x_min,
                x_max=p.x_max,
                chain_step=p.step,
                linear_critical_speed=v_c,
                v_minus_linear_critical=(p.v - v_c) if v_c is not None else None,
                fail_time=p.fail_time,
                unstable=unstable(p),
                n_fig8=len(p.fig8),
            )
            if self.cycle_mu:
                mu, residual, verdict = self.cycle_mu.get((p.direction, p.v, p.value), (None, None, None))
                row["floquet_max_modulus"] = mu
                row["floquet_residual"] = residual
                row["cycle_stable"] = verdict
            out.append(row)
        return out


#: A growth rate of x_u's amplitude above this (one e-fold per 1000 time units) counts as growing.
GROWTH_MIN = 1e-3


def unstable(p: PointResult) -> bool:
    """Stick-slip, or a motion that still grows (the relative equilibrium has lost stability).

    Tiny steady motions forced by the moving contact have growth rates near 0 of
    either sign; GROWTH_MIN keeps them out.
    """
    rate = p.growth_rate
    growing = p.regime in (Regime.OSCILLATING, Regime.STEADY) and math.isfinite(rate) and rate > GROWTH_MIN
    return p.regime == Regime.STICK_SLIP or growing


def _order(p: PointResult) -> tuple:
    return (DIRECTIONS.index(p.direction), -math.inf if p.value is None else p.value, p.v)


def linear_critical_speeds(spec: SweepSpec) -> dict[float | None, float | None]:
    """The eigenvalue critical speed (`stability.critical_speed`) for each second-parameter value."""

    hi = max(2.0, 1.5 * max(spec.speeds))
    out: dict[float | None, float | None] = {}
    for value in spec.values:
        p = spec.point(spec.speeds[0], value)
        out[value] = critical_speed(p, v_lo=min(0.2, min(spec.speeds)), v_hi=hi)
    return out


def compare(a: Sequence[PointResult], b: Sequence[PointResult]) -> bool:
    """True when two runs of the same sweep gave bit-identical measures and Fig. 8 samples."""
    if len(a) != len(b):
        return False
    ka, kb = sorted(a, key=_order), sorted(b, key=_order)
    for p, q in zip(ka, kb, strict=True):
        same = (p.direction, p.v, p.value, p.regime) == (q.direction, q.v, q.value, q.regime)
        nums = np.array([p.amplitude, p.stick_fraction, p.dominant_hz, p.growth_rate, p.x_min, p.x_max])
        mums = np.array([q.amplitude, q.stick_fraction, q.dominant_hz, q.growth_rate, q.x_min, q.x_max])
        if not (same and np.array_equal(nums, mums, equal_nan=True) and np.array_equal(p.fig8, q.fig8)):
            return False
    return True


__all__ = ["GROWTH_MIN", "SweepResult", "compare", "linear_critical_speeds", "unstable"]
