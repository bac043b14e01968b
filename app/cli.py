"""The `stickslip` command line: one subcommand per job.

Every subcommand takes the parameter options (`--config FILE`, repeatable
`--set KEY=VALUE`); a bad value ends with one line naming the key and its
allowed range, and exit code 2. Heavy modules (rerun, viser, numba kernels)
are imported only by the subcommand that needs them.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import signal
import sys
import threading
from collections.abc import Callable, Sequence

from stickslip.model.description.params import SPECS, ParamError, Params, build_params

EXIT_USAGE = 2
EXIT_SIGINT, EXIT_SIGTERM = 130, 143  # 128 + the signal's number, as shells report them
#: Work estimated above this many seconds is announced (on stderr) before it starts.
ANNOUNCE_S = 60.0


class CliError(Exception):
    """A user error: printed as one line, exit code 2."""


def add_param_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", metavar="FILE", help="TOML file of parameters (see assets/paper.toml)")
    p.add_argument(
        "--set",
        dest="sets",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        help="set one parameter (repeatable); 'stickslip params' lists the keys",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="run even when dt is above this run's stability/accuracy limit (with a warning)",
    )


def params_from_args(args: argparse.Namespace, *, step_check: bool = True, **direct: object) -> Params:
    """Defaults < --config < --set < the subcommand's own flags (like --v).

    With ``step_check`` (subcommands that integrate), dt is held to `check_step`.
    """
    params = build_params(getattr(args, "config", None), getattr(args, "sets", []), **direct)
    if step_check:
        check_step(args, params)
    return params


def check_step(args: argparse.Namespace, params: Params, speeds: Sequence[float] | None = None) -> None:
    """Refuse a dt above the run's limit (`simulate.step_limit`), unless --force: then warn."""
    from stickslip.model.integration.simulate import step_limit

    limit = step_limit(params, tuple(speeds) if speeds else None)
    why = limit.refusal(params.dt)
    if why is None:
        return
    if not getattr(args, "force", False):
        raise CliError(
            f"{why}; use --set dt={_floor_2sig(limit.dt_max):g} or smaller, or --force to run anyway"
        )
    warn(args, f"{why}; running anyway (--force): expect wrong stick phases or a blow-up")


#: The in-memory trace of a run may take at most this fraction of the machine's memory.
TRACE_MEMORY_FRACTION = 0.5


