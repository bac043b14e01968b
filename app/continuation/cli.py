"""`stickslip continue`: the stick-slip cycles followed in v, stable and unstable, and their special points.

This module is the command line of a continuation: it registers the options, checks them (one line
naming the flag and its allowed range), runs one continuation per friction law and per value of
``--param`` (`stickslip.model.cycles.continuation.cycles.continue_cycles`; in this process, or as
Dask tasks on the sweeps' cluster, `stickslip.app.sweep.cluster.dask_client`), runs the brute-force up and
down sweeps that the figure overlays (`stickslip.app.sweep.cluster.run_sweep`, coarse and quick unless
asked), and hands the diagrams to `stickslip.app.continuation.outputs` (JSON, PNG, text) and
`stickslip.app.continuation.rrd` (the recording). The model is imported inside the functions, so the
command line starts fast (a module missing from the install fails loudly when the command runs).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from stickslip.app.continuation.run import (
    SWEEP_POINTS,
    SWEEP_T_RECORD,
    SWEEP_T_TRANSIENT,
    Task,
    compute,
    warm_up,
)
from stickslip.app.options import (
    CliError,
    Integration,
    add_integrator_options,
    check_step,
    integration_from_args,
    params_from_args,
    parse_param,
)
from stickslip.app.paths import check_output_path, check_outputs, whole, writing
from stickslip.app.signals import Interrupts
from stickslip.model.cycles.continuation.ranges import HOPF_BRACKET, LAW_INTEGRATOR
from stickslip.model.description.params import SPECS
from stickslip.model.integration.tolerances import SHOOTING_ATOL, SHOOTING_RTOL, SHOOTING_RTOL_MAX

if TYPE_CHECKING:
    from stickslip.model.cycles.continuation.diagram import CyclePoint
    from stickslip.model.description.params import Params

LAWS = ("tanh", "stick")
STARTS = ("hopf", "simulation", "both")
#: The speed range followed by default, and the most points a branch may take.
V_RANGE = (0.5, 3.0)
MAX_POINTS, MAX_POINTS_LIMIT = 200, 10_000
#: The fewest points a continuation takes (`continue_cycles` refuses fewer).
MAX_POINTS_MIN = 2
#: The lowest --v LO: `hopf_point` brackets the critical speed (or the range's middle) by
#: ±HOPF_BRACKET, and the relative equilibrium it linearises about exists only for v > 0.
V_LO_MIN = HOPF_BRACKET
#: The largest --nice (the lowest CPU priority).
MAX_NICE = 19
OUTPUTS = (("png", (".png",)), ("out", (".rrd",)))


def register(
    sub: argparse._SubParsersAction, add_param_options: Callable[[argparse.ArgumentParser], None]
) -> None:
    p = sub.add_parser(
        "continue",
        help="continuation of the stick-slip cycles in v: stable and unstable branches, Hopf, grazing, fold",
        description=__doc__.splitlines()[0],
    )
    add_param_options(p)
    p.add_argument(
        "--v", default=f"{V_RANGE[0]:g}:{V_RANGE[1]:g}", metavar="LO:HI",
        help=f"the speeds followed (default {V_RANGE[0]:g}:{V_RANGE[1]:g})",
    )  # fmt: skip
    p.add_argument(
        "--law", choices=(*LAWS, "both"), default="tanh",
        help="friction law of the shooting: tanh (smooth), stick (the switch law) or both, drawn together",
    )  # fmt: skip
    p.add_argument(
        "--start", choices=STARTS, default="both",
        help="where the branches start: the Hopf point, a cycle found by simulation, or both",
    )  # fmt: skip
    p.add_argument(
        "--max-points", type=int, default=MAX_POINTS, metavar="N",
        help=f"most points per continuation (default {MAX_POINTS})",
    )  # fmt: skip
    p.add_argument(
        "--param", metavar="KEY=LO:HI:N",
        help="one continuation per value of a parameter (e.g. delta=10:20:6); the hysteresis width over it",
    )  # fmt: skip
    p.add_argument(
        "--sweeps", type=int, default=SWEEP_POINTS, metavar="N",
        help=f"speeds of the brute-force up and down sweeps overlaid on the figure (default {SWEEP_POINTS}, "
        f"{SWEEP_T_TRANSIENT:g} + {SWEEP_T_RECORD:g} time units each; 0: none)",
    )  # fmt: skip
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, help="local Dask cluster of N worker processes")
    where.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask cluster, tcp://HOST:PORT")
    p.add_argument(
        "--executor", choices=("dask", "serial"), default=None,
        help="dask (the default with --param: one task per continuation) or serial (this process; the "
        "default without --param)",
    )  # fmt: skip
    p.add_argument(
        "--json", nargs="?", const="-", default=None, metavar="FILE.json",
        help="the diagram as one JSON object (docs/continuation.md): printed, or written to FILE.json",
    )  # fmt: skip
    add_integrator_options(
        p, rtol=SHOOTING_RTOL, atol=SHOOTING_ATOL, default=None, rtol_max=SHOOTING_RTOL_MAX,
        where=": the flow the shooting closes (rk4: the stepped map at dt = T / n; an adaptive pair: the "
        "event-driven flow, the monodromy's differences across located switches; rtol at most "
        f"{SHOOTING_RTOL_MAX:g}); default: "
        + ", ".join(f"{v} for the {k} law" for k, v in LAW_INTEGRATOR.items()),
    )  # fmt: skip
    p.add_argument(
        "--png", metavar="FILE.png", help="the bifurcation diagram (and the hysteresis width with --param)"
    )
    p.add_argument("--out", metavar="FILE.rrd", help="Rerun recording of the branches and of cycles on them")
    p.add_argument(
        "--nice", type=int, default=0, metavar="N",
        help="compile the kernels first, then lower this process's CPU priority by N (0 to 19; the live "
        "page's background diagram: 19) for the continuation itself",
    )  # fmt: skip
    p.add_argument(
        "--progress", action="store_true", help="a line per point on stderr even when it is not a terminal"
    )
    p.set_defaults(func=cmd_continue)


def parse_speeds(text: str) -> tuple[float, float]:
    """--v LO:HI with 0 < LO < HI <= the largest v a parameter set takes."""

    hi_max = float(SPECS["v"].hi)
    try:
        lo, hi = (float(x) for x in text.split(":"))
    except ValueError:
        raise CliError(f"--v {text!r} is malformed: use LO:HI (e.g. 0.5:3)") from None
    if not V_LO_MIN <= lo < hi <= hi_max:
        raise CliError(
            f"--v {text}: must be LO:HI with {V_LO_MIN:g} <= LO < HI <= {hi_max:g} (the Hopf search looks "
            f"{V_LO_MIN:g} either side of the range's critical speed, and needs a sliding disc, v > 0, there)"
        )
    return lo, hi


def tasks_from_args(args: argparse.Namespace) -> tuple[Params, str | None, tuple[Task, ...]]:
    """The base parameters, ``--param``'s key and the continuations the options ask for."""
    from stickslip.model.ensemble.sweep import NOT_SWEEPABLE

    base = params_from_args(args, step_check=False)
    v_min, v_max = parse_speeds(args.v)
    if not MAX_POINTS_MIN <= args.max_points <= MAX_POINTS_LIMIT:
        raise CliError(
            f"--max-points {args.max_points}: must be in [{MAX_POINTS_MIN}, {MAX_POINTS_LIMIT:,}] "
            "(a branch is its start and at least one step)"
        )
    if not 0 <= args.nice <= MAX_NICE:
        raise CliError(f"--nice {args.nice}: must be in [0, {MAX_NICE}]")
    if not 0 <= args.sweeps <= MAX_POINTS_LIMIT:
        raise CliError(f"--sweeps {args.sweeps}: must be in [0, {MAX_POINTS_LIMIT:,}] (0: no sweeps)")
    key: str | None = None
    values: tuple[float | None, ...] = (None,)
    if args.param:
        key, values = parse_param(args.param)
        if key in NOT_SWEEPABLE:
            raise CliError(f"--param {key}: cannot be varied here ({', '.join(NOT_SWEEPABLE)} cannot)")
    laws = LAWS if args.law == "both" else (args.law,)
    hows = law_integrations(args, laws)
    if base.model != "reduced":  # every integrator: the period maps run the reduced model's equations
        raise CliError(
            f"model={base.model}: continue shoots on the reduced model only (Eqs. 4, 9; with every "
            "--integrator); use model=reduced"
        )
    tasks = []
    for value in values:
        params = base if value is None else base.with_(**{key: value})  # type: ignore[arg-type]  # ParamError names the key
        check_step(args, params, speeds=(v_min, v_max))
        for law in laws:
            how = hows[law]
            tasks.append(Task(params, law, value, v_min, v_max, args.start, args.max_points, how.integrator,
                              how.rtol, how.atol))  # fmt: skip
    return base, key, tuple(tasks)


