"""The live session's recording: at most one open Rerun logger, one run per file, within a budget.

`LiveRecording` owns the logger of `stickslip live` (stickslip.app.recording.recorder.RerunLogger,
or a factory the tests pass): it opens one on a path, feeds it every chunk the simulation
thread takes, and closes it with the run's `Result`. Any failure to write (at open, on a
chunk, or one the recorder's writer thread has kept) is raised as `RecordingFailed` with
one line naming the file, so the session stops at once and says why. After a reset the
recording goes on in the next file (`next_recording_path`: ``run.rrd`` -> ``run-2.rrd``).
Only the simulation thread calls it (stickslip.app.live.session.LiveSim).

Its loggers keep to the recording budget (stickslip.app.live.budget: thinned rows at high rates,
the --record-max cap). Those of `stickslip live` (`LiveLoggers`) also take a write failure
themselves: the file is closed as written, a notice says where and why, and the session goes on
unrecorded (the command exits 1 at its end); `RecordingFailed` then comes only from other loggers
(a test's factory) or from a failure that is not a write failure.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from stickslip.app.live.budget import LIVE_FLUSH_ROWS, LIVE_FLUSH_S, LiveLoggers


def next_recording_path(path: Path) -> Path:
    """``run.rrd`` -> ``run-2.rrd`` -> ``run-3.rrd``: the file a reset session records into next."""
    stem, n = path.stem, 2
    head, _, tail = stem.rpartition("-")
    if head and tail.isdigit() and len(tail) <= 3:  # a counter, not a time stamp (live-DATE-TIME)
        stem, n = head, int(tail) + 1
    return path.with_name(f"{stem}-{n}{path.suffix}")


class RecordingFailed(RuntimeError):
    """Writing the live recording failed (the message names the file and the reason)."""

    def __init__(self, path: Path | str, cause: BaseException | str) -> None:
        reason = cause.strerror if isinstance(cause, OSError) and cause.strerror else str(cause)
        # the recorder's own messages name the file already: say it once
        super().__init__(reason if str(path) in reason else f"recording to {path} failed: {reason}")


class LiveRecording:
    """The open logger, if any (``logger_factory(path)`` makes one; default a RerunLogger)."""

    def __init__(self, logger_factory: Callable[[Path], Any] | None = None) -> None:
        self._factory = logger_factory or LiveLoggers()
        self._logger: Any = None

    @property
    def path(self) -> Path | None:
        """The file being written, or None when not recording."""
        return self._logger.path if self._logger is not None else None

    @property
    def active(self) -> bool:
        return self._logger is not None

    def open(self, path: Path, sim: Any) -> None:
        """Start writing ``sim``'s run to ``path`` (the caller closed any earlier recording)."""
        logger = self._factory(path)
        try:
            logger.start(sim)
        except Exception as exc:
            raise RecordingFailed(path, exc) from exc
        self._logger = logger

    def chunk(self, chunk: Any) -> None:
        """Log one chunk; a failure (now, or kept by the writer thread) raises RecordingFailed."""
        if self._logger is None:
            return
        try:
            self._logger.chunk(chunk)
        except Exception as exc:
            raise RecordingFailed(self._logger.path, exc) from exc
        # the recorder's writer thread keeps its exception until end(): look now, so a
        # failing disk stops the session at once instead of at exit
        failure = self._logger.error
        if failure is not None:
            raise RecordingFailed(self._logger.path, failure)

    def close(self, result: Any) -> Path | None:
        """End the recording with ``result``; returns the file closed (None when none was open)."""
        if self._logger is None:
            return None
        logger, self._logger = self._logger, None
        logger.end(result)
        return logger.path

    def abandon(self, result: Any) -> None:
        """Close after a failure: a second error is dropped (the first one is the one reported)."""
        logger, self._logger = self._logger, None
        if logger is not None:
            try:
                logger.end(result)
            except Exception:
                pass


__all__ = ["LIVE_FLUSH_ROWS", "LIVE_FLUSH_S", "LiveRecording", "RecordingFailed", "next_recording_path"]
