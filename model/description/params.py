"""Parameters: the one place for every physical and numerical value.

`Params` is an immutable, hashable, validated description of a run: every key of the table
`SPECS` (model/description/specs.py; Table 1 of the paper gives the defaults, SI units) is a
typed attribute (`params.k_y` is a float, `params.p` an int, `params.friction` a str). The
dimensionless groups of Eq. (3) are derived once, when a Params is built, in `Groups`
(model/description/groups.py, which also checks that they are finite); so is the pads' static
deflection under the preload, `Params.y_static`. Everything else in the project reads values
from here.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import FrozenInstanceError, dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Generic, Never, TypeVar, cast, overload

from stickslip.model.description.groups import Groups, derive_groups
from stickslip.model.description.specs import (
    DT_MIN,
    MAX_STEPS,
    NONNEG,
    POS,
    RENAMED,
    SPECS,
    ParamError,
    Spec,
)

#: The most levels of [tables] a --config file may nest (they only group keys).
MAX_TABLE_DEPTH = 32
#: A --config file larger than this is refused unread (a parameter file is a few kB).
MAX_CONFIG_BYTES = 1 << 20

_T = TypeVar("_T", float, int, str)


class _Key(Generic[_T]):
    """One key of `SPECS` read as a typed attribute: ``params.k_y`` is ``params.values["k_y"]``.

    The attribute's name is the key; ``kind`` (float, int or str) must be the key's
    `Spec.kind` (checked when the class is defined, at import), so a static type checker
    sees the type the value has at run time. A key in `SPECS` without one fails the import.
    """

    def __init__(self, kind: type[_T]) -> None:
        self.kind: type[_T] = kind
        self.key: str = ""

    def __set_name__(self, owner: type, name: str) -> None:
        spec = SPECS.get(name)
        if spec is None or spec.kind is not self.kind:
            want = "no such key" if spec is None else f"a {spec.kind.__name__}"
            raise TypeError(f"{owner.__name__}.{name} is declared {self.kind.__name__} but SPECS has {want}")
        self.key = name
        self.__doc__ = f"{spec.doc} [{spec.unit}]"

    @overload
    def __get__(self, obj: None, owner: type | None = None) -> _Key[_T]: ...
    @overload
    def __get__(self, obj: Params, owner: type | None = None) -> _T: ...
    def __get__(self, obj: Params | None, owner: type | None = None) -> _T | _Key[_T]:
        if obj is None:
            return self
        return cast(_T, obj.values[self.key])

    def __set__(self, obj: Params, value: Never) -> None:
        # `Never`: a type checker refuses `params.v = ...`; at run time the frozen dataclass does
        raise FrozenInstanceError(f"cannot assign to field {self.key!r}: Params is immutable, use with_()")


@dataclass(frozen=True, init=False, eq=False, repr=False)
class Params:
    """A validated, immutable parameter set. Build with `Params()`, `Params({...})` or `Params.from_mapping`.

    ``values`` is a read-only mapping of every key (defaults filled in); each key is also a
    typed attribute. Two Params with the same values are equal and hash alike, so a Params
    is a dict or `functools.lru_cache` key. `with_` returns a new, validated Params.
    """

    values: Mapping[str, float | str]
    _hash: int = field(init=False, repr=False, compare=False)
    _groups: Groups = field(init=False, repr=False, compare=False)

    # --- pads (Table 1, Section 2.1) ---
    m = _Key(float)
    i_s = _Key(float)
    k_x = _Key(float)
    k_y = _Key(float)
    k_s = _Key(float)
    c_x = _Key(float)
    c_y = _Key(float)
    c_s = _Key(float)
    q = _Key(float)
    b = _Key(float)
    # --- contact ---
    k_t1 = _Key(float)
    k_t2 = _Key(float)
    k_en = _Key(float)
    delta = _Key(float)
    # --- friction, Eq. (6) ---
    f_s = _Key(float)
    f_c = _Key(float)
    v_s = _Key(float)
    stribeck_exp = _Key(float)
    friction = _Key(str)
    eps = _Key(float)
    v_stick = _Key(float)
    stick_tau = _Key(float)
    # --- disc (annular beam) ---
    rho = _Key(float)
    e = _Key(float)
    area = _Key(float)
    i_beam = _Key(float)
    c = _Key(float)
    l = _Key(float)
    h = _Key(float)
    k = _Key(float)
    p = _Key(int)
    disc = _Key(str)
    model = _Key(str)
    frame = _Key(str)
    fd_stencil = _Key(str)
    fd_contact = _Key(str)
    # --- operating point ---
    v = _Key(float)
    decel = _Key(float)
    # --- numerics ---
    dt = _Key(float)
    t_end = _Key(float)
    init = _Key(str)
    perturb = _Key(float)

    def __init__(self, values: Mapping[str, object] | None = None, /, **keys: object) -> None:
        """Defaults, overridden by ``values`` and then by keyword: ``Params(v=1, friction="tanh")``
        or ``Params({"v": 1})``. Raw values (a TOML number, a --set string) are coerced; an unknown
        key or a value out of range is a ParamError naming the key and its range.

        A key of `RENAMED` (``fd_frame`` of older recordings and configs) is read as its new key.
        """
        merged = dict(_DEFAULTS)
        for key, raw in renamed({**(values or {}), **keys}).items():
            merged[key] = coerce(key, raw)
        check_relations(merged)
        groups = derive_groups(merged)  # the keys' ranges do not bound their products: checked here
        object.__setattr__(self, "values", MappingProxyType(merged))
        object.__setattr__(self, "_groups", groups)
        object.__setattr__(self, "_hash", hash(tuple(sorted(merged.items()))))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Params):
            return NotImplemented
        return self._hash == other._hash and self.values == other.values

    def __hash__(self) -> int:
        return self._hash

    def __repr__(self) -> str:
        changed = {k: val for k, val in self.values.items() if val != _DEFAULTS[k]}
        return f"Params({changed!r})"

    def __reduce__(self) -> tuple[type[Params], tuple[dict[str, float | str]]]:
        # a mappingproxy does not pickle; rebuild (and revalidate) from the plain values
        return Params, (dict(self.values),)

    def with_(self, **changes: float | str) -> Params:
        """A copy with some values changed (validated again)."""
        return Params({**self.values, **changes})

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> Params:
        return cls(dict(mapping))

    @property
    def groups(self) -> Groups:
        """The constant dimensionless groups of Eq. (3), derived (and checked) when this was built."""
        return self._groups

    @property
    def y_static(self) -> float:
        """The pads' static normal deflection under the preload (dimensionless, y = Y/h).

        At rest (x = phi = 0, no friction) Eqs. (4b) and (4e) balance the pad spring against
        the contact spring: K_y (Delta - y_static) = K_en y_static, so

            y_static = K_y Delta / (K_y + K_en).

        The upper pad sits at y_1 = -y_static, the lower at y_2 = +y_static (mirror images).
        """
        return self.k_y * self.delta / (self.k_y + self.k_en)

    def as_dict(self) -> dict[str, float | str]:
        return dict(self.values)


def renamed(values: Mapping[str, Any]) -> dict[str, Any]:
    """``values`` with the keys of `RENAMED` under their new names.

    ``fd_frame`` becomes ``frame``. Recordings made before the two models shared a frame store
    ``fd_frame`` (default ``paper``) and no ``frame``; their reduced model was Eq. (9) as printed,
    i.e. the ``paper`` frame, so the mapping replays them as they were run (except an old reduced
    run with ``fd_frame = material``, where that key did not reach the reduced model). Both keys
    with different values are refused.
    """
    out = dict(values)
    for old, new in RENAMED.items():
        if old in out:
            raw = out.pop(old)
            if new in out and str(out[new]).strip() != str(raw).strip():
                raise ParamError(
                    f"{old}={raw!r} and {new}={out[new]!r} disagree: {old} is the old name of {new}, give one"
                )
            out.setdefault(new, raw)
    return out


def coerce(key: str, raw: Any) -> float | str:
    """Turn a raw value (str from --set, number from TOML) into a checked value."""
    spec = SPECS.get(RENAMED.get(key, key))
    if spec is None:
        raise ParamError(f"unknown parameter {key!r} (see 'stickslip params' for the keys)")
    if spec.choices:
        choice = str(raw).strip()
        if choice not in spec.choices:
            raise ParamError(f"{key}={raw!r} is not allowed: {key} must be {spec.range_text()}")
        return choice
    if isinstance(raw, bool):
        raise ParamError(f"{key}={raw!r} is not a number: {key} must be {spec.range_text()}")
    try:
        val = float(raw)
    except (TypeError, ValueError):
        raise ParamError(f"{key}={raw!r} is not a number: {key} must be {spec.range_text()}") from None
    except OverflowError:  # a TOML integer beyond float64 (1e309 and up)
        digits = f"{str(raw)[:6]}... ({len(str(raw))} digits)"
        raise ParamError(f"{key}={digits} is out of range: {key} must be {spec.range_text()}") from None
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


#: Every key at its default, checked by `coerce` once (so a default has its key's type).
_DEFAULTS: Mapping[str, float | str] = MappingProxyType({k: coerce(k, s.default) for k, s in SPECS.items()})
_untyped = sorted(set(SPECS) - set(vars(Params)))
if _untyped:  # every key must be a typed attribute: a key added to SPECS is added to Params too
    raise TypeError(f"Params has no typed attribute for {', '.join(_untyped)}: add `key = _Key(kind)`")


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
    except RecursionError:  # tomllib parses nested inline tables and arrays recursively
        raise ParamError(
            f"--config {path}: nested deeper than Python's parser recurses; a parameter file nests "
            f"at most {MAX_TABLE_DEPTH} tables"
        ) from None
    except ValueError as exc:  # an integer of more than 4300 digits (Python's conversion limit)
        raise ParamError(f"--config {path}: not a parameter file ({exc})") from None
    flat: dict[str, Any] = {}
    where: dict[str, str] = {}
    _flatten(data, "", flat, where, path)
    for key, value in flat.items():
        try:
            coerce(key, value)
        except ParamError as exc:
            raise ParamError(f"--config {path}, key {shown(where[key])}: {exc}") from None
    return flat


def shown(text: str) -> str:
    """A key as a message prints it: itself if printable, else escaped (a NUL, an escape sequence)."""
    return text if text.isprintable() else ascii(text)


def _flatten(
    table: Mapping[str, Any], prefix: str, flat: dict, where: dict, path: str | Path, depth: int = 0
) -> None:
    if depth > MAX_TABLE_DEPTH:  # a 3000-level [a.a.a...] header parses flat, then recursed here
        raise ParamError(
            f"--config {path}: table {shown(prefix[:60])}... nests deeper than {MAX_TABLE_DEPTH} levels; "
            "tables only group keys"
        )
    for key, value in table.items():
        dotted = prefix + key
        if isinstance(value, dict):
            _flatten(value, dotted + ".", flat, where, path, depth + 1)
            continue
        if key in where:
            raise ParamError(
                f"--config {path}: {shown(key)} is given twice, as {shown(where[key])} and as "
                f"{shown(dotted)}: keep one"
            )
        flat[key], where[key] = value, dotted


def build_params(config: str | Path | None = None, sets: list[str] | None = None, **direct: Any) -> Params:
    """Defaults, then a TOML file, then --set items, then direct keyword values."""
    values: dict[str, Any] = {}
    if config is not None:
        values.update(renamed(load_toml(config)))
    values.update(renamed(parse_set(sets or [])))
    values.update({k: val for k, val in direct.items() if val is not None})
    return Params(values)


__all__ = [
    "DT_MIN",
    "MAX_CONFIG_BYTES",
    "MAX_STEPS",
    "NONNEG",
    "POS",
    "RENAMED",
    "SPECS",
    "Groups",
    "ParamError",
    "Params",
    "Spec",
    "build_params",
    "coerce",
    "load_toml",
    "parse_set",
    "renamed",
]
