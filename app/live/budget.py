"""The live recording's budget: thinned rows at high rates, a size cap, the file's `thinning` property.

At rate 1 every sample is kept; faster, the rows are thinned to every n-th sample so that at most
`ROWS_PER_WALL_S` rows are written per wall second, and the recorder's mesh frames are halved until
at most `FRAMES_PER_WALL_S` are drawn (`Thinning`, `BudgetedLogger`); the file's `thinning` property
says how. The file is closed complete at ``max_bytes`` (`--record-max`, by default half the free
disk), with notices at `WARN_FRACTION` and at the cap (the terminal, and the page through
`LiveLoggers.notice`), and the session goes on unrecorded. A write failure (a full disk, a file
system gone read-only) does the same: the file is closed as far as it was written, one notice
says where and why, the session goes on unrecorded, and the command exits 1 at its end.
`LiveLoggers` is the logger factory of `stickslip live` (stickslip.app.live.recording.LiveRecording
calls it with each file).

A live recording is written without a footer (Rerun's chunk manifest, which its file sink keeps in
memory until the file closes: ~170 KB per batch, measured) and in batches every `LIVE_FLUSH_S`,
so its samples reach the disk every ~2 s of wall time (a SIGKILL loses at most that) while the
process stays flat (~4 KB per batch). The reader, `check`, `replay` and the viewer read such a file
from its start; `rerun rrd optimize` adds a footer where `rerun rrd verify` is wanted.
"""

from __future__ import annotations

import collections
import dataclasses
import math
import re
import sys
import time
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from stickslip.app.live.thinning import ROWS_PER_WALL_S, THIN_WINDOW_S, Thinning
from stickslip.app.recording.errors import RecordingWriteError
from stickslip.model.integration.simulate import Status

#: A live recording's batches: at most this many rows, or this many wall seconds (a SIGKILL
#: loses at most the last LIVE_FLUSH_S of the session; the writer's FLUSH_S).
LIVE_FLUSH_ROWS = 65536
LIVE_FLUSH_S = 2.0
#: ... and mesh frames per wall second, at most (the recorder's frame rate is halved until they fit).
FRAMES_PER_WALL_S = 60.0
#: The default --record-max: this fraction of the free disk where the recording is written.
FREE_FRACTION = 0.5
#: Smallest --record-max (bytes) and the fraction of it at which the page and terminal warn.
MIN_RECORD_BYTES = 1e6
WARN_FRACTION = 0.8
#: Under a small cap batches are written more often (at most every LIVE_FLUSH_S, at least every
#: CAP_FLUSH_MIN_S): this many wall seconds per MB of cap (a 6 MB cap: every 0.3 s).
CAP_FLUSH_S_PER_MB = 0.05
CAP_FLUSH_MIN_S = 0.25
#: The file is closed this far ahead of the cap: the largest batch seen so far (what may still be
#: on its way to the disk when the rows not yet handed to Rerun are dropped) and this many bytes
#: for the end-of-run record. A batch larger than those seen (the simulation thread stalled under
#: load: CI's one miss, 6.16 MB for a 6 MB cap) is cut to fit by the writer itself
#: (`BatchWriter.max_bytes`, this far under the cap), and the file is closed then.
CLOSE_BYTES = 50_000
#: ... of the last this many batches (the first, at full density before the thinning's first
#: decision, can be several times the later ones).
STEPS_KEPT = 6


