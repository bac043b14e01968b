"""Physical units beside the paper's dimensionless ones: the one place that converts.

The paper scales time by the disc's bending time, t = √η0 · t_phys with
η0 = EI / (ρ A L² h²) (Eq. 3), lengths along the beam by L and across it by h:

* time: 1 unit = 1/√η0 s (about 0.69 ms at Table 1's values);
* frequency: f_Hz = f · √η0 (the v = 1 stick-slip at 3.09 cycles per unit is ≈ 4.46 kHz);
* x (along the beam, tangential) in mm: x · L · 1000; y (normal) in mm: y · h · 1000;
* the disc's surface speed: v · L · √η0 in m/s (v = dσ/dt, σ in units of L);
* forces: the paper's P̄ = P/h and F̄ = F/h (Eq. 3), so the contact pressure and the friction force
  are P = P̄ · h and F = F̄ · h in N (P̄ = K_en α is in N/m: Eqs. 4a-f are Newton's laws divided by
  h or L; about 3.5 MN at the preload of Table 1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from stickslip.model.description.params import Params

SYSTEMS = ("dimensionless", "physical")
#: A car brake disc's sliding speed under the pads, m/s (a rotor's ~0.12 m effective radius from town
#: to motorway speeds): what this model's physical speed is to be read against.
CAR_DISC_SPEED_M_S = (5.0, 40.0)

#: A value to convert: a float gives a float, an array an array (the type checker keeps which).
_X = TypeVar("_X", float, np.ndarray)


@dataclass(frozen=True)
class Units:
    """Conversion factors derived from one Params (multiply a dimensionless value to get SI)."""

    sqrt_eta0: float  # 1/s: dimensionless time units per second
    length: float  # L, m
    thickness: float  # h, m

    @classmethod
    def of(cls, params: Params) -> Units:
        return cls(params.groups.sqrt_eta0, params.l, params.h)

    @property
    def second_per_unit(self) -> float:
        """Seconds of physical time in one unit of dimensionless time (1/√η0)."""
        return 1.0 / self.sqrt_eta0

    def seconds(self, t: _X) -> _X:
        """Dimensionless time → s."""
        return t / self.sqrt_eta0

    def hz(self, f: _X) -> _X:
        """Cycles per unit of dimensionless time → Hz."""
        return f * self.sqrt_eta0

    def rate_per_s(self, rate: _X) -> _X:
        """A growth rate (1/unit of dimensionless time, e.g. an eigenvalue's real part) → 1/s."""
        return rate * self.sqrt_eta0

    def x_mm(self, x: _X) -> _X:
        """Tangential pad displacement x = X/L → mm."""
        return x * self.length * 1e3

    def y_mm(self, y: _X) -> _X:
        """Normal displacement y = Y/h (or the disc's W, also scaled by h) → mm."""
        return y * self.thickness * 1e3

    def speed_m_s(self, v: _X) -> _X:
        """A dimensionless speed (the disc's v, a pad's dx/dt, v_r) → m/s."""
        return v * self.length * self.sqrt_eta0

    def force_n(self, f: _X) -> _X:
        """The paper's scaled contact pressure P̄ or friction force F̄ (Eq. 3: P̄ = P/h) → N."""
        return f * self.thickness

    def force_kn(self, f: _X) -> _X:
        """P̄ or F̄ → kN (the recordings' and the page's force unit)."""
        return f * (self.thickness * 1e-3)


def scale_note(units: Units, v: float = 1.0) -> str:
    """The one sentence on where the paper's scales put this model (the live page's units note, `run`'s
    summary and the Rerun view say it alike): the paper's L = 1 m and 1/sqrt(eta0) make v = 1 a
    sliding speed of ~1444 m/s, far above a car brake disc's, so the SI values are this model's."""
    lo, hi = CAR_DISC_SPEED_M_S
    return (
        f"the paper's scales (L = {units.length:g} m, 1 time unit = {1e3 * units.second_per_unit:.3g} ms) "
        f"put v = {v:g} at {units.speed_m_s(v):.0f} m/s, where a car's brake disc slides at {lo:g}-{hi:g} "
        "m/s: the SI values describe this dimensionless model, not a car brake"
    )


__all__ = ["CAR_DISC_SPEED_M_S", "SYSTEMS", "Units", "scale_note"]
