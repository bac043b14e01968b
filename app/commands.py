"""Subcommands that run the model headless and record it: run and reproduce.

`run` records one run into a `.rrd` file (`stickslip.app.recording.recorder.RerunLogger`), optionally its
sound as a WAV, and prints a one-screen summary in the paper's and in physical units; SIGTERM ends it
like Ctrl-C, with the file complete. `reproduce` makes the paper's cases (the work is in
`stickslip.app.reproduce`). Reading a recording back is `stickslip check`
(`stickslip.app.check_command`). Heavy modules are imported by the functions that need them.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from stickslip.app.options import (
    CliError,
    Integration,
    add_integrator_options,
    announce_run,
    check_sampling,
    finite,
    integration_from_args,
    params_from_args,
)
from stickslip.app.paths import check_output_dir, check_output_path, os_reason
from stickslip.app.progress import Progress
from stickslip.app.signals import Interrupts
from stickslip.model.analysis.regime import summarize
from stickslip.model.description.params import SPECS, ParamError
from stickslip.model.systems.build import build

if TYPE_CHECKING:
    from stickslip.model.description.params import Params
    from stickslip.model.integration.simulate import Result


def register(sub: argparse._SubParsersAction, add_param_options: Callable) -> None:
    p = sub.add_parser("run", help="run headless and record to a .rrd file")
    add_param_options(p)
    p.add_argument("--v", type=float, help="initial disc speed v0 (dimensionless)")
    p.add_argument("--decel", type=float, help="disc acceleration a-bar (negative brakes)")
    p.add_argument("--t-end", type=float, help="end time (dimensionless)")
    p.add_argument("--model", choices=SPECS["model"].choices, help="reduced (Eq. 9) or fd (Sec. 2.1)")
    p.add_argument("--friction", choices=SPECS["friction"].choices, help="sign law of the friction")
    p.add_argument(
        "--out",
        type=Path,
        default=Path("recordings/run.rrd"),
        help="recording to write (default recordings/run.rrd; an existing file is overwritten)",
    )
    p.add_argument(
        "--sample-every",
        type=int,
        default=50,
        metavar="N",
        help="log the scalars every N steps of dt (1 = every step; default 50); the adaptive integrators "
        "write the same grid of dt from their dense output",
    )
    p.add_argument(
        "--frame-rate",
        type=float,
        default=None,
        metavar="F",
        help="mesh frames per unit of simulated time (default the recorder's FRAME_RATE, 10, or the sampling "
        "rate where that is lower)",
    )
    p.add_argument("--exaggeration", type=float, default=None, help="scale of the drawn deflections")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    add_integrator_options(p)
    p.add_argument(
        "--wav",
        type=Path,
        default=None,
        metavar="FILE.wav",
        help="also write the run's sound in physical time (16-bit mono, 48 kHz; docs/sound.md)",
    )
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("reproduce", help="the paper's cases as recordings, figures and a table")
    add_param_options(p)
    p.add_argument(
        "--out",
        type=Path,
        default=Path("recordings/paper"),
        help="output folder (created if missing; files of an earlier run there are overwritten)",
    )
    p.add_argument("--quick", action="store_true", help="shorter runs (for a smoke test)")
    add_integrator_options(
        p, where=": the paper's runs (Figs. 5, 6, 9, 10); Fig. 8's sweeps stay the ensemble's RK4 lanes",
    )  # fmt: skip
    p.set_defaults(func=cmd_reproduce)


def check_integrator(params: Params, how: Integration) -> None:
    """An adaptive pair the model or law cannot run (the sgn law),
    or RK4's dt on the FD disc's grid (`System.rk4_check`): one line, checked before anything is
    compiled or written."""
    if not how.adaptive:
        check = build(params).rk4_check
        if check is not None:
            check(params)  # ParamError: one line, exit 2
    else:
        from stickslip.model.integration.adaptive import AdaptiveStepper

        try:
            AdaptiveStepper(build(params), how.integrator, how.rtol, how.atol)
        except ParamError as exc:
            said = str(exc).replace(f"integrator={how.integrator}", f"--integrator {how.integrator}", 1)
            raise CliError(said) from None  # the model's reason


# --- run ------------------------------------------------------------------------
@dataclass(frozen=True)
class RunPlan:
    """What `stickslip run` will do, every option checked (one line each) before any work."""

    params: Params
    out: Path
    wav: Path | None
    sample_every: int
    frame_rate: float
    exaggeration: float
    integrator: str
    rtol: float
    atol: float


def cmd_run(args: argparse.Namespace) -> int:
    """A headless run recorded to --out: plan, compile, integrate, summarise, sound, report."""

    plan = _run_plan(args)
    compile_s = _compile(plan)
    with Interrupts() as stop:  # SIGTERM ends the run like Ctrl-C: cleanly, the file complete
        result, wall = _integrate(plan)
    summary = _summary(plan, result, wall, compile_s)
    if plan.wav is not None and len(result.trace) >= 4:  # fewer only when the run blew up at once
        summary["wav"] = _sound(plan.wav, result)
    print(json.dumps(summary, indent=2, default=_json_default) if args.json else _run_text(summary))
    if result.status == "blowup":
        print(f"stickslip run: error: {result.message}", file=sys.stderr)
        return 1
    return stop.code if result.status == "interrupted" else 0


def _run_plan(args: argparse.Namespace) -> RunPlan:
    """The options checked: parameters, sampling, integrator, frame rate, output paths."""
    from stickslip.app.geometry import EXAGGERATION
    from stickslip.app.recording.recorder import FRAME_RATE

    params = params_from_args(
        args, v=args.v, decel=args.decel, t_end=args.t_end, model=args.model, friction=args.friction
    )
    if args.sample_every < 1:
        raise CliError(f"--sample-every={args.sample_every}: must be an integer >= 1")
    check_sampling(args, params, args.sample_every)
    how = integration_from_args(args)
    check_integrator(params, how)
    announce_run(args, params)
    sample_rate = 1.0 / (args.sample_every * params.dt)  # a mesh frame is drawn from a logged sample
    frame_rate = min(FRAME_RATE, sample_rate) if args.frame_rate is None else args.frame_rate
    finite("--frame-rate", frame_rate)
    if frame_rate > sample_rate:
        raise CliError(
            f"--frame-rate {frame_rate:g}: must be at most the sampling rate 1 / (sample_every * dt) = "
            f"{sample_rate:g} per time unit (a frame is drawn from a sample); lower it or --sample-every"
        )
    exaggeration = EXAGGERATION if args.exaggeration is None else args.exaggeration
    finite("--exaggeration", exaggeration, lo_open=False)
    out = check_output_path(args.out, suffix=".rrd", flag="--out")
    wav = None if args.wav is None else check_output_path(args.wav, suffix=".wav", flag="--wav")
    if wav is not None and params.t_end < 3 * args.sample_every * params.dt:
        raise CliError(
            f"--wav {wav}: t_end={params.t_end:g} gives too few samples to sound: t_end must be >= "
            f"3 * sample_every * dt = {3 * args.sample_every * params.dt:g}"
        )
    return RunPlan(
        params, out, wav, args.sample_every, frame_rate, exaggeration, how.integrator, how.rtol, how.atol
    )


def _compile(plan: RunPlan) -> float:
    """Compile (or load) the kernels before the timed run, saying why a first run waits."""
    from stickslip.model.integration.simulate import simulate
    from stickslip.model.integration.warmup import compile_notice, warm_up

    notice = compile_notice(plan.params)
    if notice is not None:  # a fresh clone or an edited model
        print(f"stickslip run: {notice}", file=sys.stderr, flush=True)
    compile_s = warm_up(plan.params, rk4=plan.integrator == "rk4")
    if plan.integrator != "rk4":  # the adaptive kernel too (a few steps)
        t0 = time.perf_counter()
        simulate(plan.params.with_(t_end=10 * plan.params.dt), integrator=plan.integrator, keep_trace=False)
        compile_s += time.perf_counter() - t0
    return compile_s


def _integrate(plan: RunPlan) -> tuple[Result, float]:
    """The run, into the recording at plan.out; a disk that fails is one line, the part written kept."""
    from stickslip.app.recording.recorder import RecordingWriteError, RerunLogger
    from stickslip.model.integration.simulate import simulate

    logger = RerunLogger(plan.out, frame_rate=plan.frame_rate, exaggeration=plan.exaggeration,
                         properties={"command": " ".join(sys.argv)})  # fmt: skip
    progress = Progress("run", plan.params.t_end, unit="time units", millions=False)
    wall0 = time.perf_counter()
    try:
        result = simulate(plan.params, observers=(logger, progress), sample_every=plan.sample_every,
                          integrator=plan.integrator, rtol=plan.rtol, atol=plan.atol)  # fmt: skip
    except RecordingWriteError as exc:  # disk full, file system gone read-only: stop, keep what is written
        logger.close_quietly()
        written = plan.out.exists() and logger.batches > 0  # a refused open wrote nothing
        hint = f"the part written is readable: stickslip check {plan.out}" if written else "nothing recorded"
        raise CliError(f"{exc} ({hint})") from None
    return result, time.perf_counter() - wall0


def _summary(plan: RunPlan, result: Result, wall: float, compile_s: float) -> dict[str, object]:
    """`run --json`'s object: the regime of the run after its transient, in both unit systems."""
    from stickslip.model.description.units import Units, scale_note

    params = plan.params
    s = summarize(result["t"], result["x_u"], result["stick_u"])
    size = plan.out.stat().st_size if plan.out.exists() else 0
    units = Units.of(params)
    summary: dict[str, object] = {
        **s.as_dict(),
        "status": result.status,
        "message": result.message,
        "model": params.model,
        "friction": params.friction,
        "v0": params.v,
        "decel": params.decel,
        "wall_s": wall,
        "compile_s": compile_s,
        "grid_steps": result.steps,
        "steps_per_s": result.steps / wall,
        **result.stats,
        "recording": str(plan.out),
        "recording_mb": size / 1e6,
        "duration": result.t_end,
        "duration_s_physical": units.seconds(result.t_end),
        "dominant_hz_physical": units.hz(s.dominant_hz),
        "amplitude_mm": units.x_mm(s.amplitude),
        "second_per_unit": units.second_per_unit,
        "physical_scale": scale_note(units, params.v if params.v > 0.0 else 1.0),
    }
    if result.status == "blowup":  # the statistics of a diverged run describe no regime
        summary["regime"] = "blowup"
    return summary


