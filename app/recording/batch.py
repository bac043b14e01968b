"""A batch of trace rows on its way into a recording (`writer.BatchWriter` coalesces them)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass
class Batch:
    """Coalesced rows (and, for the FD model, W at the nodes per row)."""

    rows: np.ndarray
    w_field: np.ndarray | None = None

    @staticmethod
    def join(chunks: Sequence[Any]) -> Batch | None:
        """The chunks' rows (and their ``fields["w"]`` where every chunk has one) as one batch."""
        if not chunks:
            return None
        rows = np.concatenate([c.rows for c in chunks])
        fields = [c.fields.get("w") for c in chunks]
        w_field = None
        if all(f is not None and len(f) == len(c.rows) for f, c in zip(fields, chunks, strict=True)):
            w_field = np.concatenate(fields)  # type: ignore[arg-type]
        return Batch(rows, w_field)

    def head(self, n: int) -> Batch:
        """The first ``n`` rows (this batch where it has no more)."""
        if n >= len(self.rows):
            return self
        return Batch(self.rows[:n], self.w_field[:n] if self.w_field is not None else None)


__all__ = ["Batch"]
