"""Reading recordings back with Rerun's own reader (no viewer, no display).

The file is streamed chunk by chunk (`RrdReader.stream`), keeping only the
entities asked for, so a recording of gigabytes is read in bounded memory.

Cut-off files (SIGKILL, power loss, a full disk) are read as far as they are
consistent: the RRD framing (a 12-byte stream header, then messages of
`kind: u64, length: u64, payload`) is scanned first; a torn last message is
skipped (Rerun's reader refuses the whole file otherwise: the consistent part
is then read from a temporary copy); scalar series are trimmed to their common
end (one batch writes the entities one after the other, and a kill can land
between them). `complete` says whether the run's end-of-run record is there.
"""

from __future__ import annotations

import os
import struct
import tempfile
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import pyarrow as pa
from rerun.chunk import RrdReader

from stickslip.app.paths import input_problem

#: The recording's timeline: physical time as a duration (seconds), t / √η0 (its factor, seconds per
#: unit of the paper's dimensionless t, is the `run` property `second_per_unit`). The dimensionless t
#: itself is the scalar `CLOCK`, logged on every row: the reader gives every series in it, exactly.
TIMELINE = "time"
CLOCK = "clock/t"
OLD_TIMELINE = "t"  # before issue 21: the dimensionless t stored as if it were seconds

STREAM_HEADER = 12  # b"RRF2", 4 bytes of version, 4 bytes of options
MESSAGE_HEADER = struct.Struct("<QQ")  # kind, payload length
KIND_END = 0  # end of stream: the footer follows
KINDS = range(0, 16)  # message kinds this format uses are small numbers; anything else is not a message


class RecordingError(Exception):
    """The file cannot be read as a stickslip recording (one-line reason)."""


@dataclass(frozen=True)
class Framing:
    """Where the consistent part of an .rrd file ends."""

    size: int  # bytes in the file
    consistent: int  # bytes up to the end of the last whole message (or the whole file with a footer)
    messages: int
    ended: bool  # the end-of-stream marker is there (the writer closed the file)

    @property
    def torn(self) -> bool:
        """A message was cut off part-way (its bytes past `consistent` are ignored)."""
        return not self.ended and self.consistent < self.size


def scan(path: str | Path) -> Framing:
    """Walk the message headers of an .rrd file (reads 16 bytes per message)."""
    path = Path(path)
    size = path.stat().st_size
    with open(path, "rb") as f:
        head = f.read(STREAM_HEADER)
        if len(head) < STREAM_HEADER and b"RRF2".startswith(head[:4]):
            return Framing(size=size, consistent=0, messages=0, ended=False)  # killed before the header
        if not head.startswith(b"RRF"):
            raise RecordingError(f"{path}: not a Rerun recording (no RRD stream header)")
        off, n, ended = STREAM_HEADER, 0, False
        while off + MESSAGE_HEADER.size <= size:
            f.seek(off)
            kind, length = MESSAGE_HEADER.unpack(f.read(MESSAGE_HEADER.size))
            end = off + MESSAGE_HEADER.size + length
            if kind not in KINDS or end > size:
                break
            off, n = end, n + 1
            if kind == KIND_END:
                ended = True
                break
    return Framing(size=size, consistent=size if ended else off, messages=n, ended=ended)


@dataclass
class Recording:
    """What a recording holds, as numpy arrays keyed by entity path (no leading slash)."""

    path: Path
    scalars: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    properties: dict[str, dict[str, object]] = field(default_factory=dict)
    meshes: dict[str, list[tuple[float, np.ndarray]]] = field(default_factory=dict)
    static: dict[str, pa.RecordBatch] = field(default_factory=dict)
    n_blueprints: int = 0
    torn: bool = False  # the last message was cut off part-way and skipped
    trimmed: int = 0  # scalar samples dropped to bring the series to a common end

    @property
    def result(self) -> dict[str, object]:
        return self.properties.get("result", {})

    @property
    def complete(self) -> bool:
        """The run reached its end and the file was closed cleanly (the end-of-run record says so)."""
        return bool(self.result.get("complete", False))

    @property
    def status(self) -> str:
        """ok | blowup | interrupted (as the run reported it) or cut-off (no end-of-run record)."""
        if not self.result:
            return "cut-off"
        return str(self.result.get("status", "cut-off")) if self.complete else "cut-off"

    def series(self, entity: str) -> tuple[np.ndarray, np.ndarray]:
        try:
            return self.scalars[entity]
        except KeyError:
            raise RecordingError(f"{self.path}: no scalar entity '{entity}' in the recording") from None


