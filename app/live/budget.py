"""The live recording's budget: thinned rows at high rates, a size cap, the file's `thinning` property.

At rate 1 every sample is kept; faster, the rows are thinned to every n-th sample so that at most
`ROWS_PER_WALL_S` rows are written per wall second, and the recorder's mesh frames are halved until
at most `FRAMES_PER_WALL_S` are drawn (`Thinning`, `BudgetedLogger`); the file's `thinning` property
says how. The file is closed complete at ``max_bytes`` (`--record-max`, by default half the free
disk), with notices at `WARN_FRACTION` and at the cap (the terminal, and the page through
`LiveLoggers.notice`), and the session goes on unrecorded. `LiveLoggers` is the logger factory
of `stickslip live` (stickslip.app.live.recording.LiveRecording calls it with each file).
"""

from __future__ import annotations

import dataclasses
import math
import re
import sys
import time
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from stickslip.model.integration.simulate import Status

#: A live recording's batches: at most this many rows, or this many wall seconds (a SIGKILL
#: loses at most the last LIVE_FLUSH_S of the session).
LIVE_FLUSH_ROWS = 65536
LIVE_FLUSH_S = 10.0
#: The budget: trace rows written per wall second, at most (rate 1 writes 200: all of them; a row
#: of the ~37 scalar entities takes ~800 B on disk, measured).
ROWS_PER_WALL_S = 2000.0
#: ... and mesh frames per wall second, at most (the recorder's frame rate is halved until they fit).
FRAMES_PER_WALL_S = 60.0
#: The thinning is decided again from the rows that came in the last THIN_WINDOW_S wall seconds.
THIN_WINDOW_S = 0.5
#: The default --record-max: this fraction of the free disk where the recording is written.
FREE_FRACTION = 0.5
#: Smallest --record-max (bytes) and the fraction of it at which the page and terminal warn.
MIN_RECORD_BYTES = 1e6
WARN_FRACTION = 0.8
#: Under a small cap batches are written more often (at most every LIVE_FLUSH_S, at least every
#: CAP_FLUSH_MIN_S): this many wall seconds per MB of cap.
CAP_FLUSH_S_PER_MB = 0.1
CAP_FLUSH_MIN_S = 0.5
#: The file is closed this far ahead of the cap: the footer (~6 % of a file, measured: ~300 B per
#: chunk), and the largest batch seen so far (what may still be on its way to the disk).
FOOTER_FRACTION = 0.08


def _rerun_logger(path: Path, max_bytes: float | None = None) -> Any:
    from stickslip.app.recording.recorder import RerunLogger  # rerun: only when recording

    # a live session has no end: batches are flushed every LIVE_FLUSH_S (not every 2 s),
    # which keeps the footer's in-memory index (~3 KB per chunk) growing at ~35 MB/hour
    # at rate 1 instead of ~170, while the file keeps its footer (rerun rrd verify)
    return RerunLogger(
        path,
        properties={"command": "stickslip live"},
        flush_rows=LIVE_FLUSH_ROWS,
        flush_s=flush_interval(max_bytes),
    )


def flush_interval(max_bytes: float | None) -> float:
    """Wall seconds between batches: LIVE_FLUSH_S, shorter under a small cap (it is met closer)."""
    if max_bytes is None:
        return LIVE_FLUSH_S
    return min(LIVE_FLUSH_S, max(CAP_FLUSH_MIN_S, CAP_FLUSH_S_PER_MB * max_bytes / 1e6))


def parse_size(text: str, flag: str = "--record-max") -> float:
    """'500M', '2G', '1.5GB', '800000000' -> bytes (decimal units, as the sizes printed); ValueError
    in one line naming ``flag`` and the allowed range."""

    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:e[0-9]+)?)\s*([kmgt]?)(?:i?b)?\s*", text.lower())
    value = float(m.group(1)) * 1000.0 ** " kmgt".index(m.group(2) or " ") if m else math.nan
    if not (math.isfinite(value) and value >= MIN_RECORD_BYTES):
        raise ValueError(f"{flag}={text}: must be a size of at least 1 MB, like 500M or 2G")
    return value


