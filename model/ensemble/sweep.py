"""Sweeps over the disc speed (and one more parameter): the points, the jobs, and running a job.

A sweep is a `SweepSpec` (frozen, checked when built; a field out of range is a `SweepError`
naming that field). Its work is a list of jobs (`make_jobs`), each one call chain of the
ensemble kernel (`stickslip.model.ensemble.lanes.run_lanes`):

* ``independent``: every point starts from its own perturbed relative
  equilibrium (`stickslip.model.integration.simulate.initial_state` with init = equilibrium); a job is
  a chunk of points, all integrated side by side in one call.
* ``down`` / ``up``: continuation; each speed starts from the previous speed's
  final state (and contact position), like a slow brake and its reverse. A chain
  is one lane; a job runs a group of chains (the down chain, the up chain, one
  per value of the second parameter) side by side through all speeds. With
  ``t_ramp`` > 0 the speed is ramped linearly from the previous speed to the next over
  the first t_ramp of the transient (quasi-static, as on a dyno) instead of jumping:
  a jump of v by the spacing is a kick that can throw the state out of a cycle's basin
  (docs/continuation.md, *The fold against up sweeps*).
* ``both``: the down and the up chains together.

Jobs are pure functions of their description (`ensemble.runs.run_job`), and a lane's numbers do not depend on
which other lanes share its call, so however the jobs are run (`run_jobs` here in this process; the
app's executors on a Dask cluster) the table is the same. The results and their measures live in
`stickslip.model.ensemble.sweep_result`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from stickslip.model.description.params import MAX_STEPS, ParamError, Params, coerce
from stickslip.model.ensemble.lanes import BLOCK, needs_general
from stickslip.model.ensemble.points import PointResult
from stickslip.model.integration.tolerances import (
    ADAPTIVE,
    ATOL,
    ATOL_MAX,
    INTEGRATORS,
    RTOL,
    RTOL_MAX,
    RTOL_MIN,
    check_tolerances,
)
from stickslip.model.systems.reduced import pack
from stickslip.model.systems.system import System

DIRECTIONS = ("down", "up", "independent", "both")
#: The paper's run length near the critical speed: 2.5 million steps at dt = 1e-4.
T_TRANSIENT, T_RECORD = 150.0, 100.0
#: The most points one range may hold (a million speeds is already days of work).
MAX_POINTS = 1_000_000
#: Keys a sweep cannot take as its second parameter (the speed itself, the step, the laws).
NOT_SWEEPABLE = ("v", "dt", "friction", "disc", "model", "init")


class _Names(dict):
    """Field names for a `SweepError` template: a field without a given name stands for itself."""

    def __missing__(self, key: str) -> str:
        return key


class SweepError(ParamError):
    """A `SweepSpec` field out of its allowed range: the message names the field and what is allowed.

    The message is a template over `SweepSpec` field names (``"{t_record} {value}: must be > 0"``):
    `str()` names the fields themselves; a front end renders its own names for them (`render`,
    e.g. the command line's flags). Values (which may hold any text) are filled in apart.
    """

    def __init__(self, template: str, **values: object) -> None:
        self.template = template
        self.values = {k: str(v) for k, v in values.items()}
        super().__init__(self.render())

    def render(self, names: Mapping[str, str] | None = None) -> str:
        """The message with each field called by ``names`` (by its own name where missing)."""
        return self.template.format_map(_Names({**(names or {}), **self.values}))


@dataclass(frozen=True)
class SweepSpec:
    """What to sweep: speeds (and optionally one more parameter), protocol, run length.

    ``base`` is the Params of the reduced model, or its `System` (the lanes are its equations)."""

    base: Params
    speeds: tuple[float, ...]
    direction: str = "down"
    param_key: str | None = None
    param_values: tuple[float, ...] = ()
    t_transient: float = T_TRANSIENT
    t_record: float = T_RECORD
    t_ramp: float = 0.0  # continuation chains: v ramped from the previous speed over this much time
    #: rk4: the vector lanes at the fixed dt; dopri5 / dop853: each lane an event-driven adaptive run
    #: (`ensemble.adaptive_lanes`) with the error test's rtol and atol
    integrator: str = "rk4"
    rtol: float = RTOL
    atol: float = ATOL

    def __post_init__(self) -> None:
        if isinstance(self.base, System):
            if self.base.kind != "reduced":
                raise ParamError("sweeps use the reduced model: model must be 'reduced'")
            object.__setattr__(self, "base", self.base.params)
        if self.direction not in DIRECTIONS:
            raise SweepError(
                "{direction} {value}: must be one of " + ", ".join(DIRECTIONS), value=repr(self.direction)
            )
        if not self.speeds or min(self.speeds) <= 0.0:
            raise SweepError(
                "{speeds}: every speed must be > 0 (the relative equilibrium needs a sliding disc)"
            )
        for v in self.speeds:
            coerce("v", v)
        if self.param_key is not None:
            if self.param_key in NOT_SWEEPABLE:
                raise SweepError(
                    "{param_key} {value}: not sweepable here (use a numeric physical key)",
                    value=self.param_key,
                )
            for val in self.param_values:
                self.base.with_(**{self.param_key: val})  # validates key and range
        if self.base.decel != 0.0:
            raise ParamError("sweeps run at constant speeds: decel must be 0")
        if self.base.model != "reduced":
            raise ParamError("sweeps use the reduced model: model must be 'reduced'")
        if not 0.0 <= self.t_transient < math.inf:
            raise SweepError(
                "{t_transient} {value}: must be a finite time >= 0", value=f"{self.t_transient:g}"
            )
        if not 0.0 <= self.t_ramp <= self.t_transient:
            raise SweepError(
                "{t_ramp} {value}: must be a time in [0, {t_transient}] ({t_transient} = {most})",
                value=f"{self.t_ramp:g}", most=f"{self.t_transient:g}",
            )  # fmt: skip
        if not 0.0 < self.t_record < math.inf:
            raise SweepError("{t_record} {value}: must be a finite time > 0", value=f"{self.t_record:g}")
        per_point = (self.t_transient + self.t_record) / self.base.dt
        if per_point > MAX_STEPS:
            raise SweepError(
                "{t_transient} + {t_record} = {total} at dt={dt} is {steps} steps per point: "
                "at most {most} dt = {longest}",
                total=f"{self.t_transient + self.t_record:g}",
                dt=f"{self.base.dt:g}",
                steps=f"{per_point:.3g}",
                most=f"{MAX_STEPS:g}",
                longest=f"{MAX_STEPS * self.base.dt:g}",
            )
        self._check_integrator()
        object.__setattr__(self, "speeds", tuple(float(v) for v in self.speeds))
        object.__setattr__(self, "param_values", tuple(float(p) for p in self.param_values))

    def _check_integrator(self) -> None:
        if self.integrator not in INTEGRATORS:
            raise SweepError(
                "{integrator} {value}: must be one of " + ", ".join(INTEGRATORS), value=repr(self.integrator)
            )
        if not self.adaptive:
            return
        try:
            check_tolerances(self.rtol, self.atol)
        except ParamError:
            raise SweepError(
                "{rtol} {r} / {atol} {a}: rtol must be in "
                f"[{RTOL_MIN:g}, {RTOL_MAX:g}] and atol in (0, {ATOL_MAX:g}]",
                r=f"{self.rtol:g}", a=f"{self.atol:g}",
            ) from None  # fmt: skip
        if self.base.friction not in ("tanh", "stick"):
            raise SweepError(
                "{integrator} {value}: the adaptive pairs run friction=tanh or stick, not "
                "friction={law}; use rk4",
                value=self.integrator, law=self.base.friction,
            )  # fmt: skip

    @property
    def adaptive(self) -> bool:
        """Whether the lanes are adaptive runs (`ensemble.adaptive_lanes`), not RK4 vector lanes."""
        return self.integrator in ADAPTIVE

    def said(self) -> str:
        """How a summary names the integrator: ``rk4 (dt 0.0001)`` or ``dop853 (rtol 1e-10, atol 1e-12)``."""
        if self.adaptive:
            return f"{self.integrator} (rtol {self.rtol:g}, atol {self.atol:g})"
        return f"rk4 (dt {self.base.dt:g})"

    @property
    def directions(self) -> tuple[str, ...]:
        return ("down", "up") if self.direction == "both" else (self.direction,)

    @property
    def values(self) -> tuple[float | None, ...]:
        return self.param_values if self.param_key else (None,)

    def point(self, v: float, value: float | None) -> Params:
        """The parameters of one point: the base, speed v, the second parameter, the perturbed equilibrium."""
        extra: dict[str, float] = {self.param_key: value} if self.param_key and value is not None else {}
        return self.base.with_(v=v, init="equilibrium", **extra)

    @property
    def n_transient(self) -> int:
        return round(self.t_transient / self.base.dt)

    @property
    def n_ramp(self) -> int:
        """Steps of the ramp between speeds of a chain: 0 (a jump), else at least 2 (`run_lanes`
        records at least one step) and at most the transient."""
        if self.t_ramp == 0.0 or self.direction == "independent":
            return 0
        return min(self.n_transient, max(2, round(self.t_ramp / self.base.dt)))

    @property
    def n_record(self) -> int:
        return max(2, round(self.t_record / self.base.dt))

    @property
    def n_points(self) -> int:
        return len(self.speeds) * len(self.values) * len(self.directions)

    @property
    def run_steps(self) -> int:
        """RK4 steps summed over every point."""
        return self.n_points * (self.n_transient + self.n_record)

    @property
    def general(self) -> bool:
        """Whether the vector lanes take the general step (`lanes.needs_general`) for every point.

        Decided for the whole sweep, as `narrow`: the two steps agree to rounding, not bitwise.
        """

        return needs_general(np.array([pack(self.point(self.speeds[0], val)) for val in self.values]))

    @property
    def narrow(self) -> bool:
        """Scalar lanes (one per core) when the sweep has too few lanes to fill vector blocks.

        Decided for the whole sweep, never per job, so chunking cannot change a number.
        """

        n_lanes = len(self.values) * (
            len(self.speeds) if self.direction == "independent" else len(self.directions)
        )
        return n_lanes < BLOCK


# --- jobs ------------------------------------------------------------------------
@dataclass(frozen=True)
class Lane:
    """One lane of a job: a point (independent) or a chain of speeds (continuation)."""

    direction: str
    value: float | None
    speeds: tuple[float, ...]  # one speed, or the chain in sweep order


@dataclass(frozen=True)
class Job:
    """One unit of work: lanes integrated side by side, one ensemble call per speed step."""

    index: int
    spec: SweepSpec
    lanes: tuple[Lane, ...]

    @property
    def run_steps(self) -> int:
        return sum(len(lane.speeds) for lane in self.lanes) * (self.spec.n_transient + self.spec.n_record)


def chain_speeds(spec: SweepSpec, direction: str) -> tuple[float, ...]:
    """The speeds in sweep order: down from the highest, up from the lowest."""
    speeds = sorted(set(spec.speeds), reverse=direction == "down")
    return tuple(speeds)


def make_jobs(spec: SweepSpec, chunk_lanes: int = 64) -> list[Job]:
    """Split a sweep into jobs of at most ``chunk_lanes`` lanes."""
    lanes: list[Lane] = []
    if spec.direction == "independent":
        for value in spec.values:
            lanes += [Lane("independent", value, (v,)) for v in spec.speeds]
    else:
        for value in spec.values:
            lanes += [Lane(d, value, chain_speeds(spec, d)) for d in spec.directions]
    size = max(1, chunk_lanes)
    return [Job(i, spec, tuple(lanes[k : k + size])) for i, k in enumerate(range(0, len(lanes), size))]


def default_chunk_lanes(spec: SweepSpec, n_workers: int) -> int:
    """A few chunks per worker (balance, and little lost work if one dies), whole blocks of lanes."""

    lanes = len(make_jobs(spec, 1 << 30)[0].lanes)
    per = math.ceil(lanes / max(1, 3 * n_workers))
    return max(BLOCK, math.ceil(per / BLOCK) * BLOCK) if spec.direction == "independent" else max(1, per)


__all__ = [
    "DIRECTIONS",
    "Job",
    "PointResult",
    "SweepError",
    "SweepSpec",
    "default_chunk_lanes",
    "make_jobs",
]
