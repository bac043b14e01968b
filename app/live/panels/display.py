"""How the live and replay pages show a value: the paper's dimensionless units or SI.

`Display` (the page's units toggle) converts times, speeds, frequencies, growth rates and
pad displacements through stickslip.model.description.units and names their units; its
`note` says what one unit is. The panels (layout.py, plots.py, campbell.py beside this
file) format every number through it; nothing here touches viser.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from stickslip.model.description.units import Units, scale_note

Num = float | np.ndarray
#: A value or an array of them: each conversion returns what it was given.
_X = TypeVar("_X", float, np.ndarray)


@dataclass(frozen=True)
class Display:
    """How a value is shown: the paper's dimensionless units, or SI via stickslip.model.description.units."""

    units: Units
    system: str = "dimensionless"

    @property
    def physical(self) -> bool:
        return self.system == "physical"

    def time(self, t: _X) -> _X:
        return self.units.seconds(t) * 1e3 if self.physical else t

    def speed(self, v: _X) -> _X:
        return self.units.speed_m_s(v) if self.physical else v

    def freq(self, f: _X) -> _X:
        return self.units.hz(f) / 1e3 if self.physical else f

    def growth(self, r: _X) -> _X:
        return self.units.rate_per_s(r) if self.physical else r

    def x(self, x: _X) -> _X:
        return self.units.x_mm(x) if self.physical else x

    @property
    def t_unit(self) -> str:
        return "ms" if self.physical else "dimensionless"

    @property
    def v_unit(self) -> str:
        return "m/s" if self.physical else "dimensionless"

    @property
    def f_unit(self) -> str:
        return "kHz" if self.physical else "cycles per time unit"

    @property
    def growth_unit(self) -> str:
        return "1/s" if self.physical else "1 per time unit"

    @property
    def x_label(self) -> str:
        return "X (mm)" if self.physical else "x = X/L"

    def note(self) -> str:
        """One line on what the units are, and where the paper's scales put the model (`scale_note`)."""
        u = self.units
        ms = 1e3 * u.second_per_unit
        base = (
            f"1 time unit = {ms:.3g} ms, frequency 1 = {u.hz(1.0) / 1e3:.3g} kHz, "
            f"speed 1 = {u.speed_m_s(1.0):.4g} m/s, x = 1: {u.x_mm(1.0):.4g} mm"
        )
        if self.physical:
            return f"SI units (via Eq. 3's scales: {base}); {scale_note(u)}"
        return f"t, v, f and rates in the paper's dimensionless units (Eq. 3): {base}; {scale_note(u)}"


__all__ = ["Display", "Num"]
