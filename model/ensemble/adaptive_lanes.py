"""Sweep lanes on an adaptive pair: each lane one event-driven run, its summary the RK4 lanes'.

A lane of a sweep whose `SweepSpec.integrator` is ``dopri5`` or ``dop853`` runs through the
event-driven kernel of `integration.adaptive` (`AdaptiveStepper`, the stick law's switches located
on the pair's dense output): the transient without rows, then the record window with a row every
ROW_DT from the dense output. Its measures are those of the vector RK4 lanes (`summary.LaneSummary`,
same fields and meanings, so the table, Fig. 8 and `SweepResult` do not change shape), taken between
the rows by the cubic Hermite through x_u and x_u' (`summarize_rows`):

* the Fig. 8 samples are x_u where x_u' = 0 (the Hermite's stationary point, by bisection), with
  their times and +1 at a maximum, -1 at a minimum; the last RING of the window are kept;
* x_min, x_max and the amplitude are over the rows and those extremes, over the window and each half
  (the growth rate ln(A2 / A1) / (T / 2)); the stick fraction is pad u's stuck rows over all rows;
* the dominant frequency is 1 / the mean period of x_u's downward crossings of its mid-level
  (`integration.sections.crossings`), one per cycle counted as `summary.cycle_frequency` counts
  (a maximum above the mid-level after a minimum below it), over the cycles of the last RING
  samples as the RK4 lanes take it (a point that settles late in the window reports its cycle).

The lanes are independent runs: `run_chains` runs them one after the other, or on a pool of threads
(the kernel releases the GIL). A point whose run fails (non-finite, step underflow, chatter) is
reported as a blow-up at the time it stopped, as a vector lane is.
"""

from __future__ import annotations

import math
import queue
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING

import numpy as np
from numba import get_num_threads

from stickslip.model.analysis.regime import STEADY_AMPLITUDE, Regime
from stickslip.model.ensemble.points import PointResult, SweepInterrupted
from stickslip.model.ensemble.summary import RING, LaneSummary, cycle_maxima, regime_of
from stickslip.model.integration.adaptive import AdaptiveStepper
from stickslip.model.integration.sections import crossings
from stickslip.model.systems.build import build
from stickslip.model.systems.layout import CH, IX, N_DOF
from stickslip.model.systems.reduced import pack
from stickslip.model.systems.states import initial_state

if TYPE_CHECKING:
    from stickslip.model.ensemble.sweep import Job, Lane, SweepSpec

#: Spacing of the record window's rows from the dense output: the cubic Hermite between rows is good
#: to ~ROW_DT^4 |x''''| / 384 (the extremes and crossings fall in slip, away from the switches).
ROW_DT = 1e-3
#: Time per kernel call while recording (keeps the rows of one call small).
CHUNK_T = 10.0
#: Halvings of a row interval when an extreme is located on the Hermite: far below rounding.
BISECTIONS = 60
_T, _X, _XD, _STICK = CH["t"], CH["x_u"], CH["xd_u"], CH["stick_u"]


def _hermite(theta: np.ndarray, x0, x1, m0, m1) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The cubic Hermite through (x0, slope m0) at 0 and (x1, m1) at 1 (slopes per unit theta)."""
    t2, t3 = theta * theta, theta * theta * theta
    return (2 * t3 - 3 * t2 + 1) * x0 + (t3 - 2 * t2 + theta) * m0 + (3 * t2 - 2 * t3) * x1 + (t3 - t2) * m1


def _hermite_slope(theta: np.ndarray, x0, x1, m0, m1) -> np.ndarray:  # type: ignore[no-untyped-def]
    """d/dtheta of `_hermite`."""
    t2 = theta * theta
    return (6 * t2 - 6 * theta) * (x0 - x1) + (3 * t2 - 4 * theta + 1) * m0 + (3 * t2 - 2 * theta) * m1


def extremes(t: np.ndarray, x: np.ndarray, xd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, t, kind) where x' changes sign between rows: the cubic Hermite's stationary point in each
    such interval (bisection on its slope); kind +1 at a maximum, -1 at a minimum. Time ordered."""
    i = np.flatnonzero(((xd[:-1] > 0.0) & (xd[1:] <= 0.0)) | ((xd[:-1] < 0.0) & (xd[1:] >= 0.0)))
    h = t[i + 1] - t[i]
    x0, x1, m0, m1 = x[i], x[i + 1], h * xd[i], h * xd[i + 1]
    up = m0 > 0.0  # a maximum: the slope goes from + to -
    lo, hi = np.zeros(i.size), np.ones(i.size)
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        before = (_hermite_slope(mid, x0, x1, m0, m1) > 0.0) == up
        lo, hi = np.where(before, mid, lo), np.where(before, hi, mid)
    theta = 0.5 * (lo + hi)
    return _hermite(theta, x0, x1, m0, m1), t[i] + theta * h, np.where(up, 1.0, -1.0)