def default_max_bytes(path: Path) -> float | None:
    """FREE_FRACTION of the free disk where ``path`` is written (None where unknown)."""
    from stickslip.app.recording.writer import free_bytes  # rerun: only when recording

    free = free_bytes(path)
    return None if free is None else max(MIN_RECORD_BYTES, FREE_FRACTION * free)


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


class BudgetedLogger:
    """A live recording's logger within the budget: thins the rows, closes the file at the cap.

    ``inner`` is the RerunLogger (or a test's stand-in); ``notify`` gets each notice (80 %, the
    cap) once. After the cap the session goes on and this logger takes nothing more."""

    def __init__(
        self,
        inner: Any,
        max_bytes: float | None,
        notify: Callable[[str], None],
        rows_per_s: float = ROWS_PER_WALL_S,
    ) -> None:
        self.flush_s = flush_interval(max_bytes)  # as the factory made ``inner``
        self.inner = inner
        self.path: Path = inner.path
        self.max_bytes = max_bytes
        self.notify = notify
        self.thinning = Thinning(rows_per_s)
        self.frame_rate_top = self.frame_rate = self.frame_rate_min = float(getattr(inner, "frame_rate", 0.0))
        self.notice = ""  # the latest notice (the page shows it)
        self.capped = False
        self.closed = False
        self.close_error: str | None = None
        self.t_end = 0.0
        self._warned = False
        self._stride_sent = 0
        self._size = 0
        self._step = 0  # the largest growth of the file between two looks (one batch)

    @property
    def error(self) -> BaseException | None:
        return None if self.capped else self.inner.error

    def start(self, sim: Any) -> None:
        self.inner.start(sim)
        self._send_thinning()

    def chunk(self, chunk: Any) -> None:
        if self.capped or len(chunk.rows) == 0:
            return
        keep = self.thinning.take(chunk.rows, time.monotonic())
        if len(keep) < len(chunk.rows):
            fields = {k: v[keep] for k, v in chunk.fields.items() if len(v) == len(chunk.rows)}
            chunk = dataclasses.replace(chunk, rows=chunk.rows[keep], fields=fields)
        self._budget_frames()
        if self.thinning.stride != self._stride_sent:
            self._send_thinning()
        if len(chunk.rows):
            self.inner.chunk(chunk)
            self.t_end = float(chunk.rows[-1, 0])
        self._check_size()

    def _budget_frames(self) -> None:
        """Halve (or restore) the recorder's frame rate so that at most FRAMES_PER_WALL_S mesh
        frames are drawn per wall second (`RerunLogger.set_frame_rate`)."""
        top, per_s = self.frame_rate_top, self.thinning.time_per_s
        if not hasattr(self.inner, "set_frame_rate") or top <= 0 or per_s <= 0:
            return
        want = top
        while want * per_s > FRAMES_PER_WALL_S and want > top / 2**20:
            want /= 2
        if want < self.frame_rate or want >= 2 * self.frame_rate:  # down at once, up when clearly under
            self.inner.set_frame_rate(want)
            self.frame_rate = want
            self.frame_rate_min = min(self.frame_rate_min, want)
            self._stride_sent = -1  # the thinning property is sent again

    def _send_thinning(self) -> None:
        import rerun as rr

        self._stride_sent = self.thinning.stride
        rec = getattr(self.inner, "rec", None)
        if rec is not None:
            props = {
                **self.thinning.properties(),
                "thinned": self.thinning.max_stride > 1 or self.frame_rate_min < self.frame_rate_top,
                "frame_rate_now": self.frame_rate,
                "frame_rate_min": self.frame_rate_min,
                "frames_per_wall_s": FRAMES_PER_WALL_S,
                "record_max_bytes": self.max_bytes or 0.0,
            }
            rec.send_property("thinning", rr.AnyValues(**props))  # type: ignore[arg-type]

    def _check_size(self) -> None:
        """Warn at WARN_FRACTION of the cap; close at the cap (within the batch still pending)."""
        if self.max_bytes is None:
            return
        try:
            size = self.path.stat().st_size
        except OSError:
            return
        if size > self._size:  # the largest step: a batch's bytes, at most what is still pending
            self._step, self._size = max(self._step, size - self._size), size
        # two of the largest steps ahead: under load the writer thread can hold a batch more than the
        # last step showed (a clean-clone run under load closed 3.5 % past a 6 MB cap with one)
        projected = size * (1 + FOOTER_FRACTION) + 2 * self._step
        if projected >= self.max_bytes:
            self._say(
                f"recording {self.path} reached --record-max = {self.max_bytes / 1e6:.0f} MB at "
                f"t = {self.t_end:.6g}: closed complete; the session goes on without recording"
            )
            self.capped = True
            self._close(self._cap_result())
        elif projected >= WARN_FRACTION * self.max_bytes and not self._warned:
            self._warned = True
            self._say(
                f"recording {self.path} is at {100 * projected / self.max_bytes:.0f} % of "
                f"--record-max = {self.max_bytes / 1e6:.0f} MB (t = {self.t_end:.6g}); it closes there"
            )

    def _say(self, text: str) -> None:
        self.notice = text
        self.notify(text)

    def _cap_result(self) -> Any:
        """The end-of-run record of a file closed at the cap (what `RerunLogger.end` reads)."""

        return SimpleNamespace(
            status=Status.OK,
            message=f"live session: recording closed at --record-max at t={self.t_end:.6g}",
            t_end=self.t_end,
            steps=0,
            wall_s=0.0,
        )

    def _close(self, result: Any) -> None:
        if self.closed:
            return
        self.closed = True
        self._send_thinning()
        self.inner.end(result)

    def end(self, result: Any) -> None:
        if not self.capped:
            self.t_end = float(getattr(result, "t_end", self.t_end))
        self._close(result)

    def summary(self) -> str:
        """One line for the terminal: the file, its simulated time, its size, complete or not."""
        from stickslip.app.recording.rrd import scan

        try:
            framing = scan(self.path)
        except (OSError, ValueError, RuntimeError) as exc:
            return f"recording {self.path}: cannot be read back ({exc})"
        state = "complete" if framing.ended else "NOT complete (no footer: `rerun rrd optimize` repairs it)"
        thin = self.thinning
        how = (
            f"; thinned at the rate it ran (at most 1 in {thin.max_stride} samples kept: "
            f"{thin.rows_kept:,} of {thin.rows_in:,} rows kept)"
            if thin.max_stride > 1
            else ""
        )
        if self.frame_rate_min < self.frame_rate_top:
            how += f"; mesh frames down to {self.frame_rate_min:.3g} per time unit"
        cap = " (closed at --record-max)" if self.capped else ""
        return (
            f"recording saved: {self.path}: t = 0 to {self.t_end:.6g} time units, "
            f"{framing.size / 1e6:.1f} MB, {state}{cap}{how}"
        )


