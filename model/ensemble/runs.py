"""Running a sweep's jobs: on the vector RK4 lanes (`ensemble.lanes`) or, on an adaptive pair,
as per-lane event-driven runs (`ensemble.adaptive_lanes`), each point one `PointResult`.

`run_job` is a pure function of its job (same job, same numbers: Dask may run it anywhere, again);
`run_jobs` runs several in this process and returns what was finished when interrupted.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence

import numpy as np

from stickslip.model.ensemble.adaptive_lanes import run_chains
from stickslip.model.ensemble.lanes import run_lanes
from stickslip.model.ensemble.points import PointResult, SweepInterrupted
from stickslip.model.ensemble.sweep import Job
from stickslip.model.systems.reduced import pack
from stickslip.model.systems.states import initial_state


def run_job(
    job: Job, threads: int | None = 1, progress: Callable[[int], None] | None = None
) -> list[PointResult]:
    """Run one job: its lanes side by side, speed step by speed step. Pure: same job, same numbers.

    Interrupted (Ctrl-C, SIGTERM), it raises `SweepInterrupted` with the points it finished. On an
    adaptive pair each lane is its own run (`ensemble.adaptive_lanes.run_chains`).
    """

    if job.spec.adaptive:
        return run_chains(job, threads=threads, progress=progress)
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
    """The speed steps of `run_job`, appending each finished point to ``out``: at each speed after
    a chain's first, the ramp from the previous speed (`SweepSpec.n_ramp` steps, v0 the previous
    speed, dv/dt constant), then the rest of the transient and the record at the speed itself."""

    dt, length = spec.base.dt, spec.base.l
    for k in range(n_seg):
        idx = [i for i, lane in enumerate(lanes) if k < len(lane.speeds)]
        n_ramp = spec.n_ramp if k > 0 else 0
        speeds = [lanes[i].speeds[k] for i in idx]
        starts = [lanes[i].speeds[k - 1] if n_ramp else lanes[i].speeds[k] for i in idx]

        def packed(i: int, v0: float, accel: float, sig: float, k: int = k) -> np.ndarray:
            return pack(spec.point(lanes[i].speeds[k], lanes[i].value), v0=v0, decel=accel, sigma_ref=sig)

        def seg_progress(done: int, n: int = len(idx), base: int = 0) -> None:
            if progress is not None:
                progress(n * (base + done))

        if n_ramp:
            pars = np.array([packed(i, v0, (v - v0) / (n_ramp * dt), sigma[i])
                             for i, v0, v in zip(idx, starts, speeds, strict=True)])  # fmt: skip
            ramp = run_lanes(
                states[idx], pars, dt, n_ramp - 2, 2,
                threads=threads, progress=seg_progress, narrow=spec.narrow, general=spec.general,
            )  # fmt: skip
            for m, i in enumerate(idx):
                states[i] = ramp.final_state[m]
                sigma[i] = math.fmod(sigma[i] + 0.5 * (starts[m] + speeds[m]) * n_ramp * dt, length)
        pars = np.array([packed(i, v, 0.0, sigma[i]) for i, v in zip(idx, speeds, strict=True)])
        run = run_lanes(
            states[idx], pars, dt, spec.n_transient - n_ramp, spec.n_record, threads=threads,
            progress=functools.partial(seg_progress, base=n_ramp), narrow=spec.narrow, general=spec.general,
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
            sigma[i] = math.fmod(sigma[i] + v * (steps_per_seg - n_ramp) * dt, length)


def run_jobs(
    jobs: Sequence[Job], threads: int | None = 1, progress: Callable[[int, int], None] | None = None
) -> tuple[list[PointResult], bool]:
    """Run ``jobs`` one after the other in this process: (their points in job order, partial).

    ``threads``: 1 for one thread, None for numba's (all cores). ``progress(done, total)`` hears
    run-steps done. Interrupted (Ctrl-C, or SIGTERM raised as KeyboardInterrupt), it returns the
    points finished so far with ``partial`` True.
    """
    total = jobs[0].spec.run_steps if jobs else 0
    points: list[PointResult] = []
    done_before = 0
    try:
        for job in jobs:

            def job_progress(done: int, base: int = done_before) -> None:
                if progress is not None:
                    progress(base + done, total)

            points += run_job(job, threads=threads, progress=job_progress)
            done_before += job.run_steps
    except SweepInterrupted as exc:
        return points + exc.points, True
    return points, False


__all__ = ["run_job", "run_jobs"]