def _seconds(col: pa.Array) -> np.ndarray:
    ns = col.cast(pa.int64()).to_numpy(zero_copy_only=False)
    return ns.astype(np.float64) * 1e-9


def _first(value: object) -> object:
    while isinstance(value, list) and len(value) == 1:
        value = value[0]
    return value


@contextmanager
def _consistent_file(path: Path, framing: Framing) -> Iterator[Path]:
    """``path`` itself, or a temporary copy of its consistent part when its last message is torn."""
    if not framing.torn:
        yield path
        return
    fd, tmp = tempfile.mkstemp(suffix=".rrd", prefix="stickslip-check-")
    try:
        with open(path, "rb") as src, os.fdopen(fd, "wb") as dst:
            _copy_prefix(src, dst, framing.consistent)
        yield Path(tmp)
    except OSError as exc:
        raise RecordingError(f"{path}: cut off mid-message, and no room for a trimmed copy ({exc})") from None
    finally:
        Path(tmp).unlink(missing_ok=True)


def _chunks(reader: RrdReader, framing: Framing) -> Any:
    """The file's chunks: through its footer's manifest when it has one (only the chunks a filter
    keeps are loaded), else by reading the file from the start."""
    if framing.ended:
        try:
            return reader.store().stream()
        except (ValueError, RuntimeError):  # a footer Rerun cannot use: read it from the start
            pass
    return reader.stream()


def _copy_prefix(src: BinaryIO, dst: BinaryIO, n: int) -> None:
    """Copy the first n bytes (in the kernel where it can, else in 8 MB blocks)."""
    left = n
    try:
        while left > 0:
            done = os.copy_file_range(src.fileno(), dst.fileno(), left)
            if done == 0:
                return
            left -= done
        return
    except OSError:  # across file systems on older kernels (EXDEV), or not supported
        src.seek(n - left)
        dst.seek(n - left)
    while left > 0:
        block = src.read(min(left, 8 << 20))
        if not block:
            return
        dst.write(block)
        left -= len(block)


def check_input(path: Path) -> None:
    """RecordingError unless ``path`` is a regular file: a FIFO or a device is never opened (it could
    block or never end), a name too long is one line, a folder is named as such."""
    problem = input_problem(path)
    if problem == "is a directory":
        raise RecordingError(f"{path}: is a directory, not a recording (give a .rrd file)")
    if problem is not None:
        raise RecordingError(f"{path}: {problem}")


def read(
    path: str | Path, content: str = "/**", meshes: bool = False, entities: Sequence[str] | None = None
) -> Recording:
    """Read scalars (and optionally mesh vertex positions) and the properties, chunk by chunk.

    ``entities`` (paths without the leading slash) limits what is kept to those
    scalar series and the properties: what `stickslip check` needs of a file of
    any size.
    """
    path = Path(path)
    check_input(path)
    try:
        framing = scan(path)
    except OSError as exc:
        raise RecordingError(f"{path}: cannot be read ({exc.strerror})") from None
    rec = Recording(path, torn=framing.torn)
    if framing.consistent < STREAM_HEADER:
        return rec  # an empty file (or a torn header): cut off before anything was recorded
    wanted: list[str] | None = None if content == "/**" else [content]  # "/**" misses /__properties
    if entities is not None:
        wanted = [f"/{e.lstrip('/')}" for e in (*entities, CLOCK)]
    if wanted is not None:
        wanted.append("/__properties/**")
    parts: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    with _consistent_file(path, framing) as source:
        try:
            with warnings.catch_warnings():  # a file without footer is read by a scan: say so via `complete`
                warnings.simplefilter("ignore")
                reader = RrdReader(source)
                rec.n_blueprints = len(reader.blueprints())
                stream = _chunks(reader, framing)
                if wanted is not None:
                    stream = stream.filter(content=wanted)
            for ch in stream:
                _take(rec, parts, ch, meshes)
        except RecordingError:
            raise
        except Exception as exc:  # the reader's errors are not typed; report them in one line
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            if not framing.ended and "No recording store" in msg:
                return rec  # cut off before the recording's first message: nothing recorded yet
            raise RecordingError(f"{path}: not a readable Rerun recording ({msg})") from None
    for entity, items in parts.items():
        t = np.concatenate([a for a, _ in items])
        v = np.concatenate([b for _, b in items])
        order = np.argsort(t, kind="stable")
        rec.scalars[entity] = (t[order], v[order])
    clock = rec.scalars.get(CLOCK)
    per_unit = _second_per_unit(rec, clock) if parts or rec.meshes else 1.0
    for entity, (t, v) in rec.scalars.items():
        rec.scalars[entity] = (_dimensionless(t, clock, per_unit), v)
    _trim_to_common_end(rec)
    for entity in rec.meshes:
        rec.meshes[entity] = sorted(
            ((ti / per_unit, v) for ti, v in rec.meshes[entity]), key=lambda item: item[0]
        )
    if not rec.scalars and (framing.ended or rec.result):
        raise RecordingError(f"{path}: holds no scalars (is it a stickslip recording?)")
    return rec  # a cut-off file may hold no scalars yet: `complete` is False, `status` cut-off


