"""The parameter table: every physical and numerical parameter, its default, unit, range and doc.

`SPECS` is Table 1 of the paper (SI units) plus the model and numerics switches; `Params`
(model/description/params.py) validates against it and re-exports it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any


class ParamError(ValueError):
    """A parameter that is unknown, malformed or out of its allowed range."""


@dataclass(frozen=True)
class Spec:
    """How one parameter is described, bounded and documented."""

    default: float | str
    unit: str
    doc: str
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False  # True: lo itself is not allowed
    choices: tuple[str, ...] = ()
    integer: bool = False

    @property
    def kind(self) -> type[float] | type[int] | type[str]:
        """The Python type of a checked value: str for a choice, int for an integer, else float."""
        if self.choices:
            return str
        return int if self.integer else float

    def range_text(self) -> str:
        if self.choices:
            return "one of " + ", ".join(self.choices)
        lo = "(" if self.lo_open else "["
        lo_v = "-inf" if self.lo == -math.inf else f"{self.lo:g}"
        hi_v = "inf" if self.hi == math.inf else f"{self.hi:g}"
        hi = ")" if self.hi == math.inf else "]"
        kind = "an integer in " if self.integer else "in "
        return f"{kind}{lo}{lo_v}, {hi_v}{hi}"


POS: dict[str, Any] = {"lo": 0.0, "lo_open": True}
NONNEG: dict[str, Any] = {"lo": 0.0}
#: The smallest time step: 1e-7 resolves the fastest mode (period ~0.3) and the stick relaxation
#: (stick_tau = 2e-3) a thousand times over; below it a run is only round-off and wall time.
DT_MIN = 1e-7
#: The beam's length L and thickness h, m: from a 1 mm ring to a 1 km one, from 1 um to 1 m thick.
L_RANGE, H_RANGE = (1e-3, 1e3), (1e-6, 1.0)
#: The most RK4 steps one run may ask for (t_end / dt): about a day at ~10 M steps/s.
MAX_STEPS = 1e12

_TABLE: dict[str, Spec] = {
    # --- pads (Table 1, Section 2.1) ---
    "m": Spec(0.1, "kg", "pad mass M", **POS),
    "i_s": Spec(0.25, "kg m^2", "pad rotational inertia I_s", **POS),
    "k_x": Spec(5.0e7, "N/m", "horizontal pad stiffness K_x (Sec. 2.1: 5.0e4 kN/m)", **POS),
    "k_y": Spec(3.0e7, "N/m", "vertical pad stiffness K_y (Sec. 2.1: 3.0e4 kN/m)", **POS),
    "k_s": Spec(3.5e7, "N m/rad", "angular pad stiffness K_s", **POS),
    "c_x": Spec(100.0, "N s/m", "horizontal pad damping C_x", **NONNEG),
    "c_y": Spec(100.0, "N s/m", "vertical pad damping C_y", **NONNEG),
    "c_s": Spec(200.0, "N m s/rad", "angular pad damping C_s", **NONNEG),
    "q": Spec(0.01, "m", "pad thickness q", **POS),
    "b": Spec(0.10, "m", "pad length b", **POS),
    # --- contact ---
    "k_t1": Spec(3.0e7, "N/m", "tangential contact stiffness K_t1", **POS),
    "k_t2": Spec(3.0e7, "N/m", "tangential contact stiffness K_t2", **NONNEG),
    "k_en": Spec(3.0e7, "N/m", "normal contact stiffness K_en", **POS),
    "delta": Spec(
        14.59,
        "-",
        "preload Delta = Lambda/h (paper gives none; fitted to its 0.22, -0.27 and v_c = 1.25)",
        **NONNEG,
    ),
    # --- friction, Eq. (6) ---
    "f_s": Spec(0.5, "-", "maximum static friction coefficient f_s", **NONNEG),
    "f_c": Spec(0.25, "-", "minimum (Coulomb) friction coefficient f_c", **NONNEG),
    "v_s": Spec(0.5, "- (dimensionless speed)", "Stribeck velocity v_s", **POS),
    "stribeck_exp": Spec(1.0, "-", "Stribeck exponent delta of Eq. (6)", **POS),
    "friction": Spec(
        "stick",
        "-",
        "sign law: sgn (as printed), tanh (regularised), stick (Karnopp)",
        choices=("sgn", "tanh", "stick"),
    ),
    "eps": Spec(1e-3, "- (dimensionless speed)", "tanh regularisation width epsilon", **POS),
    "v_stick": Spec(
        1e-3, "- (dimensionless speed)", "stick band |v_r| below which the stick law may hold", **POS
    ),
    "stick_tau": Spec(
        2e-3, "- (dimensionless time)", "relaxation time that pulls v_r to 0 while stuck", **POS
    ),
    # --- disc (annular beam) ---
    "rho": Spec(7.8e3, "kg/m^3", "disc density rho", **POS),
    "e": Spec(196e9, "Pa", "disc Young's modulus E", **POS),
    "area": Spec(8e-4, "m^2", "beam cross-section area A", **POS),
    "i_beam": Spec(1.7e-8, "m^4", "beam second moment of area I", **POS),
    "c": Spec(200.0, "N s/m^2", "disc damping c", **NONNEG),
    # L and h enter Eq. (9) as powers up to L^-5 (the bending stiffness (2 pi / L)^4): bounded to sizes
    # a disc has, so that float64 holds them (l = 1e-200 divided by zero)
    "l": Spec(1.0, "m", "beam (ring) length L", lo=L_RANGE[0], hi=L_RANGE[1]),
    "h": Spec(0.016, "m", "beam thickness h", lo=H_RANGE[0], hi=H_RANGE[1]),
    "k": Spec(
        1.58e7,
        "N/m",
        "stiffness of each of the p boundary springs (Sec. 2.1, Fig. 4; fitted: disc mode 1.25 Hz)",
        **NONNEG,
    ),
    "p": Spec(50, "-", "number of beam elements / boundary springs p", lo=4, hi=100000, integer=True),
    "disc": Spec(
        "paper",
        "-",
        "reduced disc: paper (Eq. 9 with the flexible boundary, alpha02 = max) or literal (as printed)",
        choices=("paper", "literal"),
    ),
    "model": Spec(
        "reduced",
        "-",
        "disc model: reduced (Eq. 9, one Galerkin mode) or fd (finite differences, Sec. 2.1)",
        choices=("reduced", "fd"),
    ),
    "frame": Spec(
        "material",
        "-",
        "disc frame, both models: material (pads move over a disc at rest, no axial terms) or "
        "paper (Eqs. 5, 9 as printed: moving contact and axial terms, the motion counted twice)",
        choices=("material", "paper"),
    ),
    "fd_stencil": Spec(
        "consistent",
        "-",
        "FD axial W_xx stencil: consistent (square of the central difference) or compact (3-point)",
        choices=("consistent", "compact"),
    ),
    "fd_contact": Spec(
        "point",
        "-",
        "FD pad contact: point (Fig. 3's split at sigma) or distributed (uniform over the pad length b)",
        choices=("point", "distributed"),
    ),
    # --- operating point ---
    "v": Spec(1.0, "- (dimensionless speed)", "initial disc speed v0", lo=0.0, hi=50.0),
    "decel": Spec(0.0, "- (dimensionless)", "disc acceleration a-bar (negative brakes)", lo=-10.0, hi=0.0),
    # --- numerics ---
    "dt": Spec(1e-4, "- (dimensionless time)", "RK4 time step", lo=DT_MIN, hi=0.01),
    "t_end": Spec(100.0, "- (dimensionless time)", "end of the run", **POS),
    "init": Spec(
        "preload",
        "-",
        "initial state: preload (pads at rest, pressed on) or equilibrium (plus perturbation)",
        choices=("preload", "equilibrium"),
    ),
    "perturb": Spec(1e-6, "- (dimensionless)", "size of the perturbation of the initial x", lo=0.0, hi=1.0),
}
#: Every parameter: key -> Spec (read-only). Keys follow the paper's symbols in snake case.
SPECS: Mapping[str, Spec] = MappingProxyType(_TABLE)
#: Keys of older recordings and configs -> the key that replaced them (same values). `fd_frame`
#: chose the FD disc's frame only; `frame` chooses it for both models (docs/model.md, "The disc").
RENAMED: Mapping[str, str] = MappingProxyType({"fd_frame": "frame"})


__all__ = [
    "DT_MIN",
    "H_RANGE",
    "L_RANGE",
    "MAX_STEPS",
    "NONNEG",
    "POS",
    "RENAMED",
    "SPECS",
    "ParamError",
    "Spec",
]
