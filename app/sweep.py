"""`stickslip sweep`: Fig. 8 (x1 where dx1/dt = 0, against v) and the critical speed, at scale.

The sweep itself lives in `stickslip.model.ensemble.sweep`; this module parses the command line,
draws the progress bar, and writes the outputs: the table (csv or parquet), a
PNG in the style of the paper's Fig. 8 (or a regime map for two parameters), a
Rerun recording of the diagram, and JSON on stdout. `fig8` is the hook that
`stickslip reproduce` calls. Heavy modules are imported inside the functions.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from stickslip.model.description.params import ParamError

COLORS = {"down": (20, 20, 20), "up": (214, 39, 40), "independent": (31, 119, 180)}
REGIME_CODE = {"steady": 0, "oscillating": 1, "stick-slip": 2, "blowup": 3}


def register(sub: argparse._SubParsersAction, add_param_options) -> None:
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


def spec_from_args(args: argparse.Namespace):
    """The `SweepSpec` the options describe (ParamError on bad input)."""
    from stickslip.app.options import params_from_args
    from stickslip.model.ensemble.sweep import T_RECORD, T_TRANSIENT, SweepSpec, parse_range

    base = params_from_args(args)
    key, values = None, ()
    if args.param:
        key, sep, rng = args.param.partition("=")
        if not sep or not key.strip():
            raise ParamError(f"--param {args.param!r} is malformed: use KEY=START:STOP:N")
        key = key.strip()
        values = parse_range(rng, f"--param {key}")
    return SweepSpec(
        base=base,
        speeds=parse_range(args.v),
        direction=args.direction,
        param_key=key,
        param_values=values,
        t_transient=T_TRANSIENT if args.t_transient is None else args.t_transient,
        t_record=T_RECORD if args.t_record is None else args.t_record,
    )


class ProgressBar:
    """A one-line text bar on stderr when it is a terminal; with ``lines`` (``--progress`` into a
    pipe or a CI log) one plain line at most every LINE_S seconds instead."""

    LINE_S = 1.0

    def __init__(self, label: str, enabled: bool | None = None, lines: bool = False) -> None:
        self.label = label
        self.tty = sys.stderr.isatty()
        self.enabled = (self.tty or lines) if enabled is None else enabled
        self.lines = lines and not self.tty
        self.t0 = time.perf_counter()
        self._last_line = -math.inf

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        frac = done / total if total else 1.0
        wall = time.perf_counter() - self.t0
        rate = done / wall / 1e6 if wall > 0 else 0.0
        eta = wall * (1 - frac) / frac if frac > 0 else math.inf
        if self.lines:
            if wall - self._last_line >= self.LINE_S or done >= total:
                self._last_line = wall
                print(
                    f"{self.label}: {100 * frac:.1f} % ({done:,} of {total:,} run-steps), "
                    f"{rate:.1f} M run-steps/s, ETA {eta:.0f} s",
                    file=sys.stderr,
                    flush=True,
                )
            return
        bar = "#" * int(30 * frac)
        sys.stderr.write(
            f"\r{self.label} [{bar:<30s}] {100 * frac:5.1f}%  {rate:6.1f} M run-steps/s  ETA {eta:5.0f} s"
        )
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and not self.lines:
            sys.stderr.write("\n")


#: Run-steps per second per core for the estimate before a long sweep (docs/sweeps.md, 2-core
#: machine): ~20 M with lanes in vector blocks (45 M on 2 cores), ~5 M for narrow sweeps (scalar lanes).
RATE_PER_CORE = {"wide": 20e6, "narrow": 5e6}
#: A local Dask cluster of more than this many workers per core only competes for the cores.
WORKERS_PER_CORE = 4
#: Dask's log level for the sweep's processes unless DASK_LOGGING__DISTRIBUTED says otherwise: its
#: warnings and a stopping worker's tracebacks are noise to the one-line messages of the sweep.
DASK_LOG_LEVEL = "critical"
OUTPUTS = (("table", (".csv", ".parquet")), ("png", (".png",)), ("out", (".rrd",)))


def executor_from_args(args: argparse.Namespace) -> str:
    """The executor the options ask for; contradictory options are a CliError."""
    import os

    from stickslip.app.options import CliError

    executor = args.executor or "dask"
    if executor != "dask":
        if args.scheduler:
            raise CliError(
                f"--scheduler {args.scheduler} needs --executor dask: --executor {executor} runs in this "
                "process"
            )
        if args.workers is not None:
            raise CliError(
                f"--workers {args.workers} sizes a local Dask cluster: --executor {executor} runs in this "
                "process (prange on every core, serial on one; NUMBA_NUM_THREADS limits prange)"
            )
    cores = os.cpu_count() or 1
    if args.workers is not None and not 1 <= args.workers <= WORKERS_PER_CORE * cores:
        raise CliError(
            f"--workers {args.workers}: must be in [1, {WORKERS_PER_CORE * cores}] "
            f"({WORKERS_PER_CORE} per core of this machine's {cores})"
        )
    return executor


def estimate_s(spec, executor: str, workers: int | None) -> float:
    """Seconds the sweep should take on this machine (RATE_PER_CORE)."""
    import os

    from stickslip.model.ensemble.sweep import make_jobs

    cores = 1 if executor == "serial" else (workers or os.cpu_count() or 1)
    lanes = len(make_jobs(spec, 1 << 30)[0].lanes)
    rate = RATE_PER_CORE["narrow" if spec.narrow else "wide"] * max(1, min(cores, lanes))
    return spec.run_steps / rate


def check_outputs(args: argparse.Namespace) -> dict[str, Path]:
    """--table/--png/--out checked (suffix, writable) before any work starts."""
    from stickslip.app.options import CliError
    from stickslip.app.paths import check_output_path

    out: dict[str, Path] = {}
    for opt, suffixes in OUTPUTS:
        path = getattr(args, opt)
        if path is None:
            continue
        if Path(path).suffix not in suffixes:
            raise CliError(f"--{opt} {path}: the file must end in {' or '.join(suffixes)}")
        out[opt] = check_output_path(path, None, f"--{opt}")
    return out


def cmd_sweep(args: argparse.Namespace) -> int:
    import signal

    from stickslip.app.options import EXIT_SIGINT, announce, check_step
    from stickslip.model.ensemble.sweep import SweepResult, run_sweep

    executor = executor_from_args(args)
    spec = spec_from_args(args)
    for value in spec.values:
        check_step(args, spec.point(max(spec.speeds), value), speeds=(min(spec.speeds), max(spec.speeds)))
    outputs = check_outputs(args)
    steps = spec.n_transient + spec.n_record
    signalled: list[int] = []

    def on_term(signum: int, frame: object) -> None:
        signalled.append(signum)
        raise KeyboardInterrupt  # run_sweep stops its workers and returns the finished points

    if executor == "dask":  # Dask's own log lines (a stopping worker's tracebacks) only on request
        os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", DASK_LOG_LEVEL)
    previous = signal.signal(signal.SIGTERM, on_term)
    bar = ProgressBar(f"sweep {spec.direction}, {spec.n_points} points", lines=args.progress)
    try:
        try:
            announce(
                args,
                f"{spec.n_points:,} points x {steps:,} steps = {spec.run_steps:.3g} run-steps ({executor})",
                estimate_s(spec, executor, args.workers),
            )
            result = run_sweep(spec, executor, workers=args.workers, scheduler=args.scheduler, progress=bar)
        except OSError as exc:
            from stickslip.app.options import CliError

            raise CliError(f"--scheduler {args.scheduler}: cannot reach the cluster ({exc})") from None
        except KeyboardInterrupt:  # before any work was handed out (e.g. while the cluster started)
            result = SweepResult(spec, [], {}, executor, 0.0, 0, partial=True)
        finally:
            bar.close()
        if result.partial:
            return _write_partial(args, result, outputs, 128 + signalled[-1] if signalled else EXIT_SIGINT)
        return _write_outputs(args, result, outputs)
    except KeyboardInterrupt:  # while writing: each output file is written whole or not at all
        code = 128 + signalled[-1] if signalled else EXIT_SIGINT
        what = "interrupted" if code == EXIT_SIGINT else "stopped by SIGTERM"
        print(
            f"stickslip sweep: {what} while writing the outputs; any not yet written is absent",
            file=sys.stderr,
        )
        return code
    finally:
        signal.signal(signal.SIGTERM, previous)


def _write_outputs(args: argparse.Namespace, result, outputs: dict[str, Path]) -> int:
    """The complete sweep's outputs and summary."""
    if args.floquet:
        result.add_floquet()
    if "table" in outputs:
        write_table(result, outputs["table"])
    if "png" in outputs:
        draw_png(result, outputs["png"])
    if "out" in outputs:
        write_recording(result, outputs["out"])
    summary = json_summary(result)
    if args.json:
        print(json.dumps(summary, indent=2, default=_json_default))
    else:
        print_summary(result, summary)
    return 0


