"""What every subcommand shares: the parameter options, the user-error type and the one-line messages.

`CliError` is a user error (one line, exit code 2); `add_param_options` and `params_from_args` are the
`--config`/`--set`/`--force` options every subcommand takes. The command line (`app.cli`) and the
subcommand modules (`app.commands`, `app.check_command`, `app.live.cli`, `app.sweep.cli`, ...) all
import this module. `parse_range` and `parse_param` are the one parser of ``START:STOP:N`` and
``--param KEY=START:STOP:N``. `add_integrator_options` and `integration_from_args` are the one
``--integrator``/``--rtol``/``--atol`` block (run, sweep, continue, reproduce).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from stickslip.app.signals import EXIT_SIGINT, EXIT_SIGTERM, EXIT_USAGE  # noqa: F401  (re-exported)
from stickslip.model.analysis.stability import pad_frequencies_hz
from stickslip.model.description.params import DT_MIN, ParamError, Params, build_params
from stickslip.model.integration.tolerances import (
    ADAPTIVE,
    ATOL,
    ATOL_MAX,
    INTEGRATORS,
    RTOL,
    RTOL_MAX,
    RTOL_MIN,
    check_tolerances,
)
from stickslip.model.systems.layout import N_CH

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


@dataclass(frozen=True)
class Integration:
    """The integrator a command runs: its name and, for an adaptive pair, the error test's tolerances."""

    integrator: str = "rk4"
    rtol: float = RTOL
    atol: float = ATOL

    @property
    def adaptive(self) -> bool:
        return self.integrator != "rk4"

    def said(self) -> str:
        """How a summary names it: ``rk4`` or ``dop853 (rtol 1e-10, atol 1e-12)``."""
        return (
            self.integrator
            if not self.adaptive
            else f"{self.integrator} (rtol {self.rtol:g}, atol {self.atol:g})"
        )


def add_integrator_options(p: argparse.ArgumentParser, *, rtol: float = RTOL, atol: float = ATOL,
                           where: str = "", default: str | None = "rk4",
                           rtol_max: float = RTOL_MAX) -> None:  # fmt: skip
    """``--integrator rk4|dopri5|dop853``, ``--rtol``, ``--atol``: the one block of every command
    that integrates (``rtol``/``atol``: this command's defaults; ``where``: what the choice drives;
    ``default`` None: the command picks one per case and says so in ``where``)."""
    p.add_argument(
        "--integrator", choices=INTEGRATORS, default=default,
        help=f"rk4: the paper's fixed step dt{' (default)' if default == 'rk4' else ''}; dopri5 / dop853: "
        "adaptive embedded pairs, the stick "
        f"law's switches located on their dense output (reduced model, tanh or stick law){where} "
        "(docs/integration.md)",
    )  # fmt: skip
    p.add_argument(
        "--rtol", type=float, default=None, metavar="R",
        help=f"relative tolerance of dopri5 / dop853 (default {rtol:g}; {RTOL_MIN:g} to {rtol_max:g})",
    )  # fmt: skip
    p.add_argument(
        "--atol", type=float, default=None, metavar="A",
        help=f"absolute tolerance of dopri5 / dop853 (default {atol:g}; above 0, at most {ATOL_MAX:g})",
    )  # fmt: skip


