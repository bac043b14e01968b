"""`stickslip sweep`: Fig. 8 (x1 where dx1/dt = 0, against v) and the critical speed, at scale.

This module is the command line of a sweep: it registers the options, parses the ranges
(``START:STOP:N``) into a `SweepSpec` (`stickslip.model.ensemble.sweep`, whose errors name its fields:
here they name the flags), picks the executor (`stickslip.app.sweep.cluster` runs the jobs in this process
or on Dask), draws the progress bar, handles Ctrl-C and SIGTERM (the finished points are kept), and
hands the result to `stickslip.app.sweep.outputs` (table, PNG, recording, JSON). `fig8` is the hook
that `stickslip reproduce` calls. Heavy modules are imported inside the functions.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from stickslip.app.options import (
    CliError,
    Integration,
    add_integrator_options,
    announce,
    check_step,
    integration_from_args,
    params_from_args,
    parse_param,
    parse_range,
)
from stickslip.app.paths import check_outputs, writing
from stickslip.app.progress import Progress
from stickslip.app.signals import Interrupts
from stickslip.model.description.params import Params

if TYPE_CHECKING:
    from stickslip.model.description.params import Params
    from stickslip.model.ensemble.sweep import SweepSpec
    from stickslip.model.ensemble.sweep_result import SweepResult

#: The flag that sets each `SweepSpec` field: a `SweepError` is reported under these names.
FLAGS = {
    "speeds": "--v",
    "direction": "--direction",
    "param_key": "--param",
    "param_values": "--param",
    "t_transient": "--t-transient",
    "t_record": "--t-record",
    "t_ramp": "--ramp",
    "integrator": "--integrator",
    "rtol": "--rtol",
    "atol": "--atol",
}


def register(
    sub: argparse._SubParsersAction, add_param_options: Callable[[argparse.ArgumentParser], None]
) -> None:
    p = sub.add_parser(
        "sweep",
        help="bifurcation diagram (Fig. 8) and critical speed over v; a 2-D regime map with --param",
        description=__doc__.splitlines()[0],
    )
    add_param_options(p)
    p.add_argument("--v", required=True, metavar="START:STOP:N", help="speeds, N points from START to STOP")
    p.add_argument(
        "--direction",
        choices=("down", "up", "independent", "both"),
        default="down",
        help="down/up: continue from the previous speed's state; independent: each from the "
        "perturbed equilibrium; both: down and up together (shows the hysteresis)",
    )
    p.add_argument(
        "--param", metavar="KEY=START:STOP:N", help="a second parameter: a 2-D map (e.g. delta=10:20:6)"
    )
    p.add_argument(
        "--t-transient", type=float, default=None, help="time discarded at each speed (default 150)"
    )
    p.add_argument("--t-record", type=float, default=None, help="time measured at each speed (default 100)")
    p.add_argument(
        "--ramp", type=float, default=0.0, metavar="T",
        help="down/up: ramp v from the previous speed over the first T of the transient instead of "
        "jumping (quasi-static; default 0, a jump)",
    )  # fmt: skip
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=int, default=None, help="local Dask cluster of N worker processes (dask only)"
    )
    where.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask cluster, tcp://HOST:PORT")
    p.add_argument(
        "--executor",
        choices=("dask", "prange", "serial"),
        default=None,
        help="dask (default: a local cluster, or --scheduler), prange (this process, all cores), serial",
    )
    add_integrator_options(
        p, default=None,
        where=": rk4 runs the points as vector lanes at dt, a pair each point as its own adaptive run. "
        "Left out: rk4, unless --rtol asks for more than RK4's dt gives the period (3e-2 dt relative: "
        "3e-6 at dt = 1e-4), then dop853 (docs/sweeps.md)",
    )  # fmt: skip
    p.add_argument(
        "--floquet", action="store_true", help="Floquet multipliers of each stick-slip cycle (tanh law)"
    )
    p.add_argument("--out", metavar="FILE.rrd", help="Rerun recording of the diagram")
    p.add_argument("--table", metavar="FILE.csv|.parquet", help="the per-point table")
    p.add_argument("--png", metavar="FILE.png", help="the figure (Fig. 8 style, or the 2-D map)")
    p.add_argument("--json", action="store_true", help="print one JSON object (see docs/sweeps.md)")
    p.add_argument(
        "--progress",
        action="store_true",
        help="report progress on stderr even when it is not a terminal (a line at most every second)",
    )
    p.set_defaults(func=cmd_sweep)


def spec_from_args(args: argparse.Namespace, how: Integration | None = None) -> SweepSpec:
    """The `SweepSpec` the options describe (CliError naming the flag, or ParamError, on bad input);
    ``how``: the integrator (default: `choose_integrator`'s)."""
    from stickslip.model.ensemble.sweep import T_RECORD, T_TRANSIENT, SweepError, SweepSpec

    base = params_from_args(args, step_check=False)
    if how is None:
        how = choose_integrator(args, base)[0]
    if not how.adaptive:
        check_step(args, base)
    key: str | None = None
    values: tuple[float, ...] = ()
    if args.param:
        key, values = parse_param(args.param)
    try:
        return SweepSpec(
            base=base,
            speeds=parse_range(args.v),
            direction=args.direction,
            param_key=key,
            param_values=values,
            t_transient=T_TRANSIENT if args.t_transient is None else args.t_transient,
            t_record=T_RECORD if args.t_record is None else args.t_record,
            t_ramp=args.ramp,
            integrator=how.integrator,
            rtol=how.rtol,
            atol=how.atol,
        )
    except SweepError as exc:
        raise CliError(exc.render(FLAGS)) from None


#: Run-steps per second per core for the estimate before a long sweep (docs/sweeps.md, 2-core
#: machine): ~20 M with lanes in vector blocks (45 M on 2 cores), ~5 M for narrow sweeps (scalar lanes),
#: and for adaptive lanes the steps of dt their time covers (dop853 at rtol 1e-8, stick-slip).
RATE_PER_CORE = {"wide": 20e6, "narrow": 5e6, "adaptive": 6e6}
OUTPUTS = (("table", (".csv", ".parquet")), ("png", (".png",)), ("out", (".rrd",)))


def estimate_s(spec: SweepSpec, executor: str, workers: int | None) -> float:
    """Seconds the sweep should take on this machine (RATE_PER_CORE)."""
    from stickslip.model.ensemble.sweep import make_jobs

    cores = 1 if executor == "serial" else (workers or os.cpu_count() or 1)
    lanes = len(make_jobs(spec, 1 << 30)[0].lanes)
    kind = "adaptive" if spec.adaptive else ("narrow" if spec.narrow else "wide")
    rate = RATE_PER_CORE[kind] * max(1, min(cores, lanes))
    return spec.run_steps / rate


def choose_integrator(args: argparse.Namespace, base: Params) -> tuple[Integration, str]:
    """The integrator the sweep runs and why: ``--integrator`` as given (checked by
    `integration_from_args`), or left out the faster for the accuracy asked
    (`ensemble.points.faster_integrator`: rk4 unless ``--rtol`` asks for more than RK4's dt gives)."""
    from stickslip.model.ensemble.points import AUTO_PAIR, faster_integrator, rk4_accuracy

    if args.integrator is not None:
        return integration_from_args(args), "as asked (--integrator)"
    dt, friction = base.dt, base.friction
    rk4_gives = f"RK4 at dt={dt:g} gives the period to ~{rk4_accuracy(dt):.0e}"
    if args.rtol is None and args.atol is None:
        return Integration(), f"the default: {rk4_gives}"
    pair = integration_from_args(argparse.Namespace(**{**vars(args), "integrator": AUTO_PAIR}))
    if faster_integrator(pair.rtol, dt) == "rk4":
        return Integration(), f"the faster for --rtol {pair.rtol:g}: {rk4_gives}"
    if friction not in ("tanh", "stick"):
        raise CliError(
            f"--rtol {pair.rtol:g}: asks for more than {rk4_gives}; only the adaptive pairs do better, "
            f"and they run friction=tanh or stick, not friction={friction}: drop --rtol to sweep with rk4"
        )
    return pair, f"the faster for --rtol {pair.rtol:g}: {rk4_gives}, 10x the steps per digit beyond"


def cmd_sweep(args: argparse.Namespace) -> int:
    from stickslip.app.sweep.cluster import DASK_LOG_LEVEL, executor_from_args

    executor = executor_from_args(args, default="dask")
    how, why = choose_integrator(args, params_from_args(args, step_check=False))
    spec = spec_from_args(args, how)
    args.integrator_choice = why
    if not spec.adaptive:  # an adaptive run has no fixed step to hold to the limit
        for value in spec.values:
            check_step(args, spec.point(max(spec.speeds), value), speeds=(min(spec.speeds), max(spec.speeds)))
    outputs = check_outputs(args, OUTPUTS)
    if executor == "dask":  # Dask's own log lines (a stopping worker's tracebacks) only on request
        os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", DASK_LOG_LEVEL)
    bar = Progress(f"sweep {spec.direction}, {spec.n_points} points", unit="run-steps", lines=args.progress)
    # SIGTERM as Ctrl-C: run_sweep stops its workers and returns the finished points
    with Interrupts() as stop:
        return _sweep_and_write(args, spec, executor, outputs, bar, stop)


def _sweep_and_write(args: argparse.Namespace, spec: SweepSpec, executor: str, outputs: dict[str, Path],
                     bar: Progress, stop: Interrupts) -> int:  # fmt: skip
    """Run the sweep and write its outputs, partial ones too if it was interrupted (exit 130/143)."""
    from stickslip.app.sweep.cluster import run_sweep
    from stickslip.model.ensemble.sweep_result import SweepResult

    steps = spec.n_transient + spec.n_record
    try:
        try:
            work = (
                f"{spec.n_points:,} points x {spec.t_transient + spec.t_record:g} time units "
                f"({spec.said()}, {executor})"
                if spec.adaptive
                else f"{spec.n_points:,} points x {steps:,} steps = {spec.run_steps:.3g} run-steps "
                f"({executor})"
            )
            announce(args, work, estimate_s(spec, executor, args.workers))
            result = run_sweep(spec, executor, workers=args.workers, scheduler=args.scheduler, progress=bar)
        except OSError as exc:
            raise CliError(f"--scheduler {args.scheduler}: cannot reach the cluster ({exc})") from None
        except KeyboardInterrupt:  # before any work was handed out (e.g. while the cluster started)
            result = SweepResult(spec, [], {}, executor, 0.0, 0, partial=True)
        finally:
            bar.close()
        if result.partial:
            return _write_partial(args, result, outputs, stop.code)
        return _write_outputs(args, result, outputs)
    except KeyboardInterrupt:  # while writing: each output file is written whole or not at all
        print(
            f"stickslip sweep: {stop.why} while writing the outputs; any not yet written is absent",
            file=sys.stderr,
        )
        return stop.code


def _write_outputs(args: argparse.Namespace, result: SweepResult, outputs: dict[str, Path]) -> int:
    """The complete sweep's outputs and summary."""
    from stickslip.app.sweep.outputs import (
        draw_png,
        json_default,
        json_summary,
        print_summary,
        write_recording,
        write_table,
    )

    if args.floquet:
        from stickslip.model.cycles.floquet import add_floquet

        add_floquet(result)
    for opt, write in (("table", write_table), ("png", draw_png), ("out", write_recording)):
        if opt in outputs:
            with writing(f"--{opt}", outputs[opt]):  # a disk that filled during the sweep: one line
                write(result, outputs[opt])
    summary = json_summary(result)
    summary["run"]["integrator_choice"] = getattr(args, "integrator_choice", None)
    if args.json:
        print(json.dumps(summary, indent=2, default=json_default))
    else:
        print_summary(result, summary)
    return 0


def _write_partial(args: argparse.Namespace, result: SweepResult, outputs: dict[str, Path], code: int) -> int:
    """After Ctrl-C/SIGTERM: the finished points into the table (marked partial), no figure, no recording."""
    from stickslip.app.sweep.outputs import json_default, json_summary, write_table

    n, total = len(result.points), result.spec.n_points
    what = "interrupted" if code == 130 else "stopped by SIGTERM"
    written = ""
    if "table" in outputs:
        with writing("--table", outputs["table"]):
            write_table(result, outputs["table"])
        written = f"; the {n} finished points are in {outputs['table']} (column partial = true)"
    skipped = [f"--{k}" for k in ("png", "out") if k in outputs]
    if skipped:
        written += f"; {' and '.join(skipped)} not written (a partial figure would look complete)"
    if args.json:
        summary = json_summary(result)
        summary["partial"] = True
        print(json.dumps(summary, indent=2, default=json_default))
    print(f"stickslip sweep: {what} after {n} of {total} points{written}", file=sys.stderr)
    return code


# --- the hook for `stickslip reproduce` ----------------------------------------------
def fig8_sweep(
    quick: bool = False, params: Params | None = None, how: Integration | None = None
) -> SweepResult:
    """Fig. 8's down and up sweeps (31 speeds from 2 to 0.5; 16 and shorter runs with ``quick``), on
    ``how``'s integrator (default rk4)."""
    from stickslip.app.sweep.cluster import run_sweep
    from stickslip.model.ensemble.sweep import SweepSpec

    how = how or Integration()
    spec = SweepSpec(
        params if params is not None else Params(),
        parse_range("2:0.5:16" if quick else "2:0.5:31"),
        "both",
        t_transient=100.0 if quick else 150.0,
        t_record=50.0 if quick else 100.0,
        integrator=how.integrator,
        rtol=how.rtol,
        atol=how.atol,
    )
    return run_sweep(spec, "prange")


def fig8(out_dir: Path, quick: bool = False, result: SweepResult | None = None) -> dict:
    """Fig. 8 into ``out_dir`` (fig8.png, fig8.csv, fig8.rrd): a down and an up sweep (``result``, or
    `fig8_sweep` at the defaults); the key numbers."""
    from stickslip.app.sweep.outputs import draw_png, write_recording, write_table

    out_dir = Path(out_dir)
    if result is None:
        result = fig8_sweep(quick)
    spec = result.spec
    draw_png(result, out_dir / "fig8.png")
    write_table(result, out_dir / "fig8.csv")
    write_recording(result, out_dir / "fig8.rrd")
    print(f"  fig8: {out_dir / 'fig8.png'}, {out_dir / 'fig8.csv'}, {out_dir / 'fig8.rrd'}")
    v_c = result.linear_critical.get(None)
    down, up = result.max_stick_slip_speed("down"), result.max_stick_slip_speed("up")
    return {
        "critical speed, linear theory": f"{v_c:.3f}" if v_c else "none",
        "critical speed, down sweep (highest stick-slip speed)": f"{down:.3f}" if down else "none",
        "stick-slip persists up to (up sweep)": f"{up:.3f}" if up else "none",
        "grid step in v": f"{abs(spec.speeds[1] - spec.speeds[0]):.3f}",
    }