def _write_partial(args: argparse.Namespace, result, outputs: dict[str, Path], code: int) -> int:
    """After Ctrl-C/SIGTERM: the finished points into the table (marked partial), no figure, no recording."""
    n, total = len(result.points), result.spec.n_points
    what = "interrupted" if code == 130 else "stopped by SIGTERM"
    written = ""
    if "table" in outputs:
        write_table(result, outputs["table"])
        written = f"; the {n} finished points are in {outputs['table']} (column partial = true)"
    skipped = [f"--{k}" for k in ("png", "out") if k in outputs]
    if skipped:
        written += f"; {' and '.join(skipped)} not written (a partial figure would look complete)"
    if args.json:
        summary = json_summary(result)
        summary["partial"] = True
        print(json.dumps(summary, indent=2, default=_json_default))
    print(f"stickslip sweep: {what} after {n} of {total} points{written}", file=sys.stderr)
    return code


# --- outputs ---------------------------------------------------------------------
@contextmanager
def whole(path: Path) -> Iterator[Path]:
    """A temporary name beside ``path``, renamed onto it only once the writer is done.

    An interrupted or failed write leaves no file at ``path`` that looks complete.
    """
    tmp = path.with_name(f".{path.stem}.writing{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _json_default(x: object) -> object:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return float(x) if hasattr(x, "__float__") else str(x)


def _clean(x: object) -> object:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def json_summary(result) -> dict:
    """The --json object: linear critical speed, and per direction the highest stick-slip speed and points."""
    spec = result.spec
    out: dict[str, object] = {"linear_critical_speed": result.linear_critical.get(spec.values[0])}
    directions: dict[str, object] = {}
    for d in spec.directions:
        points = [{k: _clean(v) for k, v in row.items()} for row in result.rows() if row["direction"] == d]
        entry: dict[str, object] = {}
        if spec.param_key is None:
            top = result.max_stick_slip_speed(d)
            entry["max_stick_slip_speed"] = top
            v_c = result.linear_critical.get(None)
            if top is not None and v_c is not None:
                entry["stick_slip_above_linear_critical"] = top - v_c
        else:
            entry["max_stick_slip_speed"] = [result.max_stick_slip_speed(d, val) for val in spec.values]
        entry["points"] = points
        directions[d] = entry
    out["directions"] = directions
    if spec.param_key is not None:
        out["param"] = {
            "key": spec.param_key,
            "values": list(spec.values),
            "linear_critical_speed": [result.linear_critical.get(val) for val in spec.values],
        }
    out["run"] = {
        "executor": result.executor,
        "chunks": result.chunks,
        "wall_s": result.wall_s,
        "run_steps": spec.run_steps,
        "steps_per_point": spec.n_transient + spec.n_record,
    }
    return out


def print_summary(result, summary: dict) -> None:
    spec = result.spec
    v_c = summary["linear_critical_speed"]
    print(f"linear critical speed (eigenvalues): {v_c:.4f}" if v_c else "linear critical speed: none found")
    for d, entry in summary["directions"].items():
        top = entry["max_stick_slip_speed"]
        if spec.param_key is None:
            extra = f" ({entry['stick_slip_above_linear_critical']:+.3f} from linear)" if top and v_c else ""
            print(f"{d:12s} highest speed in stick-slip: {top if top is None else f'{top:.4f}'}{extra}")
        else:
            for val, t, lc in zip(spec.values, top, summary["param"]["linear_critical_speed"], strict=True):
                print(f"{d:12s} {spec.param_key}={val:g}: highest stick-slip speed {t}, linear {lc}")
    r = summary["run"]
    print(
        f"{spec.n_points} points x {r['steps_per_point']} steps in {r['wall_s']:.1f} s "
        f"({r['run_steps'] / r['wall_s'] / 1e6:.1f} M run-steps/s, {r['executor']}, {r['chunks']} chunks)"
    )


def write_table(result, path: Path) -> None:
    """The per-point table as csv or parquet (pyarrow)."""
    import pyarrow as pa

    rows = result.rows()
    if result.partial:  # a table cut short says so in every row (and in the parquet metadata)
        rows = [{**row, "partial": True} for row in rows]
    table = pa.Table.from_pylist(rows)
    if result.partial and not rows:  # nothing finished: the header alone, still marked
        table = pa.table({"direction": pa.array([], pa.string()), "partial": pa.array([], pa.bool_())})
    if result.partial:
        table = table.replace_schema_metadata({"stickslip.partial": "true"})
    path.parent.mkdir(parents=True, exist_ok=True)
    with whole(path) as tmp:
        if path.suffix == ".parquet":
            import pyarrow.parquet as pq

            pq.write_table(table, tmp)
        else:
            import pyarrow.csv as pcsv

            pcsv.write_csv(table, tmp)


def _samples(result, direction: str, value=None):
    import numpy as np

    pts = result.for_direction(direction, value)
    v = np.concatenate([np.full(len(p.fig8), p.v) for p in pts]) if pts else np.zeros(0)
    x = np.concatenate([p.fig8 for p in pts]) if pts else np.zeros(0)
    return v, x


def draw_png(result, path: Path) -> None:
    """Fig. 8's style: x1 sampled where dx1/dt = 0 against v; or, for two parameters, the regime map."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    spec = result.spec
    path.parent.mkdir(parents=True, exist_ok=True)
    if spec.param_key is None:
        fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=150)
        for d in spec.directions:
            v, x = _samples(result, d)
            c = np.array(COLORS[d]) / 255
            ax.scatter(
                v, x, s=1.5, color=c, label=f"{d} (max stick-slip v = {result.max_stick_slip_speed(d)})"
            )
        v_c = result.linear_critical.get(None)
        if v_c is not None:
            ax.axvline(v_c, color="0.5", ls="--", lw=1, label=f"linear critical speed {v_c:.3f}")
        ax.set_xlabel("v (dimensionless disc speed)")
        ax.set_ylabel("x1 at dx1/dt = 0")
        ax.set_title("Bifurcation of the pad's horizontal motion (Fig. 8)")
        ax.legend(fontsize=7, loc="best")
    else:
        n = len(spec.directions)
        fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 4.2), dpi=150, squeeze=False)
        speeds = np.array(sorted(set(spec.speeds)))
        vals = np.array(spec.values)
        for ax, d in zip(axes[0], spec.directions, strict=True):
            grid = np.full((len(vals), len(speeds)), np.nan)
            for p in result.points:
                if p.direction == d:
                    grid[list(vals).index(p.value), int(np.searchsorted(speeds, p.v))] = REGIME_CODE[p.regime]
            cmap = matplotlib.colors.ListedColormap(["#d9ecff", "#ffe9a8", "#e34a33", "#444444"])
            ax.pcolormesh(_edges(speeds), _edges(vals), grid, cmap=cmap, vmin=-0.5, vmax=3.5, shading="flat")
            lin = [result.linear_critical.get(val) for val in spec.values]
            ok = [i for i, x in enumerate(lin) if x is not None]
            ax.plot([lin[i] for i in ok], vals[ok], "k-", lw=1.5, label="linear critical speed")
            top = [result.max_stick_slip_speed(d, val) for val in spec.values]
            okt = [i for i, x in enumerate(top) if x is not None]
            ax.plot([top[i] for i in okt], vals[okt], "wo", mec="k", ms=4, label="highest stick-slip speed")
            ax.set_xlabel("v")
            ax.set_ylabel(spec.param_key)
            ax.set_title(f"{d}: steady (blue), oscillating (yellow), stick-slip (red)", fontsize=8)
            ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    with whole(path) as tmp:
        fig.savefig(tmp)
    plt.close(fig)


def _edges(centres):
    import numpy as np

    c = np.asarray(centres, dtype=float)
    if len(c) == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])


def write_recording(result, path: Path) -> None:
    """A Rerun recording: Fig. 8 samples as 2-D points, the critical speed, per-speed measures as columns."""
    import rerun as rr

    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream("stickslip-sweep")
    with whole(path) as tmp:
        rec.save(tmp)
        _log_diagram(rec, result)
        rec.flush()
        rec.disconnect()


def _log_diagram(rec, result) -> None:
    """The diagram's entities into the open recording ``rec``."""
    import numpy as np
    import rerun as rr

    spec = result.spec
    rec.send_property("sweep", rr.AnyValues(direction=spec.direction, param=spec.param_key or ""))
    for d in spec.directions:
        for value in spec.values:
            tag = d if value is None else f"{d}/{spec.param_key}={value:g}"
            v, x = _samples(result, d, value)
            rec.log(f"fig8/{tag}", rr.Points2D(np.c_[v, x], radii=0.004, colors=[COLORS[d]]), static=True)
            pts = result.for_direction(d, value)
            if not pts:
                continue
            idx = [rr.TimeColumn("speed_step", sequence=np.arange(len(pts)))]
            for name in ("v", "amplitude", "stick_fraction", "dominant_hz"):
                col = np.array([getattr(p, name) for p in pts], dtype=float)
                rec.send_columns(
                    f"measures/{tag}/{name}", indexes=idx, columns=rr.Scalars.columns(scalars=col)
                )
    for value in spec.values:
        v_c = result.linear_critical.get(value)
        if v_c is not None:
            tag = "linear" if value is None else f"linear/{spec.param_key}={value:g}"
            x_lo = min((p.x_min for p in result.points if math.isfinite(p.x_min)), default=-0.1)
            x_hi = max((p.x_max for p in result.points if math.isfinite(p.x_max)), default=0.1)
            rec.log(f"critical/{tag}", rr.LineStrips2D([[[v_c, x_lo], [v_c, x_hi]]]), static=True)


# --- the hook for `stickslip reproduce` ----------------------------------------------
def fig8(out_dir: Path, quick: bool = False) -> dict:
    """Fig. 8 into ``out_dir`` (fig8.png, fig8.csv, fig8.rrd): a down and an up sweep; the key numbers."""
    from stickslip.model.description.params import Params
    from stickslip.model.ensemble.sweep import SweepSpec, parse_range, run_sweep

    out_dir = Path(out_dir)
    spec = SweepSpec(
        Params(),
        parse_range("2:0.5:16" if quick else "2:0.5:31"),
        "both",
        t_transient=100.0 if quick else 150.0,
        t_record=50.0 if quick else 100.0,
    )
    result = run_sweep(spec, "prange")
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
