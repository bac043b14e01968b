"""What the live page (and a test, or a script) can ask of the simulation thread: one small frozen
dataclass per request, posted with `LiveSim.post` and applied between chunks by the thread that
owns the run (session.py). A typo is a NameError at once, not an 'unknown command' later."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Play:
    """Run on at the page's rate."""


@dataclass(frozen=True)
class Pause:
    """Hold the run where it is."""


@dataclass(frozen=True)
class Step:
    """Pause and advance by `session.STEP_TIME`."""


@dataclass(frozen=True)
class Reset:
    """Start again from t = 0 at the current parameters."""


@dataclass(frozen=True)
class Stop:
    """End the simulation thread."""


@dataclass(frozen=True)
class Rate:
    """Simulated time units per wall second (checked against the live page's range)."""

    rate: float


@dataclass(frozen=True)
class SetParams:
    """Change parameters of the running model (a new state layout, model or p, restarts it)."""

    changes: Mapping[str, float | str] = field(default_factory=dict)


@dataclass(frozen=True)
class Brake:
    """Decelerate from the current speed at a-bar (< 0; None: the parameters' decel)."""

    decel: float | None = None


@dataclass(frozen=True)
class RecordStart:
    """Open a recording at ``path`` (None: recordings/live-DATE-TIME.rrd)."""

    path: str | None = None


@dataclass(frozen=True)
class RecordStop:
    """Close the open recording, complete."""


Request = Play | Pause | Step | Reset | Stop | Rate | SetParams | Brake | RecordStart | RecordStop

__all__ = ["Brake", "Pause", "Play", "Rate", "RecordStart", "RecordStop", "Request", "Reset", "SetParams",
           "Step", "Stop"]  # fmt: skip
