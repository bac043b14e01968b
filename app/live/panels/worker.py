"""A background worker that computes one result per key, always for the key asked for last.

The live page's slow panels (the Campbell grid, the bifurcation diagram) ask for the result of the
parameters now on every frame and must never wait for it. `KeyedWorker` owns that skeleton: one daemon
thread, woken by `request` when the key changes; `latest` returns the result only while it belongs to
the key asked for last (a result for an older key is kept out of sight; a key asked for while one is
computed is the next one computed, any key between them is skipped). A subclass says how a key is made
(`key`) and computed (`compute`), which exceptions are reported on the page rather than ending the
thread (`ERRORS`: anything else propagates out of the thread, to `threading.excepthook`), and may hook
`changed` (under the lock, when a new key is asked for), `failed` and `finished`. Nothing here touches
the simulation.
"""

from __future__ import annotations

import threading
from collections.abc import Hashable
from typing import Generic, TypeVar

K = TypeVar("K", bound=Hashable)
A = TypeVar("A")
R = TypeVar("R")


class KeyedWorker(Generic[A, K, R]):
    """One daemon thread computing `compute(key, arg)` for the latest `request(arg)`."""

    #: The exceptions of `compute` that are reported in `error` while the thread goes on.
    ERRORS: tuple[type[Exception], ...] = (Exception,)

    def __init__(self, name: str) -> None:
        self._lock = threading.Lock()
        self.error: str | None = None  # why the last result could not be computed
        self._wanted: K | None = None
        self._arg: A | None = None
        self._result: tuple[K, R] | None = None
        self._wake = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def key(self, arg: A) -> K:
        """What names the result for ``arg`` (equal keys: the same result)."""
        raise NotImplementedError

    def compute(self, key: K, arg: A) -> R | None:
        """The result for ``key`` (on the worker thread); None: no result (abandoned), no error."""
        raise NotImplementedError

    def changed(self) -> None:
        """Called under the lock when `request` asks for a new key (e.g. to stop a child process)."""

    def failed(self, exc: Exception) -> None:
        """Under the lock: `compute` raised one of `ERRORS`. By default the page shows the exception's
        type and message and no result."""
        self.error, self._result = f"{type(exc).__name__}: {exc}", None

    def finished(self, key: K, result: R | None) -> None:
        """Under the lock: `compute` returned ``result`` for ``key``."""
        if result is not None:
            self.error, self._result = None, (key, result)

    def request(self, arg: A) -> None:
        """Ask for the result for ``arg``; the worker starts on it unless its key is already asked for."""
        key = self.key(arg)
        with self._lock:
            if key != self._wanted:
                self._wanted, self._arg = key, arg
                self._wake.set()
                self.changed()

    def latest(self) -> R | None:
        """The result for the last requested key, or None while it is being computed."""
        with self._lock:
            if self._result is not None and self._result[0] == self._wanted:
                return self._result[1]
            return None

    def _run(self) -> None:
        while True:
            self._wake.wait()
            self._wake.clear()
            with self._lock:
                key, arg = self._wanted, self._arg
            if key is None or arg is None:
                continue
            try:
                result = self.compute(key, arg)
            except self.ERRORS as exc:  # shown on the page (`error`), the worker goes on
                with self._lock:
                    self.failed(exc)
                continue
            with self._lock:
                self.finished(key, result)


__all__ = ["KeyedWorker"]
