"""Signals and exit codes, the one way every command handles them (docs/reliability.md).

Until a command takes SIGTERM over, `exit_at_once` ends the process with one line and 143
(start-up, imports, kernel compiles: nothing is open yet). A command with something to close (a
recording, a sweep's table) runs its work inside ``with Interrupts() as stop:``: SIGTERM then
arrives as KeyboardInterrupt, like Ctrl-C, so the same ``except KeyboardInterrupt`` closes the
files; afterwards ``stop.code`` is the exit code (128 + the signal's number: 130 for Ctrl-C, 143
for SIGTERM) and ``stop.why`` says which, in words.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from types import FrameType, TracebackType

EXIT_USAGE = 2
EXIT_SIGINT, EXIT_SIGTERM = 128 + signal.SIGINT, 128 + signal.SIGTERM  # 130, 143: as shells report them


def exit_at_once(who: str) -> signal.Handlers | None:
    """SIGTERM ends the process now with '<who>: stopped by SIGTERM' and 143 (main thread only;
    returns the previous handler, None off the main thread). ``os._exit``, not an exception:
    raised from a handler it can land in a ctypes callback of numba's compiler and be lost."""

    def handler(signum: int, frame: FrameType | None) -> None:
        sys.stderr.write(f"{who}: stopped by SIGTERM\n")
        sys.stderr.flush()
        os._exit(EXIT_SIGTERM)

    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, handler)  # type: ignore[return-value]


class Interrupts:
    """SIGTERM raised as KeyboardInterrupt inside the block (Ctrl-C already is); the signals
    received are kept for the exit code. The previous handler is restored on leaving."""

    def __init__(self) -> None:
        self.received: list[int] = []
        self._previous: object = None
        self._raise = True

    def _on_term(self, signum: int, frame: FrameType | None) -> None:
        self.received.append(signum)
        if self._raise:
            raise KeyboardInterrupt

    def settle(self) -> None:
        """From now on SIGTERM is only kept (for `code`), not raised: the cleanup after a command's
        wait (closing a recording, stopping a server) finishes even if a second one arrives."""
        self._raise = False

    def __enter__(self) -> Interrupts:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGTERM, self._on_term)
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGTERM, self._previous)  # type: ignore[arg-type]
            self._previous = None

    @property
    def code(self) -> int:
        """The exit code of an interrupted command: 143 after SIGTERM, else 130 (Ctrl-C)."""
        return 128 + self.received[-1] if self.received else EXIT_SIGINT

    @property
    def why(self) -> str:
        return "stopped by SIGTERM" if self.received else "interrupted"


__all__ = ["EXIT_SIGINT", "EXIT_SIGTERM", "EXIT_USAGE", "Interrupts", "exit_at_once"]
