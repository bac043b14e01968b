"""The live recording's thinning: every n-th sample, n chosen so that a fixed number of rows per
wall second is written whatever the rate (stickslip.app.live.budget uses it for `live --record`)."""

from __future__ import annotations

import math

import numpy as np

#: The budget: trace rows written per wall second, at most (rate 1 writes 200: all of them; a row
#: of the ~37 scalar entities takes ~800 B on disk, measured).
ROWS_PER_WALL_S = 2000.0
#: The thinning is decided again from the rows that came in the last THIN_WINDOW_S wall seconds.
THIN_WINDOW_S = 0.5


class Thinning:
    """Keep every ``stride``-th row, the stride chosen so that at most ``rows_per_s`` rows per
    wall second are kept (decided every THIN_WINDOW_S from the rows that came)."""

    def __init__(self, rows_per_s: float = ROWS_PER_WALL_S) -> None:
        self.rows_per_s = rows_per_s
        self.stride = 1
        self.max_stride = 1
        self.rows_in = 0
        self.rows_kept = 0
        self.changes: list[tuple[float, int]] = []  # (t, stride) from then on
        self._count = 0
        self._since: float | None = None
        self._window_rows = 0
        self._down = 0  # windows in a row that asked for a smaller stride
        self._window_t0 = 0.0
        self.time_per_s = 0.0  # simulated time units per wall second, over the last window

    def take(self, rows: np.ndarray, now: float) -> np.ndarray:
        """The indices of ``rows`` to keep; the stride follows the rows' arrival rate."""
        n = len(rows)
        if self._since is None:
            self._since, self._window_t0 = now, float(rows[0, 0]) if n else 0.0
        window = THIN_WINDOW_S if self.changes else THIN_WINDOW_S / 5  # the first decision soon
        if now - self._since >= window and n:  # the rows before these came in the window
            per_s = self._window_rows / (now - self._since)
            self.time_per_s = (float(rows[0, 0]) - self._window_t0) / (now - self._since)
            self._window_t0 = float(rows[0, 0])
            want = max(1, math.ceil(per_s / (1.02 * self.rows_per_s)))  # 2 %: the arrival's jitter
            first = not self.changes
            self._down = self._down + 1 if want < self.stride else 0  # down after two windows agree
            if first or want > self.stride or self._down >= 2:
                self.stride = want
                self.max_stride = max(self.max_stride, want)
                self.changes.append((float(rows[0, 0]) if n else math.nan, want))
            self._since, self._window_rows = now, 0
        self._window_rows += n
        keep = np.nonzero((self._count + np.arange(n)) % self.stride == 0)[0]
        self._count += n
        self.rows_in += n
        self.rows_kept += len(keep)
        return keep

    def properties(self) -> dict[str, object]:
        """The file's `thinning` property: how the rows were thinned."""
        changes = self.changes or [(0.0, 1)]
        return {
            "thinned": self.max_stride > 1,
            "budget_rows_per_wall_s": self.rows_per_s,
            "stride_now": self.stride,
            "stride_max": self.max_stride,
            "rows_in": self.rows_in,
            "rows_kept": self.rows_kept,
            "change_t": [t for t, _ in changes],
            "change_stride": [k for _, k in changes],
        }


__all__ = ["ROWS_PER_WALL_S", "THIN_WINDOW_S", "Thinning"]