def law_integrations(args: argparse.Namespace, laws: tuple[str, ...]) -> dict[str, Integration]:
    """Each law's flow: --integrator's for all, or without it `LAW_INTEGRATOR`'s (with --law both,
    --rtol/--atol are then the stick law's; with the tanh law alone they are refused, as for rk4)."""
    out = {}
    for law in laws:
        name = args.integrator or LAW_INTEGRATOR[law]
        if args.integrator is None and name == "rk4" and len(laws) > 1:
            out[law] = Integration()
            continue
        chosen = argparse.Namespace(**{**vars(args), "integrator": name})
        out[law] = integration_from_args(
            chosen, rtol=SHOOTING_RTOL, atol=SHOOTING_ATOL, rtol_max=SHOOTING_RTOL_MAX
        )
    return out


def json_path(args: argparse.Namespace) -> Path | None:
    """``--json FILE.json``'s path, checked before any work (None: no file; ``--json`` alone prints)."""
    if args.json is None or args.json == "-":
        return None
    if Path(args.json).suffix != ".json":
        raise CliError(f"--json {args.json}: the file must end in .json")
    return check_output_path(args.json, None, "--json")


def cmd_continue(args: argparse.Namespace) -> int:
    from stickslip.app.continuation.outputs import draw_png, json_summary, print_summary
    from stickslip.app.sweep.cluster import executor_from_args

    executor = executor_from_args(args, default="dask" if args.param else "serial")
    base, key, tasks = tasks_from_args(args)
    outputs = check_outputs(args, OUTPUTS)
    json_file = json_path(args)
    show = args.progress or sys.stderr.isatty()

    def progress(task: Task, p: CyclePoint) -> None:
        if show:
            at = "" if task.value is None else f" {key}={task.value:g}"
            state = "stable" if p.stable else "unstable"
            print(
                f"stickslip continue: {task.law}{at}: v = {p.v:.4f}, period {p.period:.4f}, "
                f"x1 in [{p.x1_min:.4g}, {p.x1_max:.4g}], {state}, residual {p.residual:.1e}",
                file=sys.stderr, flush=True,
            )  # fmt: skip

    if executor == "dask":
        from stickslip.app.sweep.cluster import DASK_LOG_LEVEL

        os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", DASK_LOG_LEVEL)
    # SIGTERM as Ctrl-C (app.signals): dask_client stops the cluster it started; nothing is half-written
    with Interrupts() as stop:
        try:
            if args.nice:  # a cold numba cache compiles at the priority started with, not at the lowered one
                warm_up(tasks[0])
                os.nice(args.nice)
            try:
                run = compute(base, key, tasks, executor, args.sweeps, args.workers, args.scheduler, progress)
            except OSError as exc:
                raise CliError(f"--scheduler {args.scheduler}: cannot reach the cluster ({exc})") from None
            if "png" in outputs:
                with writing("--png", outputs["png"]):  # a disk that filled meanwhile: one line
                    draw_png(run, outputs["png"])
            if "out" in outputs:
                from stickslip.app.continuation.rrd import write_recording

                with writing("--out", outputs["out"]):
                    write_recording(run, outputs["out"])
            if json_file is not None:
                with writing("--json", json_file), whole(json_file) as tmp:
                    tmp.write_text(json.dumps(json_summary(run), indent=2, allow_nan=False) + "\n")
        except KeyboardInterrupt:
            print(f"stickslip continue: {stop.why}; outputs not yet written are absent", file=sys.stderr)
            return stop.code
    if args.json == "-":
        print(json.dumps(json_summary(run), indent=2, allow_nan=False))
    else:
        print_summary(run, {**outputs, "json": json_file} if json_file is not None else outputs)
    return 0


__all__ = ["LAWS", "cmd_continue", "parse_speeds", "register"]
