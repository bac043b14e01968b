"""The work of `stickslip continue`: one continuation per law and parameter set, and the sweeps beside them.

A `Task` is one continuation (`run_task`, a pure function of it: a Dask task), `compute` runs a
list of them in this process or on the sweeps' Dask cluster (`stickslip.app.sweep.cluster.dask_client`)
and the brute-force up and down sweeps over the same speeds (`stickslip.app.sweep.cluster.run_sweep`,
coarse and quick); a `Run` holds what came back, for the outputs (`continuation.outputs`,
`continue_rrd`); `warm_up` compiles a task's kernels ahead of it. The continuation itself is the model's
(`stickslip.model.cycles.continuation.cycles.continue_cycles`), imported when a task runs.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from stickslip.model.integration.tolerances import SHOOTING_ATOL, SHOOTING_RTOL
from stickslip.model.systems.layout import N_STATE

if TYPE_CHECKING:
    from stickslip.model.cycles.continuation.diagram import CyclePoint, Diagram
    from stickslip.model.description.params import Params
    from stickslip.model.ensemble.sweep_result import SweepResult

#: The overlaid brute-force sweeps: this many speeds over the range, up and down, each speed run
#: SWEEP_T_TRANSIENT then SWEEP_T_RECORD time units (the sweep's own defaults are 150 and 100), v
#: ramped from the previous speed over the first SWEEP_T_RAMP (quasi-static: a jump of v loses the
#: cycle below the fold, docs/continuation.md).
SWEEP_POINTS, SWEEP_T_TRANSIENT, SWEEP_T_RECORD, SWEEP_T_RAMP = 21, 100.0, 50.0, 50.0


@dataclass(frozen=True)
class Task:
    """One continuation: a law at one parameter set (``value`` of ``--param``'s key, or None)."""

    params: Params
    law: str
    value: float | None
    v_min: float
    v_max: float
    start: str
    max_points: int
    integrator: str = "rk4"  # the flow the shooting closes (`period_map.make_period_map`)
    rtol: float = SHOOTING_RTOL
    atol: float = SHOOTING_ATOL


@dataclass(frozen=True)
class Run:
    """What `stickslip continue` computed: the tasks' diagrams (in task order) and the sweeps."""

    base: Params
    tasks: tuple[Task, ...]
    diagrams: tuple[Diagram, ...]
    param_key: str | None = None
    sweeps: SweepResult | None = None


def warm_up(task: Task) -> None:
    """Compile (or load from numba's cache) the kernels a continuation of ``task`` runs, with a few
    steps each: the ensemble lanes the period map and the symmetric runs take (vector and narrow;
    the law is a run-time argument, so one task warms every law) and the reduced model's chunk, row
    and right-hand side (`model.integration.warmup`), and an adaptive pair's kernel where the task
    shoots on the event-driven flow. ``continue --nice`` lowers the priority after
    this, so a cold cache is compiled at the priority the command was started with."""

    from stickslip.model.cycles.continuation.period_map import frozen_par, make_period_map
    from stickslip.model.ensemble.lanes import run_lanes
    from stickslip.model.integration.warmup import warm_up as warm_up_model

    params = task.params.with_(friction=task.law, decel=0.0, model="reduced")
    warm_up_model(params)
    for narrow in (False, True):
        run_lanes(np.zeros((1, N_STATE)), frozen_par(params, task.v_min)[None], params.dt, 0, 2,
                  narrow=narrow, threads=1)  # fmt: skip
    if task.integrator != "rk4":  # the adaptive pair's kernel (a few steps)
        pmap = make_period_map(params, task.integrator, task.rtol, task.atol)
        pmap.full(np.zeros((1, N_STATE)), 2 * params.dt, np.array([task.v_min]))


def run_task(task: Task, progress: Callable[[CyclePoint], None] | None = None) -> Diagram:
    """One continuation (a Dask task: a pure function of ``task``)."""
    from stickslip.model.cycles.continuation.cycles import continue_cycles

    return continue_cycles(
        task.params, v_min=task.v_min, v_max=task.v_max, law=task.law, start=task.start,
        max_points=task.max_points, progress=progress, integrator=task.integrator, rtol=task.rtol,
        atol=task.atol,
    )  # fmt: skip


def compute(
    base: Params,
    key: str | None,
    tasks: Sequence[Task],
    executor: str = "serial",
    sweep_points: int = SWEEP_POINTS,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[Task, CyclePoint], None] | None = None,
) -> Run:
    """Every task's diagram (serial: here, with ``progress`` per point; dask: one task each) and,
    unless ``sweep_points`` is 0, the up and down sweeps over the same speeds."""
    if executor == "serial":
        diagrams = [run_task(t, _per_point(progress, t)) for t in tasks]
        sweeps = _sweeps(base, key, tasks, sweep_points, "prange") if sweep_points else None
    else:
        from stickslip.app.sweep.cluster import RETRIES, dask_client

        with dask_client(workers, scheduler) as client:
            futures = client.map(run_task, list(tasks), pure=False, retries=RETRIES)
            try:
                sweeps = _sweeps(base, key, tasks, sweep_points, "dask", client) if sweep_points else None
                diagrams = _gather(futures)
            except KeyboardInterrupt:  # SIGTERM, Ctrl-C: nothing is half-written, the cluster stops
                client.cancel(futures)
                raise
    return Run(base, tuple(tasks), tuple(diagrams), key, sweeps)


def _gather(futures: list[Any]) -> list[Diagram]:
    """The futures' results in their order, waited for one by one (`as_completed`, as the sweeps do):
    `Client.gather` interrupted leaves its inner waits failing with AllExit, which asyncio prints as
    "Task exception was never retrieved" tracebacks, one per task."""
    from dask.distributed import as_completed

    done = {f.key: res for f, res in as_completed(futures, with_results=True)}
    return [done[f.key] for f in futures]


def _per_point(
    progress: Callable[[Task, CyclePoint], None] | None, task: Task
) -> Callable[[CyclePoint], None] | None:
    if progress is None:
        return None
    return lambda point: progress(task, point)


def _sweeps(base: Params, key: str | None, tasks: Sequence[Task], n: int, executor: str, client: Any = None):
    """The brute-force up and down sweeps (both) over the continuation's speeds, coarse and quick,
    v ramped between speeds."""

    from stickslip.app.sweep.cluster import run_sweep
    from stickslip.model.ensemble.sweep import SweepSpec

    v_min, v_max = tasks[0].v_min, tasks[0].v_max
    values = tuple(sorted({t.value for t in tasks if t.value is not None}))
    spec = SweepSpec(
        base, tuple(float(v) for v in np.linspace(v_max, v_min, n)), "both",
        param_key=key, param_values=values, t_transient=SWEEP_T_TRANSIENT, t_record=SWEEP_T_RECORD,
        t_ramp=SWEEP_T_RAMP,
    )  # fmt: skip
    return run_sweep(spec, executor, client=client)


__all__ = ["SWEEP_POINTS", "Run", "Task", "compute", "run_task"]
