"""Parameters: the one place for every physical and numerical value.

`Params` is a frozen, validated description of a run. Table 1 of the paper gives
the defaults (SI units); the dimensionless groups of Eq. (3) are derived here,
once, in `Groups`. Everything else in the project reads values from here.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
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

    def range_text(self) -> str:
        if self.choices:
            return "one of " + ", ".join(self.choices)
        lo = "(" if self.lo_open else "["
        lo_v = "-inf" if self.lo == -math.inf else f"{self.lo:g}"
        hi_v = "inf" if self.hi == math.inf else f"{self.hi:g}"
        hi = ")" if self.hi == math.inf else "]"
        kind = "an integer in " if self.integer else "in "
        return f"{kind}{lo}{lo_v}, {hi_v}{hi}"


POS = {"lo": 0.0, "lo_open": True}
NONNEG = {"lo": 0.0}
#: The smallest time step: 1e-7 resolves the fastest mode (period ~0.3) and the stick relaxation
#: (stick_tau = 2e-3) a thousand times over; below it a run is only round-off and wall time.
DT_MIN = 1e-7
#: A --config file larger than this is refused unread (a parameter file is a few kB).
MAX_CONFIG_BYTES = 1 << 20
#: The most RK4 steps one run may ask for (t_end / dt): about a day at ~10 M steps/s.
MAX_STEPS = 1e12

#: Every parameter: key -> Spec. Keys follow the paper's symbols in snake case.
SPECS: dict[str, Spec] = {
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
        14.5, "-", "preload Delta = Lambda/h (paper gives none; fitted to its eigenvalues)", **NONNEG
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
    "l": Spec(1.0, "m", "beam (ring) length L", **POS),
    "h": Spec(0.016, "m", "beam thickness h", **POS),
    "k": Spec(5.7e7, "N/m", "stiffness of each of the p boundary springs (Sec. 2.1, Fig. 4)", **NONNEG),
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
    "fd_frame": Spec(
        "paper",
        "-",
        "FD beam: paper (Eq. 5 as printed: moving load and axial terms) or material (disc-fixed)",
        choices=("paper", "material"),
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


@dataclass(frozen=True)
class Params:
    """A validated parameter set. Build with `Params()` or `Params.from_mapping`."""

    values: Mapping[str, float | str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        merged: dict[str, float | str] = {k: s.default for k, s in SPECS.items()}
        for key, raw in self.values.items():
            merged[key] = coerce(key, raw)
        check_relations(merged)
        object.__setattr__(self, "values", merged)

    def __getattr__(self, key: str) -> Any:
        values = object.__getattribute__(self, "values")
        try:
            return values[key]
        except KeyError:
            raise AttributeError(key) from None

    def with_(self, **changes: float | str) -> Params:
        """A copy with some values changed (validated again)."""
        return Params({**self.values, **changes})

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> Params:
        return cls(dict(mapping))

    @property
    def groups(self) -> Groups:
        ei = self.e * self.i_beam
        rho_a = self.rho * self.area
        eta0 = ei / (rho_a * self.l**2 * self.h**2)
        eta5 = self.l**2 * self.h**2 / ei
        return Groups(
            eta0=eta0,
            sqrt_eta0=math.sqrt(eta0),
            eta1=self.c * self.l * self.h / math.sqrt(rho_a * ei),
            eta5=eta5,
            eta6=self.h / self.l,
            kappa=eta5 * self.p * self.k / self.l,
        )

    def as_dict(self) -> dict[str, float | str]:
        return dict(self.values)


def coerce(key: str, raw: Any) -> float | str:
    """Turn a raw value (str from --set, number from TOML) into a checked value."""
    spec = SPECS.get(key)
    if spec is None:
        raise ParamError(f"unknown parameter '{key}' (see 'stickslip params' for the keys)")
    if spec.choices:
        val = str(raw).strip()
        if val not in spec.choices:
            raise ParamError(f"{key}={raw!r} is not allowed: {key} must be {spec.range_text()}")
        return val
    if isinstance(raw, bool):
        raise ParamError(f"{key}={raw!r} is not a number: {key} must be {spec.range_text()}")
    try:
        val = float(raw)
    except (TypeError, ValueError):
        raise ParamError(f"{key}={raw!r} is not a number: {key} must be {spec.range_text()}") from None
    if not math.isfinite(val):
        raise ParamError(f"{key}={raw!r} is not finite: {key} must be {spec.range_text()}")
    below = val <= spec.lo if spec.lo_open else val < spec.lo
    if below or val > spec.hi or (spec.integer and val != int(val)):
        raise ParamError(f"{key}={raw} is out of range: {key} must be {spec.range_text()}")
    return int(val) if spec.integer else val


def check_relations(v: Mapping[str, Any]) -> None:
    """Checks that involve more than one parameter."""
    if v["f_s"] < v["f_c"]:
        raise ParamError(
            f"f_s={v['f_s']} is below f_c={v['f_c']}: f_s must be in [f_c, inf) = [{v['f_c']}, inf)"
        )
    t_end, dt = v["t_end"], v["dt"]
    if t_end < dt:
        raise ParamError(f"t_end={t_end:g} is shorter than one time step: t_end must be >= dt = {dt:g}")
    if t_end / dt > MAX_STEPS:
        raise ParamError(
            f"t_end={t_end:g} at dt={dt:g} is more than {MAX_STEPS:g} RK4 steps: t_end must be at most "
            f"{MAX_STEPS:g} dt = {MAX_STEPS * dt:g}"
        )


def parse_set(items: list[str]) -> dict[str, str]:
    """Parse repeated KEY=VALUE strings from the command line."""
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ParamError(f"--set {item!r} is malformed: use --set KEY=VALUE")
        coerce(key, value)
        out[key] = value
    return out


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read parameters from a TOML file: top-level keys or keys in [tables] (nested to any depth).

    Tables only group keys; a key given twice (at the top and in a table, or in two tables)
    is refused, naming both places.
    """
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_CONFIG_BYTES + 1)  # bounded: /dev/zero or a huge file is not a config
    except OSError as exc:
        raise ParamError(f"--config {path}: cannot read ({exc.strerror})") from None
    if len(raw) > MAX_CONFIG_BYTES:
        raise ParamError(f"--config {path}: larger than {MAX_CONFIG_BYTES >> 20} MiB, not a parameter file")
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ParamError(
            f"--config {path}: not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset {exc.start}); "
            "a TOML file must be UTF-8 text"
        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise ParamError(f"--config {path}: not valid TOML ({exc})") from None
    flat: dict[str, Any] = {}
    where: dict[str, str] = {}
    _flatten(data, "", flat, where, path)
    for key, value in flat.items():
        try:
            coerce(key, value)
        except ParamError as exc:
            raise ParamError(f"--config {path}, key {where[key]}: {exc}") from None
    return flat


def _flatten(table: Mapping[str, Any], prefix: str, flat: dict, where: dict, path: str | Path) -> None:
    for key, value in table.items():
        dotted = prefix + key
        if isinstance(value, dict):
            _flatten(value, dotted + ".", flat, where, path)
            continue
        if key in where:
            raise ParamError(
                f"--config {path}: {key} is given twice, as {where[key]} and as {dotted}: keep one"
            )
        flat[key], where[key] = value, dotted


def build_params(config: str | Path | None = None, sets: list[str] | None = None, **direct: Any) -> Params:
    """Defaults, then a TOML file, then --set items, then direct keyword values."""
    values: dict[str, Any] = {}
    if config is not None:
        values.update(load_toml(config))
    values.update(parse_set(sets or []))
    values.update({k: val for k, val in direct.items() if val is not None})
    return Params(values)


__all__ = ["DT_MIN", "MAX_STEPS", "SPECS", "Groups", "ParamError", "Params", "Spec", "build_params", "coerce"]
