"""The recording's write failure, in a module without Rerun (the live budget catches it: no import cost)."""

from __future__ import annotations


class RecordingWriteError(RuntimeError):
    """The recording could not be written on (disk full, read-only, ...): one line, path and reason.

    ``reason`` is the why alone (``no space left on the device``), ``t_written`` where the file's
    rows end."""

    def __init__(self, message: str, reason: str = "", t_written: float = 0.0) -> None:
        super().__init__(message)
        self.reason = reason or message
        self.t_written = t_written


__all__ = ["RecordingWriteError"]