def check_sampling(args: argparse.Namespace, params: Params, sample_every: int) -> None:
    """--sample-every against the run: enough samples, a trace that fits in memory, aliasing (warned)."""
    import os

    from stickslip.model.analysis.stability import pad_frequencies_hz
    from stickslip.model.integration.rk4 import N_CH

    steps = round(params.t_end / params.dt)
    if sample_every > steps // 4:
        raise CliError(
            f"--sample-every {sample_every} leaves fewer than 4 samples in t_end/dt = {steps:,} steps: "
            f"must be at most {max(1, steps // 4):,}"
        )
    trace_bytes = (steps // sample_every + 1) * N_CH * 8
    memory = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    if trace_bytes > TRACE_MEMORY_FRACTION * memory:
        raise CliError(
            f"--t-end {params.t_end:g} with --sample-every {sample_every} keeps {trace_bytes / 1e9:.3g} GB "
            f"of trace in memory, more than {TRACE_MEMORY_FRACTION:.0%} of this machine's "
            f"{memory / 1e9:.3g} GB: sample less often or run shorter"
        )
    f_max = max(pad_frequencies_hz(params).values())
    interval = sample_every * params.dt
    if interval > 0.5 / f_max:
        warn(
            args,
            f"--sample-every {sample_every} samples every {interval:.3g} time units, coarser than half a "
            f"period of the fastest pad mode ({f_max:.3g} Hz needs < {0.5 / f_max:.3g}): the reported "
            "frequency may be aliased",
        )


def _floor_2sig(x: float) -> float:
    """x rounded down to two significant digits (a dt to suggest that is within the limit)."""
    scale = 10.0 ** (math.floor(math.log10(x)) - 1)
    return math.floor(x / scale) * scale


def warn(args: argparse.Namespace, message: str) -> None:
    """One warning line on stderr, named by the subcommand."""
    print(f"stickslip {getattr(args, 'command', '')}: warning: {message}", file=sys.stderr, flush=True)


def announce(args: argparse.Namespace, work: str, seconds: float) -> None:
    """Say how long a long job will take before it starts (when above ANNOUNCE_S)."""
    if seconds > ANNOUNCE_S:
        print(
            f"stickslip {getattr(args, 'command', '')}: {work}: about {_duration(seconds)}; "
            "Ctrl-C stops it cleanly",
            file=sys.stderr,
            flush=True,
        )


#: RK4 steps per second of `stickslip run`, logging included, for the estimate before a long run: the
#: reduced model (measured with `stickslip run --t-end 100` on this 2-core machine); the FD disc costs
#: about 20 ns per node and step (docs/fd.md).
RUN_STEPS_PER_S = 2.0e6
FD_NS_PER_NODE_STEP = 20.0


def announce_run(args: argparse.Namespace, params: Params) -> None:
    """Announce a run whose t_end / dt steps would take longer than ANNOUNCE_S."""
    steps = params.t_end / params.dt
    rate = RUN_STEPS_PER_S if params.model == "reduced" else 1e9 / (FD_NS_PER_NODE_STEP * params.p)
    announce(args, f"t_end={params.t_end:g} at dt={params.dt:g} is {steps:.3g} RK4 steps", steps / rate)


def _duration(seconds: float) -> str:
    for unit, size in (("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if seconds >= size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.0f} s"


def finite(flag: str, value: float | None, lo: float = 0.0, lo_open: bool = True) -> None:
    """Refuse a non-finite flag value, or one below ``lo`` (CliError naming the flag and the range)."""
    if value is None:
        return
    below = value <= lo if lo_open else value < lo
    if not math.isfinite(value) or below:
        bracket = "(" if lo_open else "["
        raise CliError(f"{flag} {value:g}: must be a finite number in {bracket}{lo:g}, inf)")


# --- params -------------------------------------------------------------------
def cmd_params(args: argparse.Namespace) -> int:
    params = params_from_args(args, step_check=False)
    if args.json:
        print(json.dumps(params.as_dict(), indent=2))
        return 0
    rows = [(k, _fmt(params.values[k]), s.unit, s.range_text(), s.doc) for k, s in SPECS.items()]
    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    head = ("key", "value", "unit", "allowed")
    print("  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)) + "  meaning")
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r[:4], widths, strict=True)) + "  " + r[4])
    return 0


def _fmt(v: float | str) -> str:
    return v if isinstance(v, str) else f"{v:g}"


# --- eig ----------------------------------------------------------------------
def cmd_eig(args: argparse.Namespace) -> int:
    from stickslip.model.analysis import stability

    params = params_from_args(args, step_check=False, v=args.v)
    if params.v <= 0.0:
        raise CliError("v=0: the relative equilibrium needs a sliding disc: v must be in (0, 50]")
    eq = stability.analyse(params)
    v_c = stability.critical_speed(params)
    freqs = stability.pad_frequencies_hz(params)
    if args.json:
        out = {
            "v": params.v,
            "eigenvalues": [{"re": float(z.real), "im": float(z.imag)} for z in eq.eigenvalues],
            "critical_speed": v_c,
            "frequencies_hz": freqs,
            "x_mode": _z(stability.x_mode(params, eq.eigenvalues)),
            "disc_mode": _z(stability.disc_mode(eq)),
            "equilibrium": dict(zip(_state_names(), map(float, eq.state[:7]), strict=True)),
        }
        print(json.dumps(out, indent=2))
        return 0
    print(f"relative equilibrium at v = {params.v:g} (sign functions positive, {params.disc} disc)")
    for name, val in zip(_state_names(), eq.state[:7], strict=True):
        print(f"  {name:6s} = {val: .6e}")
    print("eigenvalues (largest real part first):")
    for z in eq.eigenvalues:
        if z.imag >= 0:
            hz = abs(z.imag) / (2 * math.pi)
            print(f"  {z.real: .4f} {'+' if z.imag >= 0 else '-'} {abs(z.imag):.4f}i   ({hz:.3f} Hz)")
    top = eq.eigenvalues[0]
    verdict = "UNSTABLE" if top.real > 0 else "stable"
    if top.real > 0:
        real = abs(top.imag) <= 1e-9 * abs(top)
        verdict += " (a real eigenvalue: static divergence)" if real else " (a complex pair: flutter)"
    print(f"largest real part {eq.eigenvalues[0].real:+.4f}: equilibrium {verdict}")
    print("critical speed: " + (f"{v_c:.4f}" if v_c is not None else "none in [0.2, 2]"))
    print("pad natural frequencies: " + ", ".join(f"Omega_{k} = {f:.3f} Hz" for k, f in freqs.items()))
    return 0


def _z(z: complex) -> dict[str, float]:
    return {"re": z.real, "im": z.imag}


def _state_names() -> tuple[str, ...]:
    from stickslip.model.systems.reduced import STATE_NAMES

    return STATE_NAMES[:7]


# --- registry -----------------------------------------------------------------
Handler = Callable[[argparse.Namespace], int]
#: Modules that add subcommands: each has register(subparsers, add_param_options) and
#: imports nothing heavy at module level.
COMMAND_MODULES = ("stickslip.app.commands", "stickslip.app.live_cli", "stickslip.app.sweep")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="stickslip", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = sub.add_parser("params", help="list every parameter with its value, unit and allowed range")
    add_param_options(p)
    p.add_argument("--json", action="store_true", help="print the values as JSON")
    p.set_defaults(func=cmd_params)
    p = sub.add_parser("eig", help="relative equilibrium, eigenvalues, critical speed")
    add_param_options(p)
    p.add_argument("--v", type=float, default=None, help="disc speed (dimensionless)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_eig)
    for mod in COMMAND_MODULES:
        try:
            importlib.import_module(mod).register(sub, add_param_options)
        except ModuleNotFoundError as exc:
            if exc.name != mod:
                raise
    return parser


def _sigterm_exit(who: str):
    """A SIGTERM handler for the time before a command takes the signal over (imports, kernel
    compiles): nothing is open yet, so say so in one line and exit 143 at once. (Raising from the
    handler instead can land in a ctypes callback of numba's compiler, where it is printed and
    ignored.)"""

    def handler(signum: int, frame: object) -> None:
        sys.stderr.write(f"{who}: stopped by SIGTERM\n")
        sys.stderr.flush()
        os._exit(EXIT_SIGTERM)

    return handler


def main(argv: Sequence[str] | None = None) -> int:
    # Until a command installs its own handler (run, live, replay, sweep do, to close their
    # files), SIGTERM ends it at once with one line and 143: also during start-up.
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _sigterm_exit("stickslip")) if in_main else None
    who = "stickslip"  # the prefix of a one-line message: "stickslip run: ..."
    try:
        args = build_parser().parse_args(argv)
        who = f"stickslip {args.command}"
        if in_main:
            signal.signal(signal.SIGTERM, _sigterm_exit(who))
        return int(args.func(args) or 0)
    except (ParamError, CliError) as exc:
        print(f"{who}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{who}: interrupted", file=sys.stderr)
        return EXIT_SIGINT
    except BrokenPipeError:  # output piped into head & co.
        sys.stderr.close()
        return 0
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