def integration_from_args(args: argparse.Namespace, *, rtol: float = RTOL, atol: float = ATOL,
                          rtol_max: float = RTOL_MAX) -> Integration:  # fmt: skip
    """The checked ``--integrator``/``--rtol``/``--atol`` (CliError naming the flag and its range):
    tolerances only with an adaptive pair; ``rtol``/``atol`` this command's defaults, ``rtol_max`` the
    loosest rtol it takes."""
    name = getattr(args, "integrator", None) or "rk4"
    given_r, given_a = getattr(args, "rtol", None), getattr(args, "atol", None)
    if name not in INTEGRATORS:
        raise CliError(f"--integrator {name!r}: must be one of {', '.join(INTEGRATORS)}")
    if name == "rk4":
        if given_r is not None or given_a is not None:
            flag = "--rtol" if given_r is not None else "--atol"
            raise CliError(
                f"{flag}: only with --integrator {' or '.join(ADAPTIVE)} (rk4 steps at a fixed dt)"
            )
        return Integration()
    r = rtol if given_r is None else float(given_r)
    a = atol if given_a is None else float(given_a)
    if not (math.isfinite(r) and RTOL_MIN <= r <= min(rtol_max, RTOL_MAX)):
        why = "" if rtol_max >= RTOL_MAX else f" for {getattr(args, 'command', 'this command')}"
        raise CliError(f"--rtol {r:g}: must be in [{RTOL_MIN:g}, {min(rtol_max, RTOL_MAX):g}]{why}")
    if not (math.isfinite(a) and 0.0 < a <= ATOL_MAX):
        raise CliError(f"--atol {a:g}: must be in (0, {ATOL_MAX:g}]")
    try:
        check_tolerances(r, a)  # the model's own check (the same ranges)
    except ParamError as exc:
        raise CliError(str(exc)) from None
    return Integration(name, r, a)


def params_from_args(args: argparse.Namespace, *, step_check: bool = True, **direct: object) -> Params:
    """Defaults < --config < --set < the subcommand's own flags (like --v).

    With ``step_check`` (subcommands that integrate), dt is held to `check_step`.
    """
    params = build_params(getattr(args, "config", None), getattr(args, "sets", []), **direct)
    if step_check:
        check_step(args, params)
    return params


def check_step(args: argparse.Namespace, params: Params, speeds: Sequence[float] | None = None) -> None:
    """Refuse a dt above the run's limit (`simulate.step_limit`), unless --force: then warn. An
    adaptive pair named by --integrator is held to none: its dt is only the sample grid."""
    from stickslip.model.analysis.limits import step_limit

    if getattr(args, "integrator", None) in ADAPTIVE:
        return
    limit = step_limit(params, tuple(speeds) if speeds else None)
    why = limit.refusal(params.dt)
    if why is None:
        return
    if not getattr(args, "force", False):
        suggested = _floor_2sig(limit.dt_max)
        if suggested < DT_MIN:  # never suggest a dt that the parameter check refuses
            raise CliError(
                f"{why}; even the smallest dt, {DT_MIN:g}, is too coarse for it: bring the stiffness or "
                "mass that makes it this fast nearer Table 1's ('stickslip params'), or --force to run anyway"
            )
        raise CliError(f"{why}; use --set dt={suggested:g} or smaller, or --force to run anyway")
    warn(args, f"{why}; running anyway (--force): expect wrong stick phases or a blow-up")


#: The in-memory trace of a run may take at most this fraction of the machine's memory.
TRACE_MEMORY_FRACTION = 0.5


def check_sampling(args: argparse.Namespace, params: Params, sample_every: int) -> None:
    """--sample-every against the run: enough samples, a trace that fits in memory, aliasing (warned)."""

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


def parse_range(text: str, flag: str = "--v") -> tuple[float, ...]:
    """START:STOP:N (N points, both ends included), or a single number; a CliError names ``flag``."""

    from stickslip.model.ensemble.sweep import MAX_POINTS

    parts = text.split(":")
    try:
        if len(parts) == 1:
            return (float(parts[0]),)
        if len(parts) != 3:
            raise ValueError
        start, stop, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise CliError(f"{flag} {text!r} is malformed: use START:STOP:N (e.g. 2:0.5:31)") from None
    if not 1 <= n <= MAX_POINTS or not (math.isfinite(start) and math.isfinite(stop)):
        raise CliError(f"{flag} {text!r}: N must be in [1, {MAX_POINTS:,}] and START, STOP finite")
    return tuple(float(x) for x in np.linspace(start, stop, n))


def parse_param(text: str) -> tuple[str, tuple[float, ...]]:
    """``--param KEY=START:STOP:N``: the key and its values (a CliError names the flag); whether the
    key may be varied is the command's to check."""
    name, sep, rng = text.partition("=")
    key = name.strip()
    if not sep or not key:
        raise CliError(f"--param {text!r} is malformed: use KEY=START:STOP:N (e.g. delta=10:20:6)")
    return key, parse_range(rng, f"--param {key}")
