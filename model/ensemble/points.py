"""What a sweep's point gives back, and which integrator runs the points.

`PointResult` is one row of the sweep's table, whichever path computed it (the vector RK4 lanes of
`ensemble.sweep`, or the per-lane adaptive runs of `ensemble.adaptive_lanes`); `SweepInterrupted`
carries the points finished when Ctrl-C or SIGTERM came. `faster_integrator` is the rule a sweep
follows when no integrator is named (docs/sweeps.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: RK4's relative error in the stick-slip period a sweep reports, per unit of dt (first order: the
#: switches fall inside its steps): 3.0e-6 at dt = 1e-4, 1.5e-6 at 5e-5, 7.1e-7 at 2.5e-5
#: (docs/sweeps.md); its amplitude is better (1.7e-7 at 1e-4).
RK4_PERIOD_ERROR_PER_DT = 3e-2
#: The pair a sweep takes when the accuracy asked is beyond RK4's (`faster_integrator`).
AUTO_PAIR = "dop853"


def rk4_accuracy(dt: float) -> float:
    """The relative accuracy of the period the RK4 lanes report at step dt (RK4_PERIOD_ERROR_PER_DT)."""
    return RK4_PERIOD_ERROR_PER_DT * dt


def faster_integrator(rtol: float | None, dt: float) -> str:
    """The integrator that reaches relative accuracy ``rtol`` (None: the sweep's default) in less time:
    rk4 where its dt already gives it (at dt = 1e-4 a RK4 lane and a dop853 lane cost about the same,
    docs/sweeps.md), else AUTO_PAIR (RK4 would need 10x the steps per digit of the period)."""
    return "rk4" if rtol is None or rtol >= rk4_accuracy(dt) else AUTO_PAIR


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM inside `run_job`: carries the points the job had finished."""

    def __init__(self, points: list[PointResult]) -> None:
        super().__init__()
        self.points = points


@dataclass(frozen=True)
class PointResult:
    """The measures at one point of a sweep (one row of the table)."""

    direction: str
    v: float
    value: float | None
    step: int  # position along its chain (0 for independent points)
    regime: str
    amplitude: float
    stick_fraction: float
    dominant_hz: float
    growth_rate: float
    x_min: float
    x_max: float
    fail_time: float
    fig8: np.ndarray = field(repr=False)  # x_u where dx_u/dt = 0 (the last samples of the window)
    final_state: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))


__all__ = [
    "AUTO_PAIR",
    "RK4_PERIOD_ERROR_PER_DT",
    "PointResult",
    "SweepInterrupted",
    "faster_integrator",
    "rk4_accuracy",
]
