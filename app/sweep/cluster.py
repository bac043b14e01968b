"""Where a sweep's jobs run: in this process (serial, prange) or on a Dask cluster, and its lifecycle.

The model splits a sweep into jobs and runs one (`stickslip.model.ensemble.sweep`); this module
decides where they run. `run_sweep` is the one entry: ``serial`` and ``prange`` run the jobs here
(one thread, or all cores through numba), ``dask`` hands them to a cluster, one job per task.
`dask_client` owns the cluster's lifecycle: it connects to a running scheduler, or starts a local
cluster of worker processes, and shuts down whatever it started, also on Ctrl-C or SIGTERM. Jobs are
pure, so a worker that dies loses nothing (the scheduler runs its jobs again elsewhere) and every
executor returns the same numbers. Dask is imported only when a sweep uses it. `executor_from_args`
is the one executor factory of the command line (sweep and continue).
"""

from __future__ import annotations

import argparse
import os
import time
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any
from urllib.parse import urlsplit

from stickslip.app.options import CliError
from stickslip.model.ensemble.runs import run_job, run_jobs
from stickslip.model.ensemble.sweep import (
    Job,
    PointResult,
    SweepSpec,
    default_chunk_lanes,
    make_jobs,
)
from stickslip.model.ensemble.sweep_result import SweepResult, linear_critical_speeds

if TYPE_CHECKING:
    from dask.distributed import Client

EXECUTORS = ("serial", "prange", "dask")
#: Lanes per job in this process: prange takes the whole sweep in one call, serial a chunk at a time.
IN_PROCESS_CHUNK_LANES = {"prange": 1 << 30, "serial": 64}
#: Times the scheduler runs a job again after its worker died.
RETRIES = 2

Progress = Callable[[int, int], None]


def run_sweep(
    spec: SweepSpec,
    executor: str = "prange",
    workers: int | None = None,
    scheduler: str | None = None,
    client: Client | None = None,
    chunk_lanes: int | None = None,
    progress: Progress | None = None,
) -> SweepResult:
    """Run a sweep: ``serial`` (one thread), ``prange`` (all cores) or ``dask`` (cluster).

    ``progress(done, total)`` hears run-steps done. For Dask, pass ``client``, or
    ``scheduler`` (tcp://HOST:PORT of a running cluster), or neither for a local
    cluster of ``workers`` processes (default: one per core). Interrupted (Ctrl-C, or
    SIGTERM raised as KeyboardInterrupt), it stops the work and returns the finished
    points with ``partial`` set.
    """
    wall0 = time.perf_counter()
    if executor in ("serial", "prange"):
        jobs = make_jobs(spec, IN_PROCESS_CHUNK_LANES[executor] if chunk_lanes is None else chunk_lanes)
        points, partial = run_jobs(jobs, threads=1 if executor == "serial" else None, progress=progress)
    elif executor == "dask":
        with dask_client(workers, scheduler, client) as dask:
            jobs, points, partial = run_on_dask(dask, spec, chunk_lanes, progress)
    else:
        raise ValueError(f"executor must be {', '.join(EXECUTORS)}, not {executor!r}")
    linear = linear_critical_speeds(spec)
    wall = time.perf_counter() - wall0
    return SweepResult(spec, points, linear, executor, wall, len(jobs), partial=partial)


@contextmanager
def dask_client(
    workers: int | None = None, scheduler: str | None = None, client: Client | None = None
) -> Iterator[Client]:
    """A Dask client: ``client`` itself, or one to ``scheduler``, or to a new local cluster.

    The local cluster has ``workers`` single-threaded worker processes (default: one per core). What
    this opens it closes on the way out, however the block ends (an interrupt during start-up too).
    """
    if client is not None:
        yield client
        return
    from dask.distributed import Client, LocalCluster

    own_cluster: Any = None
    own_client: Any = None
    try:
        if scheduler:
            own_client = Client(scheduler)
        else:
            n = workers or os.cpu_count() or 1
            with warnings.catch_warnings():
                # without a dashboard the scheduler still serves HTTP (health, metrics) on :8787, and
                # where another cluster holds it (two sweeps at once) distributed warns on stderr that
                # it took another port: nothing this command uses, and not one line
                warnings.filterwarnings("ignore", message="Port .* is already in use", category=UserWarning)
                own_cluster = LocalCluster(
                    n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None
                )
            own_client = Client(own_cluster)
        yield own_client
    finally:
        if own_client is not None:
            own_client.close()
        if own_cluster is not None:
            own_cluster.close()


