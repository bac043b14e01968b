"""The constant dimensionless groups of Eq. (3), derived once from a parameter set and checked.

Each key's range (model/description/specs.py) bounds it alone; their products can still leave float64
(``e = i_beam = 1e308`` makes EI infinite), so `derive_groups` checks every group it derives.
`Params.groups` (model/description/params.py) is the one place that calls it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from stickslip.model.description.specs import ParamError


@dataclass(frozen=True)
class Groups:
    """The dimensionless groups of Eq. (3), derived once from `Params`.

    eta2 = 2 v, eta3 = v**2 and eta4 = a-bar depend on the current speed and are
    formed where v(t) is known; the constant ones live here.
    """

    eta0: float  # EI / (rho A L^2 h^2)
    sqrt_eta0: float
    eta1: float  # c L h / sqrt(rho A E I)
    eta5: float  # L^2 h^2 / (E I)
    eta6: float  # h / L
    kappa: float  # flexible boundary p k / L, scaled by eta5 (modal stiffness)


#: The groups of Eq. (3) that the model divides by or scales with, the keys each is made of, and
#: whether it may be 0 (eta1 with c = 0, kappa with k = 0).
_GROUP_KEYS: Mapping[str, tuple[str, tuple[str, ...], bool]] = MappingProxyType({
    "eta0": ("EI / (rho A L^2 h^2)", ("e", "i_beam", "rho", "area", "l", "h"), False),
    "eta1": ("c L h / sqrt(rho A E I)", ("c", "l", "h", "rho", "area", "e", "i_beam"), True),
    "eta5": ("L^2 h^2 / (E I)", ("l", "h", "e", "i_beam"), False),
    "eta6": ("h / L", ("h", "l"), False),
    "kappa": ("eta5 p k / L", ("l", "h", "e", "i_beam", "p", "k"), True),
    "m eta0": ("M eta0 (the pad's x and y scale)", ("m", "e", "i_beam", "rho", "area", "l", "h"), False),
    "i_s eta0": ("I_s eta0 (the pad's phi scale)", ("i_s", "e", "i_beam", "rho", "area", "l", "h"), False),
})  # fmt: skip


def derive_groups(v: Mapping[str, Any]) -> Groups:
    """The constant groups of Eq. (3), checked to be finite float64 numbers (and nonzero where the
    model divides by them): values inside each key's range can still combine beyond float64
    (``l = 1e-200`` underflows L^2 h^2 to 0, ``e = i_beam = 1e308`` makes EI infinite), and that is
    a ParamError naming the group and its keys, not a ZeroDivisionError or a LinAlgError later."""
    f = {k: np.float64(v[k]) for k in ("e", "i_beam", "rho", "area", "l", "h", "c", "k", "m", "i_s")}
    with np.errstate(all="ignore"):  # float64 over- and underflow to inf and 0, checked below
        ei, rho_a = f["e"] * f["i_beam"], f["rho"] * f["area"]
        lh2 = f["l"] ** 2 * f["h"] ** 2
        eta0 = ei / (rho_a * lh2)
        eta5 = lh2 / ei
        found = {
            "eta0": eta0,
            "eta1": f["c"] * f["l"] * f["h"] / np.sqrt(rho_a * ei),
            "eta5": eta5,
            "eta6": f["h"] / f["l"],
            "kappa": eta5 * int(v["p"]) * f["k"] / f["l"],
            "m eta0": f["m"] * eta0,
            "i_s eta0": f["i_s"] * eta0,
        }
    for name, value in found.items():
        formula, keys, zero_ok = _GROUP_KEYS[name]
        if not (math.isfinite(value) and (value > 0.0 or (zero_ok and value == 0.0))):
            given = ", ".join(f"{k}={v[k]:g}" for k in keys)
            raise ParamError(
                f"{given} give {name} = {formula} = {float(value):g}, beyond what float64 computes: "
                "choose values nearer Table 1's ('stickslip params')"
            )
    return Groups(
        eta0=float(eta0),
        sqrt_eta0=math.sqrt(eta0),
        eta1=float(found["eta1"]),
        eta5=float(eta5),
        eta6=float(found["eta6"]),
        kappa=float(found["kappa"]),
    )


__all__ = ["Groups", "derive_groups"]
