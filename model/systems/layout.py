"""The pads as an axis, the reduced model's state layout, and the trace channels every system writes.

State of the reduced model (dimensionless, 14 entries; pads are an axis of length 2, index 0
the upper pad, 1 the lower, with the side sign +1, -1)::

    [x_u, x_l, y_u, y_l, phi_u, phi_l, M,  x_u', x_l', y_u', y_l', phi_u', phi_l', M']

A trace row (`CHANNELS`) is the same for every system: t, those 14 states (the FD disc writes
M as the projection of W on Eq. 8's trial function), the contact values of each pad
(`AUX_NAMES`, pad-minor), then v, sigma and W under the pads. `write_channels` is the one
writer of that layout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stickslip.model.jit import inline

N_PAD = 2
PAD_NAMES = ("upper", "lower")
PAD_SUFFIX = ("u", "l")
SIDE = (1.0, -1.0)  # the side sign of Eqs. (4a-c) (+1) and (4d-f) (-1)
N_DOF = 7
N_STATE = 2 * N_DOF
IX, IY, IPHI, IM = 0, 2, 4, 6  # offsets of x, y, phi (each N_PAD long) and M
# fmt: off
STATE_NAMES = (
    "x_u", "x_l", "y_u", "y_l", "phi_u", "phi_l", "M",
    "xd_u", "xd_l", "yd_u", "yd_l", "phid_u", "phid_l", "Md",
)
# fmt: on
#: The contact values `pad_rhs` reports for each pad, in this order.
AUX_NAMES = ("P", "F", "mu", "vr", "s", "stick")
#: Contact values per step: AUX_NAMES for each pad (pad-major), then W under the pads.
N_AUX = N_PAD * len(AUX_NAMES) + 1

CHANNELS: tuple[str, ...] = (
    "t",
    *STATE_NAMES,
    *(f"{name}_{pad}" for name in AUX_NAMES for pad in PAD_SUFFIX),
    "v",
    "sigma",
    "w",
)
CH = {name: i for i, name in enumerate(CHANNELS)}


def _symbol(name: str) -> str:
    """A channel's name in the paper's symbols: pad 1 is the upper pad, 2 the lower (x_u -> x1,
    xd_l -> x2_dot, P_u -> P1), the disc's M and M_dot, W under the pads, t, v, sigma."""
    base, _, pad = name.partition("_")
    if pad not in PAD_SUFFIX:
        return {"Md": "M_dot", "w": "W"}.get(name, name)
    number = str(PAD_SUFFIX.index(pad) + 1)
    if base.endswith("d") and base[:-1] in ("x", "y", "phi"):
        return f"{base[:-1]}{number}_dot"
    return f"{base}{number}"


#: Every trace channel under its paper symbol (`Result["x1"]` is `Result["x_u"]`): the public,
#: stable names of docs/api.md. Pad 1 is the upper pad (side +1), pad 2 the lower (side -1).
SYMBOLS: dict[str, str] = {_symbol(name): name for name in CHANNELS}


def channel(name: str) -> int:
    """The trace column of a channel named either way (``x1`` or ``x_u``); a KeyError lists both."""
    if name in CH:
        return CH[name]
    if name in SYMBOLS:
        return CH[SYMBOLS[name]]
    raise KeyError(f"no channel {name!r}: the channels are {', '.join(SYMBOLS)} (or {', '.join(CHANNELS)})")


@dataclass(frozen=True)
class PadTrace:
    """One pad's columns of a trace (views, no copies), named as the paper names them without the
    pad's number: ``result.pads.upper.x`` is x1."""

    x: np.ndarray
    y: np.ndarray
    phi: np.ndarray
    x_dot: np.ndarray
    y_dot: np.ndarray
    phi_dot: np.ndarray
    P: np.ndarray
    F: np.ndarray
    mu: np.ndarray
    vr: np.ndarray
    s: np.ndarray
    stick: np.ndarray

    @classmethod
    def of(cls, trace: np.ndarray, pad: int) -> PadTrace:
        n = str(pad + 1)
        cols = {f: f"{f[:-4]}{n}_dot" if f.endswith("_dot") else f"{f}{n}" for f in cls.__dataclass_fields__}
        return cls(**{f: trace[:, CH[SYMBOLS[sym]]] for f, sym in cols.items()})


@dataclass(frozen=True)
class Pads:
    """Both pads of a trace: ``upper`` (pad 1, side +1) and ``lower`` (pad 2, side -1)."""

    upper: PadTrace
    lower: PadTrace

    @classmethod
    def of(cls, trace: np.ndarray) -> Pads:
        return cls(*(PadTrace.of(trace, i) for i in range(N_PAD)))


N_CH = len(CHANNELS)
_T, _S0, _AUX0, _V, _SIGMA, _W = CH["t"], CH["x_u"], CH["P_u"], CH["v"], CH["sigma"], CH["w"]
_N_Q = len(AUX_NAMES)


@dataclass(frozen=True)
class PadAxis:
    """Where each pad coordinate sits in a system's state: name -> (upper index, lower index)."""

    index: dict[str, tuple[int, int]]

    @classmethod
    def of(cls, names: tuple[str, ...]) -> PadAxis:
        """From state names ending in _u / _l."""
        out: dict[str, list[int]] = {}
        for j, name in enumerate(names):
            base, _, pad = name.rpartition("_")
            if pad in PAD_SUFFIX:
                out.setdefault(base, [0, 0])[PAD_SUFFIX.index(pad)] = j
        return cls({k: (v[0], v[1]) for k, v in out.items()})


@inline
def write_channels(row, t, s, aux, v, sigma):  # type: ignore[no-untyped-def]
    """One trace row from the reduced-layout state ``s`` (14) and the contact values ``aux``."""
    row[_T] = t
    for j in range(N_STATE):
        row[_S0 + j] = s[j]
    for q in range(_N_Q):
        for i in range(N_PAD):
            row[_AUX0 + N_PAD * q + i] = aux[_N_Q * i + q]
    row[_V] = v
    row[_SIGMA] = sigma
    row[_W] = aux[N_AUX - 1]


__all__ = [
    "AUX_NAMES",
    "CH",
    "CHANNELS",
    "IM",
    "IPHI",
    "IX",
    "IY",
    "N_AUX",
    "N_CH",
    "N_DOF",
    "N_PAD",
    "N_STATE",
    "PAD_NAMES",
    "PAD_SUFFIX",
    "SIDE",
    "STATE_NAMES",
    "PadAxis",
    "write_channels",
]
