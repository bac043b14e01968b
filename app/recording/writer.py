"""The batching file writer under the Rerun logger: coalescing, a writer thread, and write failures.

`BatchWriter` owns the recording's file sink and when data is written, not what: it coalesces the
chunks the simulation hands over (a few rows every ~10 ms from `stickslip live`, thousands at a time
from `stickslip run`) into batches of `FLUSH_ROWS` rows or `FLUSH_S` wall seconds, whichever comes
first, and passes each batch to a ``draw`` callback that sends the columns (the logger's drawing).
With a thread, the Rerun calls run beside the simulation, fed by a bounded queue. Rerun keeps a few
hundred bytes per chunk in memory until the footer is written, so the batch count is what bounds the
memory of a long live session. Write failures (disk full, a file system gone read-only, a writer
that stopped) become `RecordingWriteError`, one line naming the file and the reason, kept until the
caller looks (`error`, `add`, `close`); the part already written stays readable.

Rerun's own calls that wait for its file writer (opening the file, the last flush, closing it) never
block for good: once the file writer has died (a write that failed), rerun-sdk 0.41's waits are
never answered (`save` hung in 4 of 6 tries on a disk with 4 KB free, and the process then hung at
exit too). They run on a helper thread and are waited for at most FLUSH_TIMEOUT_S, or FLUSH_POLL_S
when the disk is full; a writer given up on is left open and never dropped (`abandon`), since
dropping the stream waits on the dead writer as well.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rerun as rr  # after app/recording/__init__.py, which quiets its log

from stickslip.app.recording.batch import Batch
from stickslip.app.recording.errors import RecordingWriteError
from stickslip.app.recording.sink import abandon, flush_writer, free_bytes, wait_for_writer, write_failure
from stickslip.model.systems.layout import CH

#: Coalescing: write a batch once it holds this many scalar rows (82 time units at the
#: default sample rate) or once its first row has waited this many wall seconds.
FLUSH_ROWS = 4096
FLUSH_S = 2.0
#: ... or, from `stickslip run`, once this many rows (~5 time units) wait and the writer thread is
#: idle (`BatchWriter.eager_rows`): drawing a batch costs ~8 ms plus ~5 µs a row, measured.
EAGER_ROWS = 1000
#: With less free space than this, each batch waits for Rerun's writer (a full disk is then seen at
#: once); with more, the writer runs on beside the next batch (waiting cost ~0.5x in `run` time).
FLUSH_CHECK_BYTES = 2e9
#: Free space kept for the end-of-run record and the footer; below it the run stops cleanly.
RESERVE_BYTES = 512 * 1024
#: What opening a recording writes at once (the brake's meshes, the blueprint, the properties:
#: ~0.5 MB measured); with less free than this and RESERVE_BYTES the file is not opened.
STATIC_BYTES = 600_000
#: The margin on the measured bytes per row with which a batch is cut to fit `max_bytes` (the mesh
#: frames and spectra make a batch's bytes per row vary round the mean).
MAX_MARGIN = 1.3
#: Batches the writer thread may be behind before the simulation waits (memory stays bounded).
QUEUE_BATCHES = 4


def _no_space(free: float, need: float) -> str:
    return f"no space left on the device ({free / 1e6:.1f} MB free, about {need / 1e6:.1f} MB needed)"


class BatchWriter:
    """Coalesce chunks into batches and write each through ``draw`` into the recording at ``path``.

    ``estimate(batch)`` is an upper estimate of a batch's bytes on disk, used until the batches
    written so far give a measured size per row (for the free-space check before each batch).
    """

    def __init__(
        self,
        path: Path,
        draw: Callable[[Batch], None],
        estimate: Callable[[Batch], float],
        *,
        threaded: bool = True,
        flush_rows: int = FLUSH_ROWS,
        flush_s: float = FLUSH_S,
        confirm: bool = False,
        max_bytes: float | None = None,
        eager_rows: int | None = None,
    ) -> None:
        if flush_rows < 1 or not flush_s > 0:
            raise ValueError("flush_rows must be >= 1 and flush_s > 0")
        self.path = path
        self.draw = draw
        self.estimate = estimate
        self.threaded = threaded
        self.flush_rows = int(flush_rows)
        self.flush_s = float(flush_s)
        self.confirm = confirm  # wait for each batch to reach the file (a size cap reads the file's size)
        #: the data batches keep the file under this size: the batch that would pass it is cut to
        #: the rows that fit, and the writer is then `full` (later batches are dropped)
        self.max_bytes = max_bytes
        self.full = False
        #: with a worker: hand the pending rows over once this many have gathered and the worker is
        #: idle (`stickslip run`: the drawing keeps up with the kernel, and little is left to draw
        #: when it ends); None: only by flush_rows and flush_s (live: few large batches)
        self.eager_rows = eager_rows
        self._drawing = False  # the worker is drawing a batch
        self.rec: rr.RecordingStream | None = None
        self.batches = 0  # batches written (each is one Rerun chunk per entity)
        self.t_written = 0.0  # time of the last row written
        self._queue: queue.Queue[Batch | None] = queue.Queue(maxsize=QUEUE_BATCHES)
        self._worker: threading.Thread | None = None
        self._error: BaseException | None = None
        self._failed = False  # the file writer itself failed: never wait on it again
        self._lock = threading.Lock()  # guards the pending rows (simulation thread vs worker)
        self._pending: list[Any] = []
        self._pending_rows = 0
        self._pending_since = 0.0
        self._bytes_per_row = 0.0
        self._rows_total = 0
        self._size0: int | None = None
        self._drop = False  # close(drop_pending=True): the worker discards what is still queued
        self._open_later: Callable[[], None] | None = None  # open(later=True): the worker's first job

    @property
    def error(self) -> BaseException | None:
        """The write failure that stopped the recording (None while all is well)."""
        return self._error

    def open(
        self, rec: rr.RecordingStream, blueprint: Callable[[], Any], footer: bool, later: bool = False
    ) -> None:
        """Send ``rec`` to the file (with its default blueprint, made by ``blueprint()``);
        RecordingWriteError if it cannot (also when the disk has no room for the static data:
        Rerun's writer would die on it). With ``later`` only the room is checked here: the
        blueprint and Rerun's open (~15 ms) are the writer thread's first job (`start_thread`),
        and a failure there stops the run at its next chunk, as a write failure does."""
        need = STATIC_BYTES + RESERVE_BYTES
        free = free_bytes(self.path)
        if free is not None and free < need:
            self._failed = True
            reason = (
                f"no space left on the device ({free / 1e6:.1f} MB free, about {need / 1e6:.1f} MB needed)"
            )
            raise RecordingWriteError(f"recording {self.path}: {reason}", reason)
        self.rec = rec

        def save() -> None:
            self._wait(lambda: rec.save(self.path, default_blueprint=blueprint(), write_footer=footer))

        if later and self.threaded:
            self._open_later = save
            return
        try:
            save()
        except RuntimeError:
            self._writer_failed()
            reason = self.reason()
            raise RecordingWriteError(f"recording {self.path}: {reason}", reason) from None

    def _wait(self, call: Callable[[], object]) -> None:
        """`wait_for_writer` on this recording's file."""
        wait_for_writer(self.path, call)

    def write_now(self, batch: Batch, before: Callable[[], None] | None = None) -> None:
        """Write one batch at once, on this thread (``before`` it, the static data); raise the
        failure if there is one."""
        self._write_batch(batch, before)
        if self._error is not None:
            raise self._error

    def start_thread(self, static: Callable[[], None], first: Batch) -> None:
        """Send the data sent once (``static``) and the ``first`` batch, then write batches as they
        come: on a worker thread when ``threaded`` (the simulation starts meanwhile: its failures are
        raised by the next `add` or by `close`), else here, at once."""
        if not self.threaded:
            self.write_now(first, static)
            return
        before = static
        if self._open_later is not None:
            save, self._open_later = self._open_later, None

            def before() -> None:  # Rerun's open, then the static data (a failure: _write_batch's)
                save()
                static()

        self._worker = threading.Thread(
            target=self._drain, args=(before, first), name="rerun-logger", daemon=True
        )
        self._worker.start()

    def add(self, chunk: Any) -> None:
        """Take a chunk (``rows``, and ``w_field`` for the FD model); write once enough has gathered.

        Raises `RecordingWriteError` (the run should stop) once writing has failed.
        """
        if self._error is not None:
            raise self._error
        if self.rec is None or len(chunk.rows) == 0:
            return
        with self._lock:
            if not self._pending:
                self._pending_since = time.monotonic()
            self._pending.append(chunk)
            self._pending_rows += len(chunk.rows)
            due = (
                self._pending_rows >= self.flush_rows
                or time.monotonic() - self._pending_since >= self.flush_s
                or self._worker_idle()
            )
            batch = self._take_pending() if due else None
        if batch is None:
            return
        if self._worker is not None:
            # put() blocks while the worker is QUEUE_BATCHES behind (memory stays bounded), outside
            # the lock: the worker takes it after each batch (under it, a full queue deadlocked the
            # run: the worker waited for the lock, this thread for room). Only this thread adds
            # rows, so none newer than ``batch`` is pending until it is queued: time order holds
            self._queue.put(batch)
            return
        self.write_now(batch)

    def _worker_idle(self) -> bool:
        """An eager hand-over is due: `eager_rows` pending and the worker waiting for work."""
        return self._worker is not None and not self._drawing and self._eager_due()

    def _eager_due(self) -> bool:
        """`eager_rows` pending and nothing queued before them (call with the lock held)."""
        return self.eager_rows is not None and self._pending_rows >= self.eager_rows and self._queue.empty()

    def _take_pending(self) -> Batch | None:
        """The pending rows as one batch (call with the lock held)."""
        parts, self._pending, self._pending_rows = self._pending, [], 0
        return Batch.join(parts)

    def _drain(self, static: Callable[[], None], first: Batch) -> None:
        """The worker: the static data and the first batch, then batches as they come; rows that
        waited too long are flushed (a paused session)."""
        self._draw_on(first, static)
        while True:
            try:
                batch = self._queue.get(timeout=self.flush_s / 2)
            except queue.Empty:
                with self._lock:  # rows that waited too long, if no earlier batch is still queued
                    stale = time.monotonic() - self._pending_since >= self.flush_s
                    batch = self._take_pending() if stale and self._queue.empty() else None
                if batch is None:
                    continue
            if batch is None:
                return
            self._draw_on(batch)

    def _draw_on(self, batch: Batch | None, before: Callable[[], None] | None = None) -> None:
        """The worker draws ``batch``, then (`eager_rows`) the rows that gathered meanwhile, at once."""
        while batch is not None and not (self._drop or self.full):
            self._drawing = True
            self._write_batch(batch, before)
            before = None
            with self._lock:  # nothing is queued before them: the batches stay in time order
                batch = self._take_pending() if self._eager_due() else None
        self._drawing = False

    def _write_batch(self, batch: Batch, before: Callable[[], None] | None = None) -> None:
        """Write one batch (``before`` it, the static data) and wait for the file writer where the
        disk may fill; on failure keep the error and stop writing."""
        if self._error is not None or self.rec is None:
            return
        try:
            if before is not None:
                before()
            need = self._batch_bytes(batch) * 1.2 + RESERVE_BYTES
            free = free_bytes(self.path)
            if free is not None and free < need:
                raise self._failure(_no_space(free, need))
            if before is None and self.max_bytes is not None:
                fits = self._within_max(batch)
                if fits is None:
                    return
                batch = fits
            self.draw(batch)
            if self.confirm or free is None or free < FLUSH_CHECK_BYTES:  # a disk that may fill: confirm each
                self._flush()
        except RecordingWriteError as exc:
            self._error = exc
            return
        except RuntimeError:  # the file writer failed (the Rust side says only that it stopped)
            self._writer_failed()
            reason = self.reason()
            self._error = RecordingWriteError(
                f"recording {self.path}: {reason}; stopped at t = {self.t_written:.6g}",
                reason,
                self.t_written,
            )
            return
        except BaseException as exc:  # re-raised by add() and close()
            self._error = exc
            return
        self.batches += 1
        self.t_written = float(batch.rows[-1, CH["t"]])
        try:  # bytes per row of the data batches (the first holds the static data too), for the space check
            size = self.path.stat().st_size
        except OSError:
            return
        if self._size0 is None:
            self._size0 = size
        else:
            self._rows_total += len(batch.rows)
            self._bytes_per_row = (size - self._size0) / self._rows_total

    def _failure(self, reason: str) -> RecordingWriteError:
        """The write failure, in one line: the file, ``reason`` and where its rows end."""
        return RecordingWriteError(
            f"recording {self.path}: {reason}; stopped at t = {self.t_written:.6g}", reason, self.t_written
        )

    def _writer_failed(self) -> None:
        """Rerun's file writer failed: never wait on it again, and never drop the stream
        (`abandon`: disconnecting or dropping it, or Rerun's flush at exit, would wait for good)."""
        self._failed = True
        abandon(self.rec)

    def _flush(self) -> None:
        """Wait until Rerun's file writer has written everything (`sink.flush_writer`)."""
        flush_writer(self.rec, self.path)

    def _within_max(self, batch: Batch) -> Batch | None:
        """``batch``, or its first rows that keep the file under `max_bytes` (then `full`; None
        when none fit). The bytes per row are the measured mean with a MAX_MARGIN margin: a batch
        the simulation handed over after a stall (under load) can be several times the recent ones,
        which the live budget's projection cannot see coming."""
        try:
            size = self.path.stat().st_size
        except OSError:
            return batch
        room = float(self.max_bytes) - size  # type: ignore[arg-type]
        per_row = self._batch_bytes(batch) * MAX_MARGIN / len(batch.rows)
        n = len(batch.rows) if per_row * len(batch.rows) <= room else int(max(room, 0.0) // per_row)
        if n < len(batch.rows):
            self.full = True
        if n == 0:
            return None
        return batch.head(n)

    def _batch_bytes(self, batch: Batch) -> float:
        """Bytes a batch will take on disk: measured on the batches so far, else the upper estimate."""
        if self._bytes_per_row > 0:
            return self._bytes_per_row * len(batch.rows)
        return self.estimate(batch)

    def reason(self) -> str:
        """Why writing to the file fails, as far as the file system tells (`sink.write_failure`)."""
        return write_failure(self.path)

    def close(self, result: dict[str, object], drop_pending: bool = False) -> None:
        """Write what is pending, then ``result`` as the end-of-run record, and close the file.

        ``result`` holds status, message and t_end (and more); after a write failure the status
        becomes cut-off (when there is room to say so) and `RecordingWriteError` is raised. With
        ``drop_pending`` (a size cap) the rows not yet handed to Rerun are dropped instead, and
        t_end is where the file's rows end.
        """
        if self.rec is None:
            return
        if self._worker is not None:
            self._drop = drop_pending
            self._queue.put(None)
            self._worker.join()
            self._worker = None
        with self._lock:
            batch = self._take_pending()
        if batch is not None and not drop_pending:
            self._write_batch(batch)
        if drop_pending:
            result = {**result, "t_end": self.t_written}
        error = self._error
        if isinstance(error, RecordingWriteError):
            result = {**result, "status": "cut-off", "message": str(error), "t_end": self.t_written}
        rec = self.rec
        if not self._failed:
            try:
                rec.send_property("result", rr.AnyValues(**result, complete=error is None))  # type: ignore[arg-type]
                self._flush()
                self._wait(rec.disconnect)
            except RuntimeError:
                self._writer_failed()
                if error is None:
                    reason = self.reason()
                    error = RecordingWriteError(f"recording {self.path}: {reason}", reason, self.t_written)
        self.rec = None
        if error is not None:
            raise error


__all__ = [
    "EAGER_ROWS",
    "FLUSH_ROWS",
    "FLUSH_S",
    "STATIC_BYTES",
    "Batch",
    "BatchWriter",
    "RecordingWriteError",
    "free_bytes",
]
