"""What a live or replayed run publishes, and what every reader of it draws from.

A `Snapshot` is the latest state of a run (its trace row, the last `HISTORY_TIME` of rows,
the window's statistics, the stability verdict, the session's phase and message): the live
simulation thread (stickslip.app.live) and a replay's clock (stickslip.app.replay) both make
them; the scene, the readouts and the plots only read them. This module also owns the rows
kept for the spectrum and the Listen clip (`RowRing`, `LONG_HISTORY_TIME`), the playback
rates both accept (`RATE_RANGE`, `check_rate`), and `regime_text`, the regime shown for a
snapshot's window with the thresholds of stickslip.model.analysis.regime. Nothing here
imports viser or starts a thread.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field

import numpy as np

from stickslip.model.analysis.regime import STEADY_AMPLITUDE, STICK_FRACTION_MIN
from stickslip.model.description.params import Params
from stickslip.model.integration.rk4 import CH, N_CH

#: Simulated time kept for the plots and the window statistics.
HISTORY_TIME = 5.0
#: Simulated time kept for the spectrum and the Listen clip (at most LONG_ROWS rows).
LONG_HISTORY_TIME = 100.0
LONG_ROWS = 50_000
#: Allowed playback rates (simulated time units per wall second): slower than 1e-4 nothing
#: moves, faster than 1e5 the machine only drops time.
RATE_RANGE = (1e-4, 1e5)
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
    row: np.ndarray  # the latest trace row (channels of stickslip.model.integration.rk4.CHANNELS)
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


def regime_text(snap: Snapshot) -> str:
    """stick-slip, sliding (oscillating) or steady sliding, from the snapshot's window.

    The thresholds are stickslip.model.analysis.regime's: the pads stick for at least
    STICK_FRACTION_MIN of the window (stick-slip), or x's half peak-to-peak is above
    STEADY_AMPLITUDE (oscillating), or neither (steady)."""
    if snap.phase != "running":
        return snap.phase  # starting (kernels loading) or failed: no regime to tell yet
    if snap["v"] <= 0.0:
        return "disc at rest" + (", pads stuck" if snap.stick_fraction > AT_REST_STUCK_SHARE else "")
    if snap.stick_fraction >= STICK_FRACTION_MIN:
        return "stick-slip"
    x = snap.history[:, CH["x_u"]]
    oscillating = len(x) and 0.5 * np.ptp(x) > STEADY_AMPLITUDE
    return "sliding (oscillating)" if oscillating else "steady sliding"


__all__ = [
    "HISTORY_TIME",
    "LONG_HISTORY_TIME",
    "RATE_RANGE",
    "RowRing",
    "Snapshot",
    "check_rate",
    "regime_text",
]
