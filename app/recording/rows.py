"""A recording's scalars as trace rows, streamed from the file and kept on disk, read by time window.

`stream_rows` reads the scalar entities of `ENTITIES` chunk by chunk (`rrd`'s reader: the footer's
manifest where there is one, a cut-off file as far as it is consistent) and yields them as blocks of
trace rows (the `CHANNELS` layout) in time order, holding at most about one batch per entity.
`RowFile` keeps such rows in an unlinked temporary file with a sparse in-memory time index (one
time per `INDEX_EVERY` rows), so a recording of any size is replayed in bounded memory and any
window (`window`, `at`) is two small reads: what `stickslip replay` plays from.
"""

from __future__ import annotations

import bisect
import os
import tempfile
import threading
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from stickslip.app.recording import rrd
from stickslip.model.systems.layout import CH, N_CH

#: The series every recording has (x1), whose time stamps are the rows'.
REFERENCE = "pads/upper/x"
#: One time of the sparse index per this many rows (8 KB of the time file per lookup).
INDEX_EVERY = 1024
_F8 = 8


def stream_rows(
    path: str | Path, entities: Sequence[tuple[str, str]], rec: rrd.Recording | None = None
) -> Iterator[np.ndarray]:
    """Blocks of trace rows (N_CH columns, t in the paper's time units) of ``entities``
    ((entity path, trace channel) pairs), in time order. ``rec`` receives the properties as
    they are read (params, run, result) and the torn flag; RecordingError if unreadable."""
    path = Path(path)
    rec = rec if rec is not None else rrd.Recording(path)
    rrd.check_input(path)
    try:
        framing = rrd.scan(path)
    except OSError as exc:
        raise rrd.RecordingError(f"{path}: cannot be read ({exc.strerror})") from None
    rec.torn = framing.torn
    if framing.consistent < rrd.STREAM_HEADER:
        return
    names = [e for e, _ in entities]
    wanted = [f"/{e}" for e in names] + ["/__properties/**"]
    parts: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    with rrd._consistent_file(path, framing) as source:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                reader = rrd.RrdReader(source)
                rec.n_blueprints = len(reader.blueprints())
                stream = rrd._chunks(reader, framing).filter(content=wanted)
            for ch in stream:
                rrd._take(rec, parts, ch, False)
                block = _aligned(rec, parts, names, entities, final=False)
                if block is not None:
                    yield block
        except rrd.RecordingError:
            raise
        except Exception as exc:  # the reader's errors are not typed: one line
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            if not framing.ended and "No recording store" in msg:
                return
            raise rrd.RecordingError(f"{path}: not a readable Rerun recording ({msg})") from None
    block = _aligned(rec, parts, names, entities, final=True)
    if block is not None:
        yield block


def _aligned(
    rec: rrd.Recording,
    parts: dict[str, list[tuple[np.ndarray, np.ndarray]]],
    names: list[str],
    entities: Sequence[tuple[str, str]],
    final: bool,
) -> np.ndarray | None:
    """The rows every entity has reached (all of them at the end), taken out of ``parts``.

    One batch writes the entities one after the other, so rows are complete once the last
    entity's chunk of a batch has come; a series that a kill cut short ends the rows there."""
    ref = REFERENCE if REFERENCE in names else names[0]
    if ref not in parts or not parts[ref]:
        return None
    if len(parts[ref]) > 2:  # a whole batch has come: an entity not seen by now is not in the file
        names[:] = [e for e in names if e in parts]
    present = [e for e in names if parts.get(e)]
    if not final and (len(present) < len(names) or "second_per_unit" not in rec.properties.get("run", {})):
        return None  # the run property (the timeline's unit) can come after the first batch
    ends = [parts[e][-1][0][-1] for e in present]
    end = min(ends)
    t_ref = np.concatenate([a for a, _ in parts[ref]])
    n = int(np.searchsorted(t_ref, end, side="right"))
    if n == 0:
        return None
    per_unit = rrd._second_per_unit(rec)
    rows = np.zeros((n, N_CH))
    rows[:, CH["t"]] = t_ref[:n] / per_unit
    for entity, channel in entities:
        if not parts.get(entity):
            continue
        t = np.concatenate([a for a, _ in parts[entity]])
        v = np.concatenate([b for _, b in parts[entity]])
        k = int(np.searchsorted(t, end, side="right"))
        if k == n and np.array_equal(t[:k], t_ref[:n]):
            rows[:, CH[channel]] = v[:k]
        else:  # another time grid (not written by this logger): interpolated, as recorded_rows does
            rows[:, CH[channel]] = np.interp(t_ref[:n], t, v)
        parts[entity] = [(t[k:], v[k:])] if k < len(t) else []
    return rows


