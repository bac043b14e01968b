"""Rerun's file sink, bounded: the calls that wait for its file writer never wait for good.

Once Rerun's file writer has died on a failed write (a full disk, a file system gone read-only),
rerun-sdk 0.41 never answers anything that waits on it: `save` hung in 4 of 6 tries on a disk with
4 KB free, and a process whose writer died hung at exit. `wait_for_writer` runs such a call on a
helper thread and gives up after FLUSH_TIMEOUT_S, or at the first SINK_POLL_S once the disk is
full; a stream given up on is never dropped (`abandon`). `save_whole`/`close_whole` are that for a
recording written in one go (a sweep's, a continuation's); `writer.BatchWriter` uses the same wait.
"""

from __future__ import annotations

import ctypes
import errno
import os
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rerun as rr

from stickslip.app.paths import os_reason

#: A write failure with less than this free is reported as a full disk.
FULL_BYTES = 1 << 20
#: How long a flush (or opening or closing the file) may wait for the file writer before the
#: recording counts as failed (polled every FLUSH_POLL_S; a full disk fails at the first poll).
FLUSH_TIMEOUT_S = 60.0
#: The poll of Rerun's calls run on a helper thread (opening and closing the file).
SINK_POLL_S = 0.25
#: A flush's poll of Rerun's writer while there is space (FLUSH_TIMEOUT_S in all).
FLUSH_POLL_S = 2.0


#: Recording streams whose file writer died: kept referenced for good (see `abandon`).
_ABANDONED: list[Any] = []


def abandon(rec: Any) -> None:
    """Never drop ``rec``: dropping a Rerun stream (also when the interpreter exits) flushes it,
    and a flush into a dead file writer waits for good. Its reference count is raised once so that
    not even the interpreter's shutdown frees it, and Rerun's exit hook is removed (every recording
    this app makes is flushed and closed explicitly, by `BatchWriter.close`)."""
    if rec is not None and not any(r is rec for r in _ABANDONED):
        _ABANDONED.append(rec)
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(rec))
    rr.unregister_shutdown()


def wait_for_writer(path: Path, call: Callable[[], object]) -> None:
    """Run ``call``, a Rerun call that waits for the file writer of ``path``, on a helper thread: at
    most FLUSH_TIMEOUT_S, or SINK_POLL_S once the disk is full (RuntimeError "timed out" then)."""
    failure: list[BaseException] = []

    def run() -> None:
        try:
            call()
        except BaseException as exc:  # handed to the caller's thread
            failure.append(exc)

    helper = threading.Thread(target=run, name="rerun-file-wait", daemon=True)
    helper.start()
    waited = 0.0
    while True:
        helper.join(SINK_POLL_S)
        if not helper.is_alive():
            break
        waited += SINK_POLL_S
        if disk_full(path) or waited >= FLUSH_TIMEOUT_S:
            raise RuntimeError(f"the file writer did not answer in {waited:.3g} s (timed out)")
    if failure:
        raise failure[0]


def save_whole(rec: Any, path: Path, **save: Any) -> None:
    """``rec.save(path, **save)`` for a recording written in one go (a sweep's, a continuation's),
    bounded as `wait_for_writer`: an OSError naming the reason where the disk is full or the writer
    died, never a wait for good."""
    _bounded(rec, path, lambda: rec.save(path, **save))


def close_whole(rec: Any, path: Path) -> None:
    """Flush and close such a recording, bounded the same way (its data is on disk after this)."""
    _bounded(rec, path, rec.flush)
    _bounded(rec, path, rec.disconnect)


def _bounded(rec: Any, path: Path, call: Callable[[], object]) -> None:
    try:
        wait_for_writer(path, call)
    except RuntimeError as exc:
        abandon(rec)  # dropping it, or Rerun's flush at exit, would wait on the dead writer
        full = disk_full(path) or "No space" in str(exc)
        reason = "no space left on the device" if full else f"Rerun's file writer failed ({exc})"
        raise OSError(errno.ENOSPC if full else errno.EIO, reason, str(path)) from None


def flush_writer(rec: Any, path: Path) -> None:
    """Wait until Rerun's file writer of ``path`` has written everything; RuntimeError if it failed.

    A slow disk may take long: the wait goes on (up to FLUSH_TIMEOUT_S) while there is space;
    a writer that stopped, or a wait with the disk full, fails at once.
    """
    waited = 0.0
    while True:
        try:
            rec.flush(timeout_sec=FLUSH_POLL_S)
            return
        except RuntimeError as exc:
            waited += FLUSH_POLL_S
            if "timed out" not in str(exc) or disk_full(path) or waited >= FLUSH_TIMEOUT_S:
                raise


def write_failure(path: Path) -> str:
    """Why writing to ``path`` fails, as far as the file system tells."""
    if disk_full(path):
        return "no space left on the device"
    try:
        with open(path, "ab"):
            pass
    except OSError as exc:
        return os_reason(exc)
    return "the file writer stopped (Rerun logged why on the terminal's stderr)"


def free_bytes(path: Path) -> int | None:
    """Bytes free for unprivileged writers on the file system holding ``path`` (None if unknown)."""
    try:
        st = os.statvfs(path.parent if not path.exists() else path)
    except OSError:
        return None
    return st.f_bavail * st.f_frsize


def disk_full(path: Path) -> bool:
    """True where the file system holding ``path`` has less than FULL_BYTES free (False if unknown)."""
    free = free_bytes(path)
    return free is not None and free < FULL_BYTES


__all__ = [
    "FLUSH_POLL_S",
    "FLUSH_TIMEOUT_S",
    "FULL_BYTES",
    "SINK_POLL_S",
    "abandon",
    "close_whole",
    "disk_full",
    "flush_writer",
    "free_bytes",
    "save_whole",
    "wait_for_writer",
    "write_failure",
]