def _sound(wav: Path, result: Result) -> dict[str, float | int | str]:
    """The run's sound written to ``wav`` (docs/sound.md), with a warning for clipped samples."""
    from stickslip.app.sound import write_wav

    try:
        stats = write_wav(wav, result.trace, result.params)
    except OSError as exc:
        raise CliError(f"--wav {wav}: cannot write ({exc.strerror})") from None
    except ValueError as exc:
        raise CliError(f"--wav {wav}: {exc}") from None
    if stats.get("note"):
        print(f"stickslip run: warning: --wav {wav}: {stats['note']}", file=sys.stderr)
    if stats["clipped_samples"]:
        print(
            f"stickslip run: warning: --wav {wav}: {stats['clipped_samples']:,} samples clipped "
            f"(beyond 0 dBFS = {stats['a_ref_m_s2']:g} m/s^2)",
            file=sys.stderr,
        )
    return stats


def _json_default(value: object) -> object:
    return None if isinstance(value, float) and not math.isfinite(value) else str(value)


def _run_text(s: dict) -> str:
    return "\n".join(
        [
            f"stickslip run: {s['status']} - {s['message']}",
            f"  model {s['model']}, friction law '{s['friction']}', v0 = {s['v0']:g}, a-bar = {s['decel']:g}",
            f"  window        t in [{s['t_start']:.2f}, {s['t_end']:.2f}] (after the transient)",
            f"  regime        {s['regime']}",
            f"  stick time    {100 * s['stick_fraction']:.1f} % of the window",
            f"  duration      {s['duration']:g} units = {_seconds_text(s['duration_s_physical'])} "
            f"(1 unit = 1/sqrt(eta0) = {_seconds_text(s['second_per_unit'])})",
            "  dominant      "
            + (
                f"{s['dominant_hz']:.3f} cycles per unit = {_hz_text(s['dominant_hz_physical'])}"
                if s["dominant_hz"] > 0.0
                else "none (no oscillation in the window)"
            ),
            f"  amplitude     {s['amplitude']:.4g} = {s['amplitude_mm']:.4g} mm "
            f"(half peak-to-peak of x1 = X1/L; x1 in [{s['x1_min']:.4g}, {s['x1_max']:.4g}])",
            f"  wall time     {s['wall_s']:.2f} s, {_steps_text(s)} (logging included; kernels "
            f"compiled or loaded in {s['compile_s']:.1f} s before, not counted)",
            f"  recording     {s['recording']} ({s['recording_mb']:.1f} MB)",
            f"  units         {s['physical_scale']}",
            *([_wav_text(s["wav"])] if s.get("wav") else []),
        ]
    )


