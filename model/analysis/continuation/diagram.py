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

    @property
    def multipliers(self) -> np.ndarray:
        """All multipliers, symmetric first, each set largest modulus first."""
        return np.concatenate([self.multipliers_sym, self.multipliers_anti])

    @property
    def converged(self) -> bool:
        return bool(self.residual < RESIDUAL_MAX)

    @property
    def max_modulus(self) -> float:
        """Largest |mu| other than the trivial multiplier (the one nearest 1 in the symmetric set)."""
        mu = self.multipliers_sym
        k = int(np.argmin(np.abs(mu - 1.0))) if mu.size else -1
        rest = np.concatenate([np.delete(mu, k) if k >= 0 else mu, self.multipliers_anti])
        return float(np.max(np.abs(rest))) if rest.size else math.nan

    @property
    def stable(self) -> bool:
        return self.max_modulus < 1.0


@dataclass(frozen=True)
class Branch:
    """A run of points between special points, one stability throughout."""

    stable: bool
    points: tuple[CyclePoint, ...]
    law: str = "tanh"  # the friction law the shooting used
    start: str = "hopf"  # where the continuation started: "hopf" | "simulation"


@dataclass(frozen=True)
class Diagram:
    """Branches of cycles and the Hopf, grazing and fold speeds (None where not found)."""

    hopf_speed: float | None
    grazing_speed: float | None
    fold_speed: float | None
    branches: tuple[Branch, ...]
    meta: dict[str, Any] = field(default_factory=dict)  # params, law, settings, timings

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
                    )
                    for p in b["points"]
                ),
            )
            for b in data["branches"]
        )
        special = (data["hopf_speed"], data["grazing_speed"], data["fold_speed"])
        return cls(*special, branches, data.get("meta", {}))


__all__ = ["RESIDUAL_MAX", "Branch", "CyclePoint", "Diagram"]
