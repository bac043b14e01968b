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
import signal
import sys
from collections.abc import Callable, Sequence

from stickslip.app.options import (
    CliError,
    add_param_options,
    params_from_args,
)
from stickslip.app.paths import remove_created_dirs
from stickslip.app.signals import EXIT_SIGINT, EXIT_USAGE, exit_at_once
from stickslip.model.analysis import stability
from stickslip.model.description.params import SPECS, ParamError
from stickslip.model.systems.reduced import STATE_NAMES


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
    from stickslip.model.description.units import Units, scale_note

    params = params_from_args(args, step_check=False, v=args.v)
    if params.v <= 0.0:
        raise CliError("v=0: the relative equilibrium needs a sliding disc: v must be in (0, 50]")
    eq = stability.analyse(params)
    v_c = stability.critical_speed(params)
    freqs = stability.pad_frequencies_hz(params)
    units = Units.of(params)
    if args.json:
        out = {
            "v": params.v,
            "eigenvalues": [{"re": float(z.real), "im": float(z.imag)} for z in eq.eigenvalues],
            "critical_speed": v_c,
            "frame": params.frame,
            "frequencies_hz": freqs,  # cycles per unit of dimensionless time (the paper's "Hz")
            "frequencies_khz_physical": {k: units.hz(f) / 1e3 for k, f in freqs.items()},
            "x_mode": _z(stability.x_mode(params, eq.eigenvalues)),
            "disc_mode": _z(stability.disc_mode(eq)),
            "equilibrium": dict(zip(_state_names(), map(float, eq.state[:7]), strict=True)),
        }
        print(json.dumps(out, indent=2))
        return 0
    print(f"relative equilibrium at v = {params.v:g} (sign functions positive, {params.disc} disc, "
          f"{params.frame} frame)")  # fmt: skip
    for name, val in zip(_state_names(), eq.state[:7], strict=True):
        print(f"  {name:6s} = {val: .6e}")
    print("eigenvalues (largest real part first; frequencies in cycles per unit of dimensionless time):")
    for z in eq.eigenvalues:
        if z.imag >= 0:
            f = abs(z.imag) / (2 * math.pi)
            print(
                f"  {z.real: .4f} {'+' if z.imag >= 0 else '-'} {abs(z.imag):.4f}i   "
                f"({f:.3f} cycles/unit = {units.hz(f) / 1e3:.3f} kHz)"
            )
    top = eq.eigenvalues[0]
    verdict = "UNSTABLE" if top.real > 0 else "stable"
    if top.real > 0:
        real = abs(top.imag) <= 1e-9 * abs(top)
        verdict += " (a real eigenvalue: static divergence)" if real else " (a complex pair: flutter)"
    print(f"largest real part {eq.eigenvalues[0].real:+.4f}: equilibrium {verdict}")
    print("critical speed: " + (f"{v_c:.4f}" if v_c is not None else "none in [0.2, 2]"))
    pads = (f"Omega_{k} = {f:.3f} cycles/unit = {units.hz(f) / 1e3:.3f} kHz" for k, f in freqs.items())
    print("pad natural frequencies: " + ", ".join(pads))
    print(f"units: {scale_note(units, params.v)}")
    return 0


def _z(z: complex) -> dict[str, float]:
    return {"re": z.real, "im": z.imag}


def _state_names() -> tuple[str, ...]:
    return STATE_NAMES[:7]


# --- registry -----------------------------------------------------------------
Handler = Callable[[argparse.Namespace], int]
#: Modules that add subcommands: each has register(subparsers, add_param_options) and
#: imports nothing heavy at module level.
COMMAND_MODULES = (
    "stickslip.app.commands",
    "stickslip.app.check_command",
    "stickslip.app.live.cli",
    "stickslip.app.sweep.cli",
    "stickslip.app.continuation.cli",
)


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
    for mod in COMMAND_MODULES:  # a module missing from the install fails here, loudly
        importlib.import_module(mod).register(sub, add_param_options)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    # Until a command installs its own handler (run, live, replay, sweep do, to close their
    # files), SIGTERM ends it at once with one line and 143: also during start-up.
    previous = exit_at_once("stickslip")
    who = "stickslip"  # the prefix of a one-line message: "stickslip run: ..."
    try:
        args = build_parser().parse_args(argv)
        who = f"stickslip {args.command}"
        exit_at_once(who)
        return int(args.func(args) or 0)
    except (ParamError, CliError) as exc:
        print(f"{who}: error: {exc}", file=sys.stderr)

        remove_created_dirs()  # the output folders made by a check before the refusal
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
