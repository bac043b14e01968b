"""The live page's background worker (app/live/panels/worker.py): the key asked for last wins, keys asked
for meanwhile are skipped, a reported error names the exception and the worker goes on, and an
exception it does not report ends the thread loudly (threading.excepthook), never silently."""

from __future__ import annotations

import threading
import time

import pytest

from stickslip.app.live.panels.worker import KeyedWorker


class Doubler(KeyedWorker[int, int, int]):
    """2 x arg; arg 0 raises ValueError (reported), arg -1 raises TypeError (not reported); the
    first computation waits for `release`."""

    ERRORS = (ValueError,)

    def __init__(self) -> None:
        self.started, self.release = threading.Event(), threading.Event()
        self.computed: list[int] = []
        super().__init__("doubler")

    def key(self, arg: int) -> int:
        return arg

    def compute(self, key: int, arg: int) -> int:
        self.started.set()
        self.release.wait(10)
        self.computed.append(key)
        if arg == 0:
            raise ValueError("zero")
        if arg == -1:
            raise TypeError("minus one")
        return 2 * arg


def until(check, timeout: float = 10.0) -> None:
    deadline = time.time() + timeout
    while not check():
        if time.time() > deadline:
            raise AssertionError("timed out")
        time.sleep(0.01)


def test_the_key_asked_for_last_wins_and_the_ones_between_are_skipped() -> None:
    w = Doubler()
    w.request(1)
    assert w.started.wait(10)
    w.request(2)
    w.request(3)
    w.request(3)  # the same key again: nothing new to do
    assert w.latest() is None  # 1's result would be stale
    w.release.set()
    until(lambda: w.latest() is not None)
    assert w.latest() == 6 and w.computed == [1, 3] and w.error is None


def test_a_reported_error_names_the_exception_and_the_worker_goes_on() -> None:
    w = Doubler()
    w.release.set()
    w.request(0)
    until(lambda: w.error is not None)
    assert w.error == "ValueError: zero" and w.latest() is None
    w.request(4)
    until(lambda: w.latest() is not None)
    assert w.latest() == 8 and w.error is None


def test_an_unreported_error_ends_the_thread_through_the_excepthook(monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[threading.ExceptHookArgs] = []
    monkeypatch.setattr(threading, "excepthook", seen.append)
    w = Doubler()
    w.release.set()
    w.request(-1)
    until(lambda: bool(seen))
    assert seen[0].exc_type is TypeError and seen[0].thread is not None and seen[0].thread.name == "doubler"
    w._thread.join(10)
    assert not w._thread.is_alive() and w.error is None and w.latest() is None