def cycle_crossings(t: np.ndarray, x: np.ndarray, xd: np.ndarray, ext: tuple[np.ndarray, ...],
                    mid: float) -> np.ndarray:  # fmt: skip
    """The downward crossing of ``mid`` after each cycle's maximum (a maximum above ``mid`` after a
    minimum below it, `summary.cycle_maxima`): one time per cycle."""
    peaks = cycle_maxima(ext[0], ext[1], ext[2], mid)
    down = crossings(t, x, xd, mid, -1)
    if not peaks or down.size == 0:
        return np.empty(0)
    k = np.searchsorted(down, np.array(peaks))
    return down[k[k < down.size]]


Fig8 = tuple[np.ndarray, np.ndarray, np.ndarray]  # x_u at x_u' = 0, its times, +1 / -1 (max / min)


def summarize_rows(t: np.ndarray, x: np.ndarray, xd: np.ndarray, stick: np.ndarray,
                   t_mid: float) -> tuple[LaneSummary, Fig8]:  # fmt: skip
    """`LaneSummary` of a record window's rows (t, x_u, x_u', pad u's stick flag; the first row is
    the window's start and carries no stick flag) and its last RING Fig. 8 samples (x, t, kind)."""
    ext = extremes(t, x, xd)
    xe, te, _ = ext
    first_rows, first_ext = t[1:] <= t_mid, te <= t_mid

    def span(rows: np.ndarray, ex: np.ndarray) -> tuple[float, float]:
        vals = np.concatenate([x[1:][rows], xe[ex]])
        return (float(vals.min()), float(vals.max())) if vals.size else (math.inf, -math.inf)

    x_min, x_max = span(np.ones(t.size - 1, bool), np.ones(xe.size, bool))
    lo1, hi1 = span(first_rows, first_ext)
    lo2, hi2 = span(~first_rows, ~first_ext)
    amp, amp1, amp2 = 0.5 * (x_max - x_min), 0.5 * (hi1 - lo1), 0.5 * (hi2 - lo2)
    frac = float(np.mean(stick)) if stick.size else 0.0
    growth = math.nan
    if math.isfinite(amp1) and math.isfinite(amp2) and amp1 > 0.0 and amp2 > 0.0:
        growth = math.log(amp2 / amp1) / (t[-1] - t_mid)
    keep = slice(max(0, xe.size - RING), xe.size)
    ring = (ext[0][keep], ext[1][keep], ext[2][keep])
    hz = 0.0
    if amp > STEADY_AMPLITUDE:  # over the cycles of the ring, as the RK4 lanes (a late settling too)
        c = cycle_crossings(t, x, xd, ring, 0.5 * (x_max + x_min))
        if c.size >= 3:
            hz = (c.size - 1) / (c[-1] - c[0])
    summary = LaneSummary(regime_of(amp, frac, amp1, amp2), amp, frac, hz, growth, x_min, x_max, math.nan)
    return summary, ring


def failed(t_fail: float) -> tuple[LaneSummary, Fig8]:
    """A lane whose run stopped at t_fail: a blow-up, as `summary.summarize_lanes` reports one."""
    nan, none = math.nan, np.empty(0)
    return LaneSummary(Regime.BLOWUP, nan, nan, 0.0, nan, nan, nan, t_fail), (none, none, none)


def run_point(stepper: AdaptiveStepper, state: np.ndarray, par: np.ndarray, friction: str, t_transient: float,
              t_record: float) -> tuple[LaneSummary, Fig8]:  # fmt: skip
    """One point from t = 0: ``state`` (updated in place) through the transient without rows, then the
    record window with rows every ROW_DT; its summary and Fig. 8 samples (`summarize_rows`)."""
    t_end = t_transient + t_record
    _, _, status, t = stepper.run(state, par, friction, 0.0, t_transient, np.empty(0))
    if status:
        return failed(t)
    n_rows = max(2, round(t_record / ROW_DT))
    grid = t_transient + t_record * np.arange(n_rows + 1) / n_rows
    parts = [np.array([[t_transient, state[IX], state[N_DOF + IX], 0.0]])]
    k = 1
    while k <= n_rows:
        t_hi = min(t_end, grid[k] + CHUNK_T)
        stop = max(k + 1, min(n_rows + 1, int(np.searchsorted(grid, t_hi, side="right"))))
        rows, _, status, t_reached = stepper.run(state, par, friction, t, grid[stop - 1], grid[k:stop])
        if status:
            return failed(t_reached)
        parts.append(rows[:, [_T, _X, _XD, _STICK]])
        t, k = t_reached, stop
    r = np.concatenate(parts)
    return summarize_rows(r[:, 0], r[:, 1], r[:, 2], r[1:, 3], t_transient + 0.5 * t_record)