class RowFile:
    """Trace rows in an unlinked temporary file, appended in time order by one thread and read
    by window from any; only a sparse time index (one time per INDEX_EVERY rows) is in memory."""

    def __init__(self, directory: str | Path | None = None) -> None:
        self._rows = tempfile.TemporaryFile(prefix="stickslip-replay-", dir=directory)
        self._times = tempfile.TemporaryFile(prefix="stickslip-replay-t-", dir=directory)
        self._index: list[float] = []
        self._lock = threading.Lock()
        self.n = 0
        self.t_first = 0.0
        self.t_last = 0.0

    def close(self) -> None:
        self._rows.close()
        self._times.close()

    def append(self, rows: np.ndarray) -> None:
        """Add rows (later than every row so far); ENOSPC and friends raise OSError."""
        if len(rows) == 0:
            return
        rows = np.ascontiguousarray(rows, dtype=np.float64)
        t = np.ascontiguousarray(rows[:, CH["t"]])
        n0 = self.n
        os.pwrite(self._rows.fileno(), rows.tobytes(), n0 * N_CH * _F8)
        os.pwrite(self._times.fileno(), t.tobytes(), n0 * _F8)
        first = -(-n0 // INDEX_EVERY) * INDEX_EVERY  # the first multiple of INDEX_EVERY >= n0
        with self._lock:
            self._index.extend(t[first - n0 :: INDEX_EVERY].tolist())
            if n0 == 0:
                self.t_first = float(t[0])
            self.t_last = float(t[-1])
            self.n = n0 + len(rows)

    def rows(self, i0: int, i1: int) -> np.ndarray:
        """Rows i0 to i1 - 1 (clipped to those written)."""
        i0, i1 = max(0, i0), min(i1, self.n)
        if i1 <= i0:
            return np.empty((0, N_CH))
        raw = os.pread(self._rows.fileno(), (i1 - i0) * N_CH * _F8, i0 * N_CH * _F8)
        return np.frombuffer(raw, dtype=np.float64).reshape(-1, N_CH).copy()

    def index(self, t: float) -> int:
        """The last row at or before ``t`` (0 before the first)."""
        with self._lock:
            n, b = self.n, bisect.bisect_right(self._index, t) - 1
        if n == 0 or b < 0:
            return 0
        i0 = b * INDEX_EVERY
        i1 = min(i0 + INDEX_EVERY, n)
        raw = os.pread(self._times.fileno(), (i1 - i0) * _F8, i0 * _F8)
        k = int(np.searchsorted(np.frombuffer(raw, dtype=np.float64), t, side="right")) - 1
        return i0 + max(k, 0)

    def at(self, t: float) -> np.ndarray:
        """The row to draw at ``t``."""
        return self.rows(self.index(t), self.index(t) + 1)[0]

    def window(self, t: float, duration: float) -> np.ndarray:
        """The rows of the ``duration`` time units up to ``t`` (t itself included)."""
        k = self.index(t)
        first = self.index(t - duration)
        rows = self.rows(first, k + 1)
        return rows[rows[:, CH["t"]] > rows[-1, CH["t"]] - duration] if len(rows) else rows


__all__ = ["INDEX_EVERY", "RowFile", "stream_rows"]
