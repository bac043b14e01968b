"""The one progress reporter of the command line: `run`'s simulated time and a sweep's run-steps.

On a terminal it is a one-line bar on stderr, redrawn in place; with ``lines`` (``--progress``
into a pipe or a CI log) it prints one plain line at most every LINE_S seconds instead; elsewhere
it is silent. Call it with (done, total), or hand it to `simulate` as an observer: it then
reports the simulated time against ``total`` (t_end).
"""

from __future__ import annotations

import math
import sys
import time


class Progress:
    """``label``'s progress in ``unit`` (rates in millions where ``millions``)."""

    LINE_S = 1.0
    WIDTH = 30

    def __init__(self, label: str, total: float = 0.0, unit: str = "run-steps", millions: bool = True,
                 enabled: bool | None = None, lines: bool = False) -> None:  # fmt: skip
        self.label, self.total, self.unit, self.millions = label, total, unit, millions
        tty = sys.stderr.isatty()
        self.enabled = (tty or lines) if enabled is None else enabled
        self.lines = lines and not tty
        self.t0 = time.perf_counter()
        self._last_line = -math.inf

    def __call__(self, done: float, total: float | None = None) -> None:
        if not self.enabled:
            return
        total = self.total if total is None else total
        frac = min(1.0, done / total) if total else 1.0
        wall = time.perf_counter() - self.t0
        rate = done / wall if wall > 0 else 0.0
        per_s = f"{rate / 1e6:.1f} M {self.unit}/s" if self.millions else f"{rate:,.0f} {self.unit}/s"
        eta = wall * (1 - frac) / frac if frac > 0 else math.inf
        if self.lines:
            if wall - self._last_line >= self.LINE_S or done >= total:
                self._last_line = wall
                print(f"{self.label}: {100 * frac:.1f} % ({done:,.6g} of {total:,.6g} {self.unit}), {per_s}, "
                      f"ETA {eta:.0f} s", file=sys.stderr, flush=True)  # fmt: skip
            return
        bar = "#" * int(self.WIDTH * frac)
        sys.stderr.write(
            f"\r{self.label} [{bar:<{self.WIDTH}s}] {100 * frac:5.1f}%  {per_s}  ETA {eta:5.0f} s"
        )
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and not self.lines:
            sys.stderr.write("\n")

    # --- as an observer of simulate: the simulated time against total (t_end) ---
    def start(self, sim: object) -> None:
        self.t0 = time.perf_counter()

    def chunk(self, chunk: object) -> None:
        rows = chunk.rows  # type: ignore[attr-defined]
        if len(rows):
            self(float(rows[-1, 0]))

    def end(self, result: object) -> None:
        self.close()


__all__ = ["Progress"]