def run_on_dask(
    client: Client, spec: SweepSpec, chunk_lanes: int | None = None, progress: Progress | None = None
) -> tuple[list[Job], list[PointResult], bool]:
    """Submit the sweep's jobs to ``client``: (jobs, their points in job order, partial).

    Jobs are sized for the cluster's workers (`default_chunk_lanes`) unless ``chunk_lanes`` says.
    Interrupted, it cancels what is still running and keeps the jobs already back.
    """
    from dask.distributed import as_completed

    n_workers = max(1, len(client.scheduler_info()["workers"]))
    jobs = make_jobs(spec, chunk_lanes or default_chunk_lanes(spec, n_workers))
    futures = client.map(run_job, jobs, pure=False, retries=RETRIES)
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
    except KeyboardInterrupt:  # keep the finished jobs; dask_client stops the workers it started
        client.cancel(futures)
        partial = True
    points = [p for i in range(len(jobs)) if i in results for p in results[i]]
    return jobs, points, partial


__all__ = [
    "EXECUTORS",
    "WORKERS_PER_CORE",
    "check_workers",
    "dask_client",
    "executor_from_args",
    "run_on_dask",
    "run_sweep",
]


#: Dask's log level for the sweep's processes unless DASK_LOGGING__DISTRIBUTED says otherwise: its
#: warnings and a stopping worker's tracebacks are noise to the one-line messages of a sweep or a
#: continuation.
DASK_LOG_LEVEL = "critical"
#: A local Dask cluster of more than this many workers per core only competes for the cores.
WORKERS_PER_CORE = 4


def executor_from_args(args: argparse.Namespace, default: str) -> str:
    """The executor the options ask for (``default`` where --executor is not given); --scheduler
    or --workers without Dask is a CliError, as is --workers beyond WORKERS_PER_CORE per core."""
    executor = args.executor or default
    if executor != "dask":
        here = "runs in this process"
        if executor == "prange":
            here += " (prange on every core; NUMBA_NUM_THREADS limits it)"
        if args.scheduler:
            raise CliError(
                f"--scheduler {args.scheduler} needs --executor dask: --executor {executor} {here}"
            )
        if args.workers is not None:
            raise CliError(
                f"--workers needs --executor dask: --workers {args.workers} sizes a local Dask cluster, "
                f"and --executor {executor} {here}"
            )
    check_workers(args.workers)
    check_scheduler(args.scheduler)
    return executor


#: The transports a Dask scheduler address may name (distributed's comm backends with a host and port).
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss")


def check_scheduler(address: str | None) -> None:
    """--scheduler is SCHEME://HOST:PORT (SCHEDULER_SCHEMES, port in [1, 65535]), else a CliError:
    distributed's own parser raises a ValueError traceback, and only once the work has started."""
    if address is None:
        return

    try:
        url = urlsplit(address)
        port = url.port
    except ValueError:
        port, url = None, None
    if (
        url is None
        or url.scheme not in SCHEDULER_SCHEMES
        or not url.hostname
        or any(c.isspace() for c in address)
        or port is None
        or not 1 <= port <= 65535
        or url.path not in ("", "/")
    ):
        raise CliError(
            f"--scheduler {address!r}: must be SCHEME://HOST:PORT with SCHEME one of "
            f"{', '.join(SCHEDULER_SCHEMES)} and PORT in [1, 65535] (e.g. tcp://127.0.0.1:8786)"
        )


def check_workers(workers: int | None) -> None:
    """--workers within [1, WORKERS_PER_CORE per core] (None: not given), else a CliError."""
    cores = os.cpu_count() or 1
    if workers is not None and not 1 <= workers <= WORKERS_PER_CORE * cores:
        raise CliError(
            f"--workers {workers}: must be in [1, {WORKERS_PER_CORE * cores}] "
            f"({WORKERS_PER_CORE} per core of this machine's {cores})"
        )
