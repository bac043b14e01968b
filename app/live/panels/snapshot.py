"""What a live or replayed run publishes, and what every reader of it draws from.

A `Snapshot` is the latest state of a run (its trace row, the last `HISTORY_TIME` of rows,
the window's statistics, the stability verdict, the session's phase and message): the live
simulation thread (stickslip.app.live.session) and a replay's clock (stickslip.app.live.replay) both make
them; the scene, the readouts and the plots only read them. This module also owns the rows
kept for the spectrum and the Listen clip (`RowRing`, `LONG_HISTORY_TIME`), the playback
rates both accept (`RATE_RANGE`, `check_rate`), a window's statistics (`window_statistics`),
the stability verdict at the running speed (`StabilityVerdict`), and `regime_text`, the
regime shown for a snapshot's window with the thresholds of stickslip.model.analysis.regime.
Nothing here imports viser or starts a thread.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field

import numpy as np

from stickslip.model.analysis import stability
from stickslip.model.analysis.regime import (
    STEADY_AMPLITUDE,
    Regime,
    classify,
    decay_ratio,
    dominant_frequency,
    stick_fraction,
)
from stickslip.model.description.params import Params
from stickslip.model.systems.layout import CH, N_CH

#: Simulated time kept for the plots and the window statistics.
HISTORY_TIME = 5.0
#: Simulated time kept for the spectrum and the Listen clip (at most LONG_ROWS rows).
LONG_HISTORY_TIME = 100.0
LONG_ROWS = 50_000
#: Allowed playback rates (simulated time units per wall second): slower than 1e-4 nothing
#: moves, faster than 1e5 the machine only drops time.
RATE_RANGE = (1e-4, 1e5)
#: A window's dominant frequency is computed from more rows than this (0 below: too short).
MIN_WINDOW_ROWS = 64
#: A disc at rest whose pads stick for at least this share of the window is shown as "pads stuck".
AT_REST_STUCK_SHARE = 0.99


def check_rate(rate: float, what: str = "rate") -> float:
    """``rate`` if it is a finite number in RATE_RANGE; ValueError naming the range otherwise."""
    lo, hi = RATE_RANGE
    if not (math.isfinite(rate) and lo <= rate <= hi):
        raise ValueError(f"{what}={rate}: must be in [{lo:g}, {hi:g}] (simulated time units per wall second)")
    return float(rate)


class RowRing:
    """The last ``capacity`` trace rows, appended chunk by chunk without reallocating."""

    def __init__(self, capacity: int) -> None:
        self.buf = np.empty((max(2, capacity), N_CH))
        self.n = 0  # rows written in all
        self.lock = threading.Lock()

    def extend(self, rows: np.ndarray) -> None:
        cap = len(self.buf)
        rows = rows[-cap:]
        with self.lock:
            i = self.n % cap
            first = min(len(rows), cap - i)
            self.buf[i : i + first] = rows[:first]
            self.buf[: len(rows) - first] = rows[first:]
            self.n += len(rows)

    def last(self, duration: float) -> np.ndarray:
        """A copy of the rows of the last ``duration`` time units, oldest first."""
        cap = len(self.buf)
        with self.lock:
            k = min(self.n, cap)
            if k == 0:
                return np.empty((0, N_CH))
            i = self.n % cap
            rows = np.concatenate([self.buf[i:k], self.buf[:i]]) if self.n > cap else self.buf[:k].copy()
        return rows[rows[:, 0] > rows[-1, 0] - duration]


@dataclass
class Snapshot:
    """The latest published state: what the scene and the readouts draw."""

    t: float
    row: np.ndarray  # the latest trace row (channels of stickslip.model.schemes.rk4.CHANNELS)
    w_field: np.ndarray | None  # W at the nodes (FD model) or None
    playing: bool
    rate: float
    params: Params
    history: np.ndarray  # (n, N_CH) rows of the last HISTORY_TIME
    stick_fraction: float
    dominant_hz: float
    verdict: dict[str, float | None] = field(default_factory=dict)
    recording: str | None = None
    message: str = ""
    steps_per_s: float = 0.0
    seq: int = 0
    phase: str = "running"  # starting (kernels compiling/loading), running, failed
    phase_since: float = 0.0  # perf_counter() when the phase began
    error: str | None = None

    def __getitem__(self, name: str) -> float:
        return float(self.row[CH[name]])


class StabilityVerdict:
    """Linear stability at the running speed: the snapshot's ``verdict``.

    ``max_real`` (the largest growth rate, stability.max_real_part; None at rest, where there
    is no sliding equilibrium) is solved again when v moves by 0.01, ``critical_speed``
    (stability.critical_speed) when a parameter other than the speed law changes."""

    def __init__(self) -> None:
        self._verdict: dict[str, float | None] = {}
        self._key: tuple | None = None

    def now(self) -> dict[str, float | None]:
        return dict(self._verdict)

    def update(self, params: Params, v: float) -> None:
        key = (
            round(v, 2) if v > 0.0 else -1.0,  # at rest is its own case (no sliding equilibrium)
            tuple(sorted((k, val) for k, val in params.values.items() if k not in ("v", "decel", "t_end"))),
        )
        if key == self._key:
            return
        if self._key is None or self._key[1] != key[1]:
            try:
                self._verdict["critical_speed"] = stability.critical_speed(params)
            except RuntimeError:
                self._verdict["critical_speed"] = None
        self._key = key
        if v <= 0.0:
            self._verdict["max_real"] = None
            return
        try:
            self._verdict["max_real"] = stability.max_real_part(params, v)
        except RuntimeError:
            self._verdict["max_real"] = None


def window_statistics(win: np.ndarray) -> tuple[float, float]:
    """(stick fraction, dominant frequency) of the upper pad over a window of trace rows: the
    snapshot's statistics, the same for the live run and a replay. The frequency is 0 (none) for a
    window too short or a pad at rest (half peak-to-peak at most `regime.STEADY_AMPLITUDE`, as in
    `regime.summarize` and the ensemble: a pad stuck on a disc at rest holds x exactly, and the
    largest bin of its round-off's spectrum read "0.2 cycles/unit")."""
    x = win[:, CH["x_u"]]
    moves = len(win) > MIN_WINDOW_ROWS and 0.5 * float(np.ptp(x)) > STEADY_AMPLITUDE
    dom = dominant_frequency(win[:, CH["t"]], x) if moves else 0.0
    return stick_fraction(win[:, CH["stick_u"]]), dom


#: How the live page words each regime of `analysis.regime.classify`.
REGIME_WORDS = {
    Regime.STEADY: "steady sliding",
    Regime.DECAYING: "sliding (decaying)",
    Regime.OSCILLATING: "sliding (oscillating)",
    Regime.STICK_SLIP: "stick-slip",
    Regime.BLOWUP: "blown up",
}


def regime_of_window(snap: Snapshot) -> Regime:
    """`analysis.regime.classify` of the snapshot's window: x_u's half peak-to-peak, the stick
    fraction and the decay from the first half of the window to the second."""
    x = snap.history[:, CH["x_u"]]
    if not len(x):
        return Regime.STEADY
    return classify(0.5 * float(np.ptp(x)), snap.stick_fraction, decay_ratio(x))


def regime_text(snap: Snapshot) -> str:
    """The regime of the snapshot's window (`regime_of_window`) in the page's words."""
    if snap.phase != "running":
        return snap.phase  # starting (kernels loading) or failed: no regime to tell yet
    if snap["v"] <= 0.0:
        return "disc at rest" + (", pads stuck" if snap.stick_fraction > AT_REST_STUCK_SHARE else "")
    return REGIME_WORDS[regime_of_window(snap)]


__all__ = [
    "HISTORY_TIME",
    "LONG_HISTORY_TIME",
    "RATE_RANGE",
    "REGIME_WORDS",
    "RowRing",
    "Snapshot",
    "StabilityVerdict",
    "check_rate",
    "regime_of_window",
    "regime_text",
    "window_statistics",
]