def _rerun_logger(path: Path, max_bytes: float | None = None) -> Any:
    from stickslip.app.recording.recorder import RerunLogger  # rerun: only when recording

    # a live session has no end: no footer (its manifest would grow in memory by ~170 KB per
    # batch, ~300 MB an hour at a batch every 2 s), so the batches can reach the disk every 2 s
    return RerunLogger(
        path,
        properties={"command": "stickslip live"},
        flush_rows=LIVE_FLUSH_ROWS,
        flush_s=flush_interval(max_bytes),
        footer=False,
        confirm=max_bytes is not None,  # each batch on disk before the next: the cap reads the size
        # the writer's own guard: a batch larger than the projection saw coming is cut to fit
        max_bytes=None if max_bytes is None else max_bytes - CLOSE_BYTES,
        eager_rows=None,  # few large batches: each adds to the file and to the reader's work
        open_later=False,  # the budget sends its thinning property at start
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
        self.capped = False  # closed before the session's end: at the cap, or on a write failure
        self.failed: str | None = None  # the write failure's reason (then capped too)
        self.closed = False
        self.clean = False  # closed with its end-of-run record written
        self.close_error: str | None = None
        self.t_end = 0.0
        self._warned = False
        self._stride_sent = 0
        self._size = 0
        #: the file's last growths between two looks (a batch each): the largest is what may be in flight
        self._steps: collections.deque[int] = collections.deque(maxlen=STEPS_KEPT)

    @property
    def error(self) -> BaseException | None:
        return None if self.capped else self.inner.error

    def start(self, sim: Any) -> None:
        try:
            self.inner.start(sim)
        except RecordingWriteError as exc:
            self._write_failed(exc)
            return
        self._send_thinning()
        self._size = self.path.stat().st_size if self.path.is_file() else 0  # the static data: no batch

    def chunk(self, chunk: Any) -> None:
        if self.capped or len(chunk.rows) == 0:
            return
        try:
            self._take(chunk)
        except RecordingWriteError as exc:
            self._write_failed(exc)
            return
        failure = self.inner.error  # kept by the recorder's writer thread
        if isinstance(failure, RecordingWriteError):
            self._write_failed(failure)

    def _write_failed(self, exc: RecordingWriteError) -> None:
        """The file cannot be written on: closed as far as written, one notice, the session goes on."""
        self.capped, self.closed, self.failed = True, True, exc.reason
        close = getattr(self.inner, "close_quietly", None)
        if close is not None:
            close()  # never raises; a dead file writer is not waited on (app/recording/writer.py)
        t_file = float(getattr(self.inner, "t_written", exc.t_written))
        self._say(
            f"error: recording {self.path} stopped at t = {self.t_end:.6g}: {exc.reason}; the file holds "
            f"t = 0 to {t_file:.6g} (stickslip check reads it); the session goes on without recording"
        )

    def _take(self, chunk: Any) -> None:
        keep = self.thinning.take(chunk.rows, time.monotonic())
        if len(keep) < len(chunk.rows):
            fields = {k: v[keep] for k, v in chunk.fields.items() if len(v) == len(chunk.rows)}
            chunk = dataclasses.replace(chunk, rows=chunk.rows[keep], fields=fields)
        self._budget_frames()
        if self.thinning.stride != self._stride_sent:
            self._send_thinning()
        if len(chunk.rows):
            self.t_end = float(chunk.rows[-1, 0])
            self.inner.chunk(chunk)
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
        if size > self._size:
            self._steps.append(size - self._size)
            self._size = size
        # at the close the rows not yet handed to Rerun are dropped: what may still reach the file
        # is the batch in flight (at most the largest recent step) and the end-of-run record
        projected = size + max(self._steps, default=0) + CLOSE_BYTES
        if projected >= self.max_bytes or getattr(self.inner, "full", False):
            self.capped = True
            self._close(self._cap_result(), drop_pending=True)
            t_file = float(getattr(self.inner, "t_written", self.t_end))
            self._say(
                f"recording {self.path} reached --record-max = {self.max_bytes / 1e6:.0f} MB at "
                f"t = {self.t_end:.6g}: closed complete (its rows end at t = {t_file:.6g}); the session "
                "goes on without recording"
            )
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

    def _close(self, result: Any, drop_pending: bool = False) -> None:
        if self.closed:
            return
        self.closed = True
        self._send_thinning()
        if drop_pending and hasattr(self.inner, "close"):
            self.inner.close(result.status, result.message, result.t_end, drop_pending=True)
        else:
            self.inner.end(result)
        self.clean = True

    def end(self, result: Any) -> None:
        if not self.capped:
            self.t_end = float(getattr(result, "t_end", self.t_end))
        self._close(result)

    def summary(self) -> str:
        """One line for the terminal: the file, its simulated time, its size, complete or not."""
        from stickslip.app.recording.rrd import scan

        t_file = float(getattr(self.inner, "t_written", self.t_end)) if self.capped else self.t_end
        if self.failed is not None:
            size = self.path.stat().st_size if self.path.is_file() else 0
            return (
                f"recording {self.path}: NOT complete: stopped by a write failure ({self.failed}); "
                f"t = 0 to {t_file:.6g} time units, {size / 1e6:.1f} MB, readable up to there"
            )
        try:
            framing = scan(self.path)
        except (OSError, ValueError, RuntimeError) as exc:
            return f"recording {self.path}: cannot be read back ({exc})"
        whole = self.clean and not framing.torn
        state = "complete" if whole else "NOT complete (cut off: `stickslip check` reads what is there)"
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
            f"recording saved: {self.path}: t = 0 to {t_file:.6g} time units, "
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
        """The file being written (the last one made) was closed before the session's end (at its
        cap or on a write failure): nothing is being recorded."""
        return bool(self.made) and self.made[-1].capped

    def failed(self) -> bool:
        """A recording of this session stopped on a write failure (the command then exits 1)."""
        return any(logger.failed is not None for logger in self.made)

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
    "THIN_WINDOW_S",
    "BudgetedLogger",
    "LiveLoggers",
    "Thinning",
    "parse_size",
]