def run_lane(
    spec: SweepSpec,
    lane: Lane,
    out: list[PointResult],
    progress: Callable[[int], None] | None = None,
    stop: threading.Event | None = None,
) -> None:
    """A lane's points (one independent point, or a chain of speeds) on ``spec.integrator``, appended
    to ``out`` as each finishes, as the RK4 path runs them (`runs._run_segments`): at each speed after
    a chain's first, the ramp from the previous speed (`SweepSpec.n_ramp` steps of dt), then the rest
    of the transient and the record, the contact position sigma carried (mod L). ``progress(run_steps)``
    hears each point finished; ``stop`` set ends the lane before its next point."""
    dt, length = spec.base.dt, spec.base.l
    first = spec.point(lane.speeds[0], lane.value)
    state, sigma = initial_state(first), 0.0
    stepper = AdaptiveStepper(build(first), spec.integrator, spec.rtol, spec.atol)
    friction = first.friction
    steps_per_seg = spec.n_transient + spec.n_record
    for k, v in enumerate(lane.speeds):
        if stop is not None and stop.is_set():
            return
        point = spec.point(v, lane.value)
        n_ramp = spec.n_ramp if k > 0 else 0
        status, t_fail = 0, math.nan
        if n_ramp:
            v0, t_ramp = lane.speeds[k - 1], n_ramp * dt
            stepper.reset_modes()
            ramp = pack(point, v0=v0, decel=(v - v0) / t_ramp, sigma_ref=sigma)
            _, _, status, t_fail = stepper.run(state, ramp, friction, 0.0, t_ramp, np.empty(0))
            sigma = math.fmod(sigma + 0.5 * (v0 + v) * t_ramp, length)
        if status:
            s, fig8 = failed(t_fail)
        else:
            stepper.reset_modes()
            par = pack(point, v0=v, decel=0.0, sigma_ref=sigma)
            s, fig8 = run_point(
                stepper, state, par, friction, (spec.n_transient - n_ramp) * dt, spec.n_record * dt
            )
        out.append(
            PointResult(
                lane.direction, v, lane.value, k, s.regime, s.amplitude, s.stick_fraction, s.dominant_hz,
                s.growth_rate, s.x_min, s.x_max, s.fail_time, fig8[0], state.copy(),
            )
        )  # fmt: skip
        if progress is not None:
            progress(steps_per_seg)
        if s.regime == Regime.BLOWUP:  # a chain cannot go on from a failed state
            return
        sigma = math.fmod(sigma + v * (steps_per_seg - n_ramp) * dt, length)


def run_chains(
    job: Job, threads: int | None = 1, progress: Callable[[int], None] | None = None
) -> list[PointResult]:
    """`runs.run_job` on an adaptive pair: the job's lanes, each its own run (`run_lane`), one after
    the other (``threads`` 1) or on a pool of that many threads (None: numba's thread count; the
    kernel releases the GIL), the points in the RK4 path's order (speed step, then lane).
    ``progress(done)`` hears run-steps (of dt) done.

    Interrupted, it raises `sweep.SweepInterrupted` with the points finished (a lane's current point
    is finished first, on the pool).
    """
    lanes = job.lanes
    workers = 1 if threads == 1 else (get_num_threads() if threads is None else threads)
    workers = max(1, min(workers, len(lanes)))
    results: list[list[PointResult]] = [[] for _ in lanes]
    done = [0]

    def tell(steps: int) -> None:
        done[0] += steps
        if progress is not None:
            progress(done[0])

    try:
        if workers == 1:
            for lane, out in zip(lanes, results, strict=True):
                run_lane(job.spec, lane, out, tell)
        else:
            _on_pool(job.spec, lanes, results, workers, tell)
    except KeyboardInterrupt as exc:
        raise SweepInterrupted(_ordered(results)) from exc
    return _ordered(results)


def _on_pool(spec: SweepSpec, lanes: Sequence[Lane], results: list[list[PointResult]], workers: int,
             tell: Callable[[int], None]) -> None:  # fmt: skip
    """The lanes on a pool of ``workers`` threads; progress is told from this (the main) thread.
    Interrupted, the lanes stop after their current point and the interrupt goes on."""
    heard: queue.Queue[int] = queue.Queue()
    stop = threading.Event()
    with ThreadPoolExecutor(workers) as pool:
        futures = [pool.submit(run_lane, spec, lane, out, heard.put, stop)
                   for lane, out in zip(lanes, results, strict=True)]  # fmt: skip
        try:
            while not all(f.done() for f in futures) or not heard.empty():
                try:
                    tell(heard.get(timeout=0.1))
                except queue.Empty:
                    pass
        except KeyboardInterrupt:
            stop.set()
            raise
        for f in futures:
            f.result()  # a lane's own error goes on here


def _ordered(per_lane: Sequence[list[PointResult]]) -> list[PointResult]:
    """The points of the lanes in the RK4 path's order: by speed step, then by lane."""
    depth = max((len(r) for r in per_lane), default=0)
    return [r[k] for k in range(depth) for r in per_lane if k < len(r)]


__all__ = [
    "ROW_DT",
    "extremes",
    "run_chains",
    "run_lane",
    "run_point",
    "summarize_rows",
]
