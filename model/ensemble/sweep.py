"""Sweeps over the disc speed (and one more parameter): Fig. 8 and the critical speed at scale.

A sweep is a `SweepSpec` (frozen, checked when built). Its work is a list of
jobs, each one call chain of the ensemble kernel (`stickslip.model.ensemble.lanes.run_lanes`):

* ``independent``: every point starts from its own perturbed relative
  equilibrium (`stickslip.model.integration.simulate.initial_state` with init = equilibrium); a job is
  a chunk of points, all integrated side by side in one call.
* ``down`` / ``up``: continuation; each speed starts from the previous speed's
  final state (and contact position), like a slow brake and its reverse. A chain
  is one lane; a job runs a group of chains (the down chain, the up chain, one
  per value of the second parameter) side by side through all speeds.
* ``both``: the down and the up chains together.

Jobs are pure functions of their description, and a lane's numbers do not
depend on which other lanes share its call, so the serial, ``prange`` and Dask
executors return identical tables. With Dask, a worker that dies loses nothing:
the scheduler runs its jobs again elsewhere.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from stickslip.model.description.params import MAX_STEPS, ParamError, Params, coerce
from stickslip.model.systems.reduced import pack

DIRECTIONS = ("down", "up", "independent", "both")
#: The paper's run length near the critical speed: 2.5 million steps at dt = 1e-4.
T_TRANSIENT, T_RECORD = 150.0, 100.0
#: The most points one range may hold (a million speeds is already days of work).
MAX_POINTS = 1_000_000


@dataclass(frozen=True)
class SweepSpec:
    """What to sweep: speeds (and optionally one more parameter), protocol, run length."""

    base: Params
    speeds: tuple[float, ...]
    direction: str = "down"
    param_key: str | None = None
    param_values: tuple[float, ...] = ()
    t_transient: float = T_TRANSIENT
    t_record: float = T_RECORD

    def __post_init__(self) -> None:
        if self.direction not in DIRECTIONS:
            raise ParamError(f"--direction {self.direction!r}: must be one of {', '.join(DIRECTIONS)}")
        if not self.speeds or min(self.speeds) <= 0.0:
            raise ParamError("--v: every speed must be > 0 (the relative equilibrium needs a sliding disc)")
        for v in self.speeds:
            coerce("v", v)
        if self.param_key is not None:
            if self.param_key in ("v", "dt", "friction", "disc", "model", "init"):
                raise ParamError(f"--param {self.param_key}: not sweepable here (use a numeric physical key)")
            for val in self.param_values:
                self.base.with_(**{self.param_key: val})  # validates key and range
        if self.base.decel != 0.0:
            raise ParamError("sweeps run at constant speeds: decel must be 0")
        if self.base.model != "reduced":
            raise ParamError("sweeps use the reduced model: model must be 'reduced'")
        if not 0.0 <= self.t_transient < math.inf:
            raise ParamError(f"--t-transient {self.t_transient:g}: must be a finite time >= 0")
        if not 0.0 < self.t_record < math.inf:
            raise ParamError(f"--t-record {self.t_record:g}: must be a finite time > 0")
        per_point = (self.t_transient + self.t_record) / self.base.dt
        if per_point > MAX_STEPS:
            raise ParamError(
                f"--t-transient + --t-record = {self.t_transient + self.t_record:g} at dt={self.base.dt:g} "
                f"is {per_point:.3g} steps per point: at most {MAX_STEPS:g} dt = {MAX_STEPS * self.base.dt:g}"
            )
        object.__setattr__(self, "speeds", tuple(float(v) for v in self.speeds))
        object.__setattr__(self, "param_values", tuple(float(p) for p in self.param_values))

    @property
    def directions(self) -> tuple[str, ...]:
        return ("down", "up") if self.direction == "both" else (self.direction,)

    @property
    def values(self) -> tuple[float | None, ...]:
        return self.param_values if self.param_key else (None,)

    def point(self, v: float, value: float | None) -> Params:
        """The parameters of one point: the base, speed v, the second parameter, the perturbed equilibrium."""
        extra = {self.param_key: value} if self.param_key else {}
        return self.base.with_(v=v, init="equilibrium", **extra)

    @property
    def n_transient(self) -> int:
        return round(self.t_transient / self.base.dt)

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
    def narrow(self) -> bool:
        """Scalar lanes (one per core) when the sweep has too few lanes to fill vector blocks.

        Decided for the whole sweep, never per job, so chunking cannot change a number.
        """
        from stickslip.model.ensemble.lanes import BLOCK

        n_lanes = len(self.values) * (
            len(self.speeds) if self.direction == "independent" else len(self.directions)
        )
        return n_lanes < BLOCK


def parse_range(text: str, name: str = "--v") -> tuple[float, ...]:
    """START:STOP:N (N points, both ends included), or a single number."""
    parts = text.split(":")
    try:
        if len(parts) == 1:
            return (float(parts[0]),)
        if len(parts) != 3:
            raise ValueError
        start, stop, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise ParamError(f"{name} {text!r} is malformed: use START:STOP:N (e.g. 2:0.5:31)") from None
    if not 1 <= n <= MAX_POINTS or not (math.isfinite(start) and math.isfinite(stop)):
        raise ParamError(f"{name} {text!r}: N must be in [1, {MAX_POINTS:,}] and START, STOP finite")
    return tuple(float(x) for x in np.linspace(start, stop, n))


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


def run_job(
    job: Job, threads: int | None = 1, progress: Callable[[int], None] | None = None
) -> list[PointResult]:
    """Run one job: its lanes side by side, speed step by speed step. Pure: same job, same numbers.

    Interrupted (Ctrl-C, SIGTERM), it raises `SweepInterrupted` with the points it finished.
    """
    from stickslip.model.integration.simulate import initial_state

    spec, lanes = job.spec, job.lanes
    n_seg = max(len(lane.speeds) for lane in lanes)
    states = np.array([initial_state(spec.point(lane.speeds[0], lane.value)) for lane in lanes])
    sigma = np.zeros(len(lanes))
    out: list[PointResult] = []
    steps_per_seg = spec.n_transient + spec.n_record
    try:
        _run_segments(spec, lanes, n_seg, states, sigma, steps_per_seg, threads, progress, out)
    except KeyboardInterrupt as exc:
        raise SweepInterrupted(out) from exc
    return out


def _run_segments(spec, lanes, n_seg, states, sigma, steps_per_seg, threads, progress, out) -> None:
    """The speed steps of `run_job`, appending each finished point to ``out``."""
    from stickslip.model.ensemble.lanes import run_lanes

    dt, length = spec.base.dt, spec.base.l
    for k in range(n_seg):
        idx = [i for i, lane in enumerate(lanes) if k < len(lane.speeds)]
        pars = np.array(
            [
                pack(
                    spec.point(lanes[i].speeds[k], lanes[i].value),
                    v0=lanes[i].speeds[k],
                    decel=0.0,
                    sigma_ref=sigma[i],
                )
                for i in idx
            ]
        )

        def seg_progress(done: int, k: int = k, n: int = len(idx)) -> None:
            if progress is not None:
                progress(n * done)

        run = run_lanes(
            states[idx], pars, dt, spec.n_transient, spec.n_record,
            threads=threads, progress=seg_progress, narrow=spec.narrow,
        )  # fmt: skip
        for m, i in enumerate(idx):
            lane, s = lanes[i], run.summaries[m]
            v = lane.speeds[k]
            out.append(
                PointResult(
                    lane.direction, v, lane.value, k, s.regime, s.amplitude, s.stick_fraction, s.dominant_hz,
                    s.growth_rate, s.x_min, s.x_max, s.fail_time, run.fig8[m], run.final_state[m].copy(),
                )
            )  # fmt: skip
            states[i] = run.final_state[m]
            sigma[i] = math.fmod(sigma[i] + v * steps_per_seg * dt, length)


# --- executors --------------------------------------------------------------------
@dataclass
class SweepResult:
    """Every point of a sweep, in a fixed order, plus the linear-theory critical speeds."""

    spec: SweepSpec
    points: list[PointResult]
    linear_critical: dict[float | None, float | None]  # second-parameter value -> v_c from the eigenvalues
    executor: str
    wall_s: float
    chunks: int
    #: (direction, v, value) -> largest nontrivial |Floquet multiplier| of the cycle there (`add_floquet`)
    cycle_mu: dict[tuple, float] = field(default_factory=dict)
    #: True when the sweep was interrupted: `points` holds only the points finished before that
    partial: bool = False

    def add_floquet(self, t_settle: float = 30.0) -> None:
        """Floquet multipliers (`floquet`) of every stick-slip point: is the cycle itself stable?"""
        from stickslip.model.analysis.floquet import cycle_multipliers

        for i, f in cycle_multipliers(self.spec, self.points, t_settle).items():
            p = self.points[i]
            self.cycle_mu[(p.direction, p.v, p.value)] = f.max_modulus if f is not None else math.nan

    def for_direction(self, direction: str, value: float | None = None) -> list[PointResult]:
        return sorted(
            (p for p in self.points if p.direction == direction and p.value == value), key=lambda p: p.v
        )

    def max_stick_slip_speed(self, direction: str, value: float | None = None) -> float | None:
        """The highest speed still in stick-slip along a direction (None if there is none)."""
        vs = [p.v for p in self.for_direction(direction, value) if p.regime == "stick-slip"]
        return max(vs) if vs else None

    def onset_speed(self, direction: str, value: float | None = None) -> float | None:
        """The highest speed where the relative equilibrium is seen unstable (`unstable`).

        On a down sweep this is the simulation's critical speed (the first grid speed
        below the linear one, where stick-slip may not have had time to build up).
        """
        vs = [p.v for p in self.for_direction(direction, value) if unstable(p)]
        return max(vs) if vs else None

    def rows(self) -> list[dict[str, object]]:
        """The table: one row per point, sorted by direction, second parameter and speed."""
        out = []
        for p in sorted(self.points, key=_order):
            v_c = self.linear_critical.get(p.value)
            row: dict[str, object] = {"direction": p.direction, "v": p.v}
            if self.spec.param_key:
                row[self.spec.param_key] = p.value
            row.update(
                regime=p.regime,
                amplitude=p.amplitude,
                stick_fraction=p.stick_fraction,
                dominant_hz=p.dominant_hz,
                growth_rate=p.growth_rate,
                x_min=p.x_min,
                x_max=p.x_max,
                chain_step=p.step,
                linear_critical_speed=v_c,
                v_minus_linear_critical=(p.v - v_c) if v_c is not None else None,
                fail_time=p.fail_time,
                unstable=unstable(p),
                n_fig8=len(p.fig8),
            )
            if self.cycle_mu:
                mu = self.cycle_mu.get((p.direction, p.v, p.value))
                row["floquet_max_modulus"] = mu
                row["cycle_stable"] = None if mu is None or not math.isfinite(mu) else bool(mu < 1.0)
            out.append(row)
        return out


#: A growth rate of x_u's amplitude above this (one e-fold per 1000 time units) counts as growing.
GROWTH_MIN = 1e-3


def unstable(p: PointResult) -> bool:
    """Stick-slip, or a motion that still grows (the relative equilibrium has lost stability).

    Tiny steady motions forced by the moving contact have growth rates near 0 of
    either sign; GROWTH_MIN keeps them out.
    """
    rate = p.growth_rate
    growing = p.regime in ("oscillating", "steady") and math.isfinite(rate) and rate > GROWTH_MIN
    return p.regime == "stick-slip" or growing


def _order(p: PointResult) -> tuple:
    return (DIRECTIONS.index(p.direction), -math.inf if p.value is None else p.value, p.v)


def linear_critical_speeds(spec: SweepSpec) -> dict[float | None, float | None]:
    """The eigenvalue critical speed (`stability.critical_speed`) for each second-parameter value."""
    from stickslip.model.analysis.stability import critical_speed

    hi = max(2.0, 1.5 * max(spec.speeds))
    out: dict[float | None, float | None] = {}
    for value in spec.values:
        p = spec.point(spec.speeds[0], value)
        out[value] = critical_speed(p, v_lo=min(0.2, min(spec.speeds)), v_hi=hi)
    return out


def run_sweep(
    spec: SweepSpec,
    executor: str = "prange",
    workers: int | None = None,
    scheduler: str | None = None,
    client=None,
    chunk_lanes: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SweepResult:
    """Run a sweep: ``serial`` (one thread), ``prange`` (all cores) or ``dask`` (cluster).

    ``progress(done, total)`` hears run-steps done. For Dask, pass ``client``, or
    ``scheduler`` (tcp://HOST:PORT of a running cluster), or neither for a local
    cluster of ``workers`` processes (default: one per core). Interrupted (Ctrl-C, or
    SIGTERM raised as KeyboardInterrupt), it stops the work and returns the finished
    points with ``partial`` set.
    """
    import time

    wall0 = time.perf_counter()
    total = spec.run_steps
    if executor in ("serial", "prange"):
        if chunk_lanes is None:
            chunk_lanes = 1 << 30 if executor == "prange" else 64
        jobs = make_jobs(spec, chunk_lanes)
        points: list[PointResult] = []
        done_before = 0
        partial = False
        try:
            for job in jobs:

                def job_progress(done: int, base: int = done_before) -> None:
                    if progress is not None:
                        progress(base + done, total)

                points += run_job(job, threads=1 if executor == "serial" else None, progress=job_progress)
                done_before += job.run_steps
        except SweepInterrupted as exc:
            points += exc.points
            partial = True
    elif executor == "dask":
        jobs, points, partial = _run_dask(spec, workers, scheduler, client, chunk_lanes, progress)
    else:
        raise ValueError(f"executor must be serial, prange or dask, not {executor!r}")
    linear = linear_critical_speeds(spec)
    wall = time.perf_counter() - wall0
    return SweepResult(spec, points, linear, executor, wall, len(jobs), partial=partial)


def default_chunk_lanes(spec: SweepSpec, n_workers: int) -> int:
    """A few chunks per worker (balance, and little lost work if one dies), whole blocks of lanes."""
    from stickslip.model.ensemble.lanes import BLOCK

    lanes = len(make_jobs(spec, 1 << 30)[0].lanes)
    per = math.ceil(lanes / max(1, 3 * n_workers))
    return max(BLOCK, math.ceil(per / BLOCK) * BLOCK) if spec.direction == "independent" else max(1, per)


def _run_dask(spec, workers, scheduler, client, chunk_lanes, progress):
    from dask.distributed import Client, LocalCluster, as_completed

    own_cluster = own_client = None
    try:
        if client is None:
            if scheduler:
                client = own_client = Client(scheduler)
            else:
                import os

                n = workers or os.cpu_count() or 1
                own_cluster = LocalCluster(
                    n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None
                )
                client = own_client = Client(own_cluster)
        n_workers = max(1, len(client.scheduler_info()["workers"]))
        jobs = make_jobs(spec, chunk_lanes or default_chunk_lanes(spec, n_workers))
        futures = client.map(run_job, jobs, pure=False, retries=2)
        index = {f.key: job for f, job in zip(futures, jobs, strict=True)}
        results: dict[int, list[PointResult]] = {}
        done, total = 0, spec.run_steps
        partial = False
        try:
            for fut, res in as_completed(futures, with_results=True):
                job = index[fut.key]
                results[job.index] = res
                done += job.run_steps
                if progress is not None:
                    progress(done, total)
        except KeyboardInterrupt:  # keep the finished jobs; the finally below stops the workers
            client.cancel(futures)
            partial = True
        points = [p for i in range(len(jobs)) if i in results for p in results[i]]
        return jobs, points, partial
    finally:
        if own_client is not None:
            own_client.close()
        if own_cluster is not None:
            own_cluster.close()


def compare(a: Sequence[PointResult], b: Sequence[PointResult]) -> bool:
    """True when two runs of the same sweep gave bit-identical measures and Fig. 8 samples."""
    if len(a) != len(b):
        return False
    ka, kb = sorted(a, key=_order), sorted(b, key=_order)
    for p, q in zip(ka, kb, strict=True):
        same = (p.direction, p.v, p.value, p.regime) == (q.direction, q.v, q.value, q.regime)
        nums = np.array([p.amplitude, p.stick_fraction, p.dominant_hz, p.growth_rate, p.x_min, p.x_max])
        mums = np.array([q.amplitude, q.stick_fraction, q.dominant_hz, q.growth_rate, q.x_min, q.x_max])
        if not (same and np.array_equal(nums, mums, equal_nan=True) and np.array_equal(p.fig8, q.fig8)):
            return False
    return True


__all__ = [
    "DIRECTIONS",
    "Job",
    "PointResult",
    "SweepResult",
    "SweepSpec",
    "compare",
    "make_jobs",
    "parse_range",
    "run_job",
    "run_sweep",
]