def _steps_text(s: dict) -> str:
    """The integrator's work: RK4's steps and rate, or an adaptive pair's steps, evaluations and events."""
    if s["integrator"] == "rk4":
        return f"{s['grid_steps']:,} RK4 steps, {s['steps_per_s'] / 1e6:.2f} M steps/s"
    steps = s["steps"]
    return (
        f"{steps['accepted']:,} {s['integrator']} steps ({steps['rejected']:,} rejected, rtol {s['rtol']:g}, "
        f"atol {s['atol']:g}), {s['rhs_evals']:,} field evaluations, {s['events']:,} switches located"
    )


def _seconds_text(seconds: float) -> str:
    """A physical duration in ms below 1 s, else in s."""
    return f"{1e3 * seconds:.4g} ms" if abs(seconds) < 1.0 else f"{seconds:.4g} s"


def _hz_text(hz: float) -> str:
    """A physical frequency in Hz below 1 kHz, else in kHz."""
    return f"{hz:.4g} Hz" if abs(hz) < 1e3 else f"{hz / 1e3:.4g} kHz"


def _wav_text(w: dict) -> str:
    clipped = f", {w['clipped_samples']:,} samples CLIPPED" if w["clipped_samples"] else ", none clipped"
    return (
        f"  sound         {w['path']} ({_seconds_text(w['duration_s'])} at {w['sample_rate'] / 1e3:g} kHz, "
        f"RMS {w['rms_dbfs']:.1f} dBFS, peak {w['peak_dbfs']:.1f} dBFS; 0 dBFS = {w['a_ref_m_s2']:g} m/s^2"
        f"{clipped})" + (f"\n  sound note    {w['note']}" if w.get("note") else "")
    )


# --- reproduce -------------------------------------------------------------------
def cmd_reproduce(args: argparse.Namespace) -> int:
    from stickslip.app.recording.writer import RecordingWriteError
    from stickslip.app.reproduce import reproduce

    params = params_from_args(args)
    how = integration_from_args(args)
    check_integrator(params, how)
    out = check_output_dir(args.out, flag="--out")
    try:
        reproduce(params, out, quick=args.quick, how=how)
    except RecordingWriteError as exc:
        raise CliError(str(exc)) from None
    except OSError as exc:  # a figure or the table could not be written
        raise CliError(f"--out {out}: {exc.filename or out}: {os_reason(exc)}") from None
    return 0