def _take(rec: Recording, parts: dict, ch: object, meshes: bool) -> None:
    """Keep what one chunk holds (properties, static batches, scalars, mesh frames)."""
    entity = ch.entity_path.lstrip("/")  # type: ignore[attr-defined]
    batch = ch.to_record_batch()  # type: ignore[attr-defined]
    names = batch.schema.names
    if entity.startswith("__properties/"):
        key = entity.split("/", 1)[1]
        props = rec.properties.setdefault(key, {})
        for n in names:
            if not n.startswith("rerun."):
                props[n.split(":")[-1]] = _first(batch.column(n).to_pylist()[-1])
        return
    if ch.is_static:  # type: ignore[attr-defined]
        rec.static[entity] = batch
        return
    if TIMELINE not in names:
        if OLD_TIMELINE in names:
            raise RecordingError(
                f"{rec.path}: an older stickslip's recording (dimensionless time on the timeline "
                f"'{OLD_TIMELINE}'): record it again with this version"
            )
        return
    t = _seconds(batch.column(TIMELINE))
    if "Scalars:scalars" in names:
        vals = batch.column("Scalars:scalars").flatten().to_numpy(zero_copy_only=False)
        parts.setdefault(entity, []).append((t, np.array(vals, dtype=np.float64)))  # a copy: frees the chunk
    elif meshes and "Mesh3D:vertex_positions" in names:
        col = batch.column("Mesh3D:vertex_positions").to_pylist()
        rec.meshes.setdefault(entity, []).extend(
            (float(ti), np.asarray(v, dtype=np.float32))
            for ti, v in zip(t, col, strict=True)
            if v is not None
        )


def _dimensionless(
    t_s: np.ndarray, clock: tuple[np.ndarray, np.ndarray] | None, per_unit: float
) -> np.ndarray:
    """The dimensionless t of timeline values ``t_s`` (s): the clock's own value where it has that
    row (every row it wrote), else t_s / per_unit (to 1 ns of physical time)."""
    t = t_s / per_unit
    if clock is None or not len(clock[0]):
        return t
    k = np.minimum(np.searchsorted(clock[0], t_s), len(clock[0]) - 1)
    hit = clock[0][k] == t_s
    t[hit] = clock[1][k[hit]]
    return t


def _second_per_unit(rec: Recording, clock: tuple[np.ndarray, np.ndarray] | None = None) -> float:
    """Seconds of physical time per unit of dimensionless t: the `run` property, or the clock's own
    ratio where a cut-off file lost the properties (Rerun may write them after the first rows)."""
    value = rec.properties.get("run", {}).get("second_per_unit")
    if value is None and clock is not None and len(clock[0]) and clock[1][-1] > 0:
        return float(clock[0][-1] / clock[1][-1])
    try:
        per_unit = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        if clock is not None and len(clock[0]):
            return 1.0  # the clock alone (only t = 0 so far) gives every row's t
        raise RecordingError(
            f"{rec.path}: no physical time scale (run property second_per_unit) and no clock"
        ) from None
    if not per_unit > 0:
        raise RecordingError(f"{rec.path}: run property second_per_unit = {value} must be > 0")
    return per_unit


def _trim_to_common_end(rec: Recording) -> None:
    """Cut every scalar series at the earliest last time among them (a kill can land mid-batch)."""
    if not rec.scalars:
        return
    ends = [t[-1] for t, _ in rec.scalars.values() if len(t)]
    if not ends:
        return
    t_common = min(ends)
    for entity, (t, v) in rec.scalars.items():
        keep = t <= t_common + 1e-12
        if not keep.all():
            rec.trimmed += int((~keep).sum())
            rec.scalars[entity] = (t[keep], v[keep])
