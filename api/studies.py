"""The studies behind `import stickslip` that are more than one model call: the eigenvalues at a
speed, a speed sweep (in this process or on Dask), a run recorded to Rerun, and a recording
checked (docs/api.md). Each is the function the command line calls, with Python arguments."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from distributed import Client

    from stickslip.model.analysis.stability import Equilibrium
    from stickslip.model.description.params import Params
    from stickslip.model.ensemble.sweep_result import SweepResult
    from stickslip.model.integration.simulate import Result


def eig(params: Params | None = None, v: float | None = None) -> Equilibrium:
    """The relative equilibrium at speed ``v`` (default params.v) with its complex eigenvalues and
    eigenvectors (Section 2.2: the Jacobian of Eqs. 4 and 9 at steady sliding). ``.eigenvalues``
    are in the paper's dimensionless rates (imaginary part / 2π: cycles per time unit)."""
    from stickslip.model.analysis import stability
    from stickslip.model.description.params import Params

    return stability.analyse(Params() if params is None else params, v)


def sweep(
    params: Params | None = None,
    speeds: Iterable[float] = (2.0, 1.5, 1.0, 0.5),
    direction: str = "down",
    *,
    param: str | None = None,
    values: Iterable[float] = (),
    t_transient: float | None = None,
    t_record: float | None = None,
    t_ramp: float = 0.0,
    executor: str = "serial",
    workers: int | None = None,
    scheduler: str | None = None,
    client: Client | None = None,
) -> SweepResult:
    """Fig. 8 at scale: settle and record each speed (``direction`` "down" / "up" chains, each
    speed starting from the last one's state, or "independent" / "both"), optionally over a
    second parameter ``param`` = each of ``values`` (a 2-D map). ``executor``: "serial", "prange"
    (all cores) or "dask" (a local cluster of ``workers``, a running ``scheduler`` tcp://HOST:PORT,
    or a ``client`` of your own). Bad input is a ParamError naming the argument."""
    from stickslip.app.sweep.cluster import run_sweep
    from stickslip.model.description.params import Params
    from stickslip.model.ensemble.sweep import T_RECORD, T_TRANSIENT, SweepSpec

    spec = SweepSpec(
        base=Params() if params is None else params,
        speeds=tuple(float(v) for v in speeds),
        direction=direction,
        param_key=param,
        param_values=tuple(float(x) for x in values),
        t_transient=T_TRANSIENT if t_transient is None else t_transient,
        t_record=T_RECORD if t_record is None else t_record,
        t_ramp=t_ramp,
    )
    return run_sweep(spec, executor, workers=workers, scheduler=scheduler, client=client)


def record(
    path: str | Path,
    params: Params | None = None,
    t_end: float | None = None,
    *,
    sample_every: int = 100,
    properties: Mapping[str, object] | None = None,
) -> Result:
    """Run ``params`` to ``t_end`` (default params.t_end) and write it to the Rerun recording at
    ``path`` (what `stickslip run --out` writes: open it with `rerun FILE`, check it with
    `check`). Returns the run, its trace in memory too."""
    from stickslip.app.paths import check_output_path
    from stickslip.app.recording.recorder import RerunLogger
    from stickslip.model.description.params import Params
    from stickslip.model.integration.simulate import simulate

    params = Params() if params is None else params
    out = check_output_path(path, suffix=".rrd", flag="path")
    logger = RerunLogger(out, properties={"command": "stickslip.record", **(properties or {})})
    return simulate(params, t_end, observers=(logger,), sample_every=sample_every)


def check(path: str | Path, transient: float | None = None) -> dict[str, object]:
    """What `stickslip check FILE --json` reports of a recording: ``status`` (ok, blowup,
    interrupted, cut-off), ``complete``, and the ``regime`` recomputed from the file's own scalars
    after the first ``transient`` fraction (default 0.5), with the stick fraction, dominant
    frequency and amplitude. An unreadable file raises a one-line RecordingError."""
    from stickslip.app.check_command import TRANSIENT, check_summary

    return check_summary(path, TRANSIENT if transient is None else transient)