class LiveLoggers:
    """The logger factory of `stickslip live`: a `BudgetedLogger` per file, each capped at
    ``max_bytes`` (None: FREE_FRACTION of the free disk when the file is opened)."""

    def __init__(
        self,
        max_bytes: float | None = None,
        notify: Callable[[str], None] | None = None,
        rows_per_s: float = ROWS_PER_WALL_S,
        make: Callable[..., Any] = _rerun_logger,
    ) -> None:
        self.max_bytes = max_bytes
        self.notify = notify or _to_stderr
        self.rows_per_s = rows_per_s
        self.make = make
        self.made: list[BudgetedLogger] = []

    def __call__(self, path: Path) -> BudgetedLogger:
        cap = self.max_bytes if self.max_bytes is not None else default_max_bytes(path)
        logger = BudgetedLogger(self.make(path, cap), cap, self.notify, self.rows_per_s)
        self.made.append(logger)
        return logger

    def capped(self) -> bool:
        """The file being written (the last one made) was closed at its cap."""
        return bool(self.made) and self.made[-1].capped

    def notice(self) -> str:
        """The latest notice of the file being written (or of the last one, once capped)."""
        return self.made[-1].notice if self.made else ""


def _to_stderr(text: str) -> None:
    print(f"stickslip live: {text}", file=sys.stderr, flush=True)


__all__ = [
    "FRAMES_PER_WALL_S",
    "LIVE_FLUSH_ROWS",
    "LIVE_FLUSH_S",
    "ROWS_PER_WALL_S",
    "BudgetedLogger",
    "LiveLoggers",
    "Thinning",
    "parse_size",
]
