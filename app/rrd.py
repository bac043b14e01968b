"""Reading recordings back with Rerun's own reader (no viewer, no display).

Works on cut-off files too: a file without a footer is streamed as far as it
goes (`RrdReader.stream`), and `complete` says whether the run ended cleanly
(the logger's final "result" property is there).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
from rerun.chunk import RrdReader

from app.recorder import TIMELINE


class RecordingError(Exception):
    """The file cannot be read as a stickslip recording (one-line reason)."""


@dataclass
class Recording:
    """What a recording holds, as numpy arrays keyed by entity path (no leading slash)."""

    path: Path
    scalars: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    properties: dict[str, dict[str, object]] = field(default_factory=dict)
    meshes: dict[str, list[tuple[float, np.ndarray]]] = field(default_factory=dict)
    static: dict[str, pa.RecordBatch] = field(default_factory=dict)
    n_blueprints: int = 0

    @property
    def complete(self) -> bool:
        return bool(self.properties.get("result", {}).get("complete", False))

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


def read(path: str | Path, content: str = "/**", meshes: bool = False) -> Recording:
    """Read scalars (and optionally mesh vertex positions) and the properties."""
    path = Path(path)
    if path.is_dir():
        raise RecordingError(f"{path}: is a directory, not a recording (give a .rrd file)")
    if not path.is_file():
        raise RecordingError(f"{path}: no such file")
    rec = Recording(path)
    try:
        reader = RrdReader(path)
        rec.n_blueprints = len(reader.blueprints())
        chunks = reader.stream().to_chunks()
    except Exception as exc:  # the reader's errors are not typed; report them in one line
        raise RecordingError(f"{path}: not a readable Rerun recording ({str(exc).splitlines()[0]})") from None
    parts: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for ch in chunks:
        entity = ch.entity_path.lstrip("/")
        batch = ch.to_record_batch()
        names = batch.schema.names
        if entity.startswith("__properties/"):
            key = entity.split("/", 1)[1]
            props = rec.properties.setdefault(key, {})
            for n in names:
                if not n.startswith("rerun."):
                    props[n.split(":")[-1]] = _first(batch.column(n).to_pylist()[-1])
            continue
        if ch.is_static:
            rec.static[entity] = batch
            continue
        if TIMELINE not in names:
            continue
        t = _seconds(batch.column(TIMELINE))
        if "Scalars:scalars" in names:
            vals = batch.column("Scalars:scalars").flatten().to_numpy(zero_copy_only=False)
            parts.setdefault(entity, []).append((t, np.asarray(vals, dtype=np.float64)))
        elif meshes and "Mesh3D:vertex_positions" in names:
            col = batch.column("Mesh3D:vertex_positions").to_pylist()
            rec.meshes.setdefault(entity, []).extend(
                (float(ti), np.asarray(v, dtype=np.float32))
                for ti, v in zip(t, col, strict=True)
                if v is not None
            )
    for entity, items in parts.items():
        t = np.concatenate([a for a, _ in items])
        v = np.concatenate([b for _, b in items])
        order = np.argsort(t, kind="stable")
        rec.scalars[entity] = (t[order], v[order])
    for entity in rec.meshes:
        rec.meshes[entity].sort(key=lambda item: item[0])
    if not rec.scalars:
        raise RecordingError(f"{path}: holds no scalars (is it a stickslip recording?)")
    return rec
