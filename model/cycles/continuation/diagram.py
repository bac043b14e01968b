"""The result of a continuation: branches of limit cycles in v, and their special points.

A `Diagram` is what `stickslip continue` prints (`to_json`, the issue's schema), draws and
records; `from_json` reads it back (the live page and `reproduce` load a saved one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: A point is converged when the shooting closes the orbit to this share of its scale.
RESIDUAL_MAX = 1e-8


def _drop_nearest_one(mu: np.ndarray) -> np.ndarray:
    return np.delete(mu, int(np.argmin(np.abs(mu - 1.0)))) if mu.size else mu


@dataclass(frozen=True)
class CyclePoint:
    """One periodic orbit on a branch, at disc speed v (dimensionless units, as everywhere)."""

    v: float
    period: float
    x1_min: float  # min and max of x_u over the cycle
    x1_max: float
    stick_fraction: float  # share of the period the upper pad sticks (0 on a slipping cycle)
    multipliers_sym: np.ndarray  # complex Floquet multipliers in the pads' symmetric subspace
    multipliers_anti: np.ndarray  # complex multipliers of the antisymmetric directions (full monodromy)
    residual: float  # relative shooting residual |phi_T(x) - x| / scale
    state: np.ndarray = field(repr=False)  # the orbit's point on the section (full 14-state)
    min_slip: float = math.nan  # min over the cycle of the upper pad's v_r = v - x_u' (0 at grazing)
    symmetry_leak: float = math.nan  # |antisymmetric part of phi_T(x)| / scale: what Fix(S) drops
    coupling: float = math.nan  # how far the full monodromy's multipliers lie from the two blocks'
    #: how the multipliers were found: "fd" (central differences of the RK4 map), "saltated" (stick
    #: law: segments between located events, `continuation.saltation`), "fd-unsaltated" (stick law
    #: where the events could not be located: the stepped map's, its trivial multiplier ~1.03),
    #: "located" (central differences of the event-driven map), "segments" (stick law on the
    #: event-driven map: segments between its located switches, `continuation.segments`)
    monodromy: str = "fd"

    @property
    def multipliers(self) -> np.ndarray:
        """All multipliers, symmetric first, each set largest modulus first."""
        return np.concatenate([self.multipliers_sym, self.multipliers_anti])

    @property
    def converged(self) -> bool:
        return bool(self.residual < RESIDUAL_MAX)

    @property
    def max_modulus(self) -> float:
        """Largest |mu| but the trivial multiplier (the symmetric one nearest 1) and the pads'
        relative phase (the antisymmetric one nearest 1: neutral, docs/continuation.md)."""
        return float(np.max(np.abs(np.concatenate([_drop_nearest_one(self.multipliers_sym),
                                                   _drop_nearest_one(self.multipliers_anti)]))))  # fmt: skip

    @property
    def phase_multiplier(self) -> complex:
        """The antisymmetric multiplier nearest 1: the pads' relative phase."""
        mu = self.multipliers_anti
        return complex(mu[int(np.argmin(np.abs(mu - 1.0)))]) if mu.size else complex(math.nan)

    @property
    def stable(self) -> bool:
        """All multipliers but the trivial one and the relative phase inside the unit circle."""
        return self.max_modulus < 1.0


@dataclass(frozen=True)
class Branch:
    """A run of points between special points, one stability throughout."""

    stable: bool
    points: tuple[CyclePoint, ...]
    law: str = "tanh"  # the friction law the shooting used
    start: str = "hopf"  # where the continuation started: "hopf" | "simulation"

    def monotone_runs(self) -> list[list[int]]:
        """The point indices cut where v turns back (a fold inside one branch)."""
        v = [p.v for p in self.points]
        runs: list[list[int]] = []
        for i in range(len(v)):
            if len(runs) and len(runs[-1]) >= 2 and (v[i] - v[i - 1]) * (v[i - 1] - v[i - 2]) < 0:
                runs.append([i - 1])
            if not runs:
                runs.append([])
            runs[-1].append(i)
        return runs


@dataclass(frozen=True)
class Diagram:
    """Branches of cycles and the Hopf, grazing and fold speeds (None where not found)."""

    hopf_speed: float | None
    grazing_speed: float | None
    fold_speed: float | None
    branches: tuple[Branch, ...]
    meta: dict[str, Any] = field(default_factory=dict)  # params, law, settings, timings

    @property
    def hysteresis_width(self) -> float | None:
        """Fold minus Hopf speed: the range of v where stick-slip and steady sliding coexist
        (None when either is missing)."""
        if self.fold_speed is None or self.hopf_speed is None:
            return None
        return self.fold_speed - self.hopf_speed

    def nearest_point(self, v: float) -> CyclePoint | None:
        """The point nearest speed v on any branch (None: no points); where the figures and the
        recording put the Hopf, grazing and fold marks."""
        return min((p for b in self.branches for p in b.points), key=lambda p: abs(p.v - v), default=None)

    def to_json(self) -> dict[str, Any]:
        """The issue's schema, plus per point the split multipliers, its stability and convergence."""

        def pair(z: complex) -> list[float]:
            return [float(np.real(z)), float(np.imag(z))]

        def point(p: CyclePoint) -> dict[str, Any]:
            return {
                "v": p.v, "period": p.period, "x1_min": p.x1_min, "x1_max": p.x1_max,
                "stick_fraction": p.stick_fraction,
                "multipliers": [pair(z) for z in p.multipliers],
                "multipliers_symmetric": [pair(z) for z in p.multipliers_sym],
                "multipliers_antisymmetric": [pair(z) for z in p.multipliers_anti],
                "residual": p.residual, "converged": p.converged, "stable": p.stable,
                "state": [float(x) for x in p.state],
                "min_slip": p.min_slip, "symmetry_leak": p.symmetry_leak, "coupling": p.coupling,
                "monodromy": p.monodromy,
            }  # fmt: skip

        return {
            "hopf_speed": self.hopf_speed,
            "grazing_speed": self.grazing_speed,
            "fold_speed": self.fold_speed,
            "branches": [
                {"stable": b.stable, "law": b.law, "start": b.start, "points": [point(p) for p in b.points]}
                for b in self.branches
            ],
            "meta": self.meta,
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Diagram:
        def cplx(pairs: list[list[float]]) -> np.ndarray:
            return np.array([complex(re, im) for re, im in pairs], dtype=complex)

        branches = tuple(
            Branch(
                stable=bool(b["stable"]),
                law=b.get("law", "tanh"),
                start=b.get("start", "hopf"),
                points=tuple(
                    CyclePoint(
                        v=p["v"],
                        period=p["period"],
                        x1_min=p["x1_min"],
                        x1_max=p["x1_max"],
                        stick_fraction=p["stick_fraction"],
                        multipliers_sym=cplx(p.get("multipliers_symmetric", p["multipliers"])),
                        multipliers_anti=cplx(p.get("multipliers_antisymmetric", [])),
                        residual=p["residual"],
                        state=np.asarray(p.get("state", []), dtype=float),
                        min_slip=p.get("min_slip", math.nan),
                        symmetry_leak=p.get("symmetry_leak", math.nan),
                        coupling=p.get("coupling", math.nan),
                        monodromy=p.get("monodromy", "fd"),
                    )
                    for p in b["points"]
                ),
            )
            for b in data["branches"]
        )
        special = (data["hopf_speed"], data["grazing_speed"], data["fold_speed"])
        return cls(*special, branches, data.get("meta", {}))


__all__ = ["RESIDUAL_MAX", "Branch", "CyclePoint", "Diagram"]
