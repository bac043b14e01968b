"""Subcommands that run the model headless: run, check, reproduce.

`run` records a run into a `.rrd` file and prints a one-screen summary; `check`
reads a recording back with Rerun's reader and recomputes the regime from the
recorded scalars; `reproduce` makes the paper's cases (see app/reproduce.py).
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING

from stickslip.model.description.params import SPECS

if TYPE_CHECKING:  # heavy modules, imported by the subcommands that need them
    import numpy as np
    from stickslip.app.rrd import Recording
    from stickslip.model.description.units import Units

EXIT_EXPECT = 1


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
        help="log the scalars every N RK4 steps (1 = every step; default 50)",
    )
    p.add_argument(
        "--frame-rate",
        type=float,
        default=None,
        metavar="F",
        help="mesh frames per unit of simulated time (default 10)",
    )
    p.add_argument("--exaggeration", type=float, default=None, help="scale of the drawn deflections")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument(
        "--wav",
        type=Path,
        default=None,
        metavar="FILE.wav",
        help="also write the run's sound in physical time (16-bit mono, 48 kHz; docs/sound.md)",
    )
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("check", help="recompute the regime from a recording's scalars")
    p.add_argument("recording", type=Path)
    p.add_argument(
        "--expect",
        choices=("stick-slip", "steady"),
        help="exit 1 unless the regime is this and the run is complete and ok",
    )
    p.add_argument(
        "--allow-incomplete",
        action="store_true",
        help="with --expect: judge an interrupted or cut-off run on the part recorded (a blow-up fails)",
    )
    p.add_argument(
        "--transient",
        type=float,
        default=0.5,
        metavar="FRACTION",
        help="fraction of the run skipped as transient (default 0.5)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("reproduce", help="the paper's cases as recordings, figures and a table")
    add_param_options(p)
    p.add_argument(
        "--out",
        type=Path,
        default=Path("recordings/paper"),
        help="output folder (created if missing; files of an earlier run there are overwritten)",
    )
    p.add_argument("--quick", action="store_true", help="shorter runs (for a smoke test)")
    p.set_defaults(func=cmd_reproduce)


# --- run ------------------------------------------------------------------------
class Progress:
    """A one-line progress bar on stderr; silent when stderr is not a terminal."""

    def __init__(self, t_end: float, enabled: bool | None = None) -> None:
        self.t_end = t_end
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.t0 = time.perf_counter()

    def start(self, sim: object) -> None:
        pass

    def chunk(self, chunk: object) -> None:
        if not self.enabled or not len(chunk.rows):  # type: ignore[attr-defined]
            return
        t = float(chunk.rows[-1, 0])  # type: ignore[attr-defined]
        frac = min(1.0, t / self.t_end)
        bar = "#" * int(30 * frac)
        rate = t / max(time.perf_counter() - self.t0, 1e-9)
        sys.stderr.write(f"\r[{bar:<30s}] t = {t:8.2f} / {self.t_end:g}  ({rate:,.0f} time units/s)")
        sys.stderr.flush()

    def end(self, result: object) -> None:
        if self.enabled:
            sys.stderr.write("\n")


_SIGNALLED: list[int] = []  # the signal that ended the run (for the exit code, 128 + its number)


def _terminate(signum: int, frame: FrameType | None) -> None:
    _SIGNALLED.append(signum)
    raise KeyboardInterrupt  # SIGTERM ends the run like Ctrl-C: cleanly, file complete


def cmd_run(args: argparse.Namespace) -> int:
    from stickslip.app.geometry import EXAGGERATION
    from stickslip.app.options import (
        EXIT_SIGINT,
        CliError,
        announce_run,
        check_sampling,
        finite,
        params_from_args,
    )
    from stickslip.app.paths import check_output_path
    from stickslip.app.recorder import FRAME_RATE, RecordingWriteError, RerunLogger
    from stickslip.app.sound import write_wav
    from stickslip.model.analysis.regime import summarize
    from stickslip.model.description.units import Units
    from stickslip.model.integration.simulate import simulate
    from stickslip.model.integration.warmup import compile_notice, warm_up

    params = params_from_args(
        args, v=args.v, decel=args.decel, t_end=args.t_end, model=args.model, friction=args.friction
    )
    if args.sample_every < 1:
        raise CliError(f"--sample-every={args.sample_every}: must be an integer >= 1")
    check_sampling(args, params, args.sample_every)
    announce_run(args, params)
    frame_rate = FRAME_RATE if args.frame_rate is None else args.frame_rate
    finite("--frame-rate", frame_rate)
    exaggeration = EXAGGERATION if args.exaggeration is None else args.exaggeration
    finite("--exaggeration", exaggeration, lo_open=False)
    args.out = check_output_path(args.out, suffix=".rrd", flag="--out")
    wav = None if args.wav is None else check_output_path(args.wav, suffix=".wav", flag="--wav")
    if wav is not None and params.t_end < 3 * args.sample_every * params.dt:
        raise CliError(
            f"--wav {wav}: t_end={params.t_end:g} gives too few samples to sound: t_end must be >= "
            f"3 * sample_every * dt = {3 * args.sample_every * params.dt:g}"
        )
    notice = compile_notice(params)
    if notice is not None:  # a fresh clone or an edited model: say why the first run waits
        print(f"stickslip run: {notice}", file=sys.stderr, flush=True)
    compile_s = warm_up(params)  # compile (or load) here, so that wall_s and steps/s time the run alone
    logger = RerunLogger(
        args.out, frame_rate=frame_rate, exaggeration=exaggeration, properties={"command": " ".join(sys.argv)}
    )
    _SIGNALLED.clear()  # a second run in the same process starts unsignalled
    previous = signal.signal(signal.SIGTERM, _terminate)
    wall0 = time.perf_counter()
    try:
        result = simulate(params, observers=(logger, Progress(params.t_end)), sample_every=args.sample_every)
    except RecordingWriteError as exc:  # disk full, file system gone read-only: stop, keep what is written
        logger.close_quietly()
        raise CliError(f"{exc} (the part written is readable: stickslip check {args.out})") from None
    finally:
        signal.signal(signal.SIGTERM, previous)
    wall = time.perf_counter() - wall0
    s = summarize(result["t"], result["x_u"], result["stick_u"])
    size = args.out.stat().st_size if args.out.exists() else 0
    summary = {
        **s.as_dict(),
        "status": result.status,
        "message": result.message,
        "model": params.model,
        "friction": params.friction,
        "v0": params.v,
        "decel": params.decel,
        "wall_s": wall,
        "compile_s": compile_s,
        "steps": result.steps,
        "steps_per_s": result.steps / wall,
        "recording": str(args.out),
        "recording_mb": size / 1e6,
    }
    if result.status == "blowup":  # the statistics of a diverged run describe no regime
        summary["regime"] = "blowup"
    units = Units.of(params)
    summary.update(
        duration=result.t_end,
        duration_s_physical=units.seconds(result.t_end),
        dominant_hz_physical=units.hz(s.dominant_hz),
        amplitude_mm=units.x_mm(s.amplitude),
        second_per_unit=units.second_per_unit,
    )
    if wav is not None and len(result.trace) >= 4:  # fewer only when the run blew up at once
        try:
            summary["wav"] = write_wav(wav, result.trace, params)
        except OSError as exc:
            raise CliError(f"--wav {wav}: cannot write ({exc.strerror})") from None
        except ValueError as exc:
            raise CliError(f"--wav {wav}: {exc}") from None
        if summary["wav"].get("note"):
            print(f"stickslip run: warning: --wav {wav}: {summary['wav']['note']}", file=sys.stderr)
        if summary["wav"]["clipped_samples"]:
            print(
                f"stickslip run: warning: --wav {wav}: {summary['wav']['clipped_samples']:,} samples clipped "
                f"(beyond 0 dBFS = {summary['wav']['a_ref_m_s2']:g} m/s^2)",
                file=sys.stderr,
            )
    if args.json:
        print(json.dumps(summary, indent=2, default=_json_default))
    else:
        print(_run_text(summary))
    if result.status == "blowup":
        print(f"stickslip run: error: {result.message}", file=sys.stderr)
        return 1
    if result.status == "interrupted":
        return 128 + _SIGNALLED[-1] if _SIGNALLED else EXIT_SIGINT
    return 0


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
            f"  dominant      {s['dominant_hz']:.3f} cycles per unit = {_hz_text(s['dominant_hz_physical'])}",
            f"  amplitude     {s['amplitude']:.4g} = {s['amplitude_mm']:.4g} mm "
            f"(half peak-to-peak of x1 = X1/L; x1 in [{s['x1_min']:.4g}, {s['x1_max']:.4g}])",
            f"  wall time     {s['wall_s']:.2f} s, {s['steps']:,} RK4 steps, "
            f"{s['steps_per_s'] / 1e6:.2f} M steps/s (logging included; kernels compiled or "
            f"loaded in {s['compile_s']:.1f} s before, not counted)",
            f"  recording     {s['recording']} ({s['recording_mb']:.1f} MB)",
            *([_wav_text(s["wav"])] if s.get("wav") else []),
        ]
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


# --- check ----------------------------------------------------------------------
#: What `check` reports as `status`: the run's own (ok, blowup, interrupted) or cut-off.
CHECK_STATUSES = ("ok", "blowup", "interrupted", "cut-off")


def cmd_check(args: argparse.Namespace) -> int:
    """Recompute the regime of a recording, read as far as it is consistent; say how the run ended."""
    from stickslip.app.options import CliError
    from stickslip.app.rrd import RecordingError, read
    from stickslip.model.analysis.regime import summarize

    if not 0.0 <= args.transient < 1.0:
        raise CliError(f"--transient={args.transient}: must be in [0, 1)")
    try:
        rec = read(args.recording, entities=("pads/upper/x", "pads/upper/stick"))
    except RecordingError as exc:
        raise CliError(str(exc)) from None
    t, x, stick = _check_series(rec)
    status = rec.status
    t_stop = float(rec.result.get("t_end", math.nan)) if rec.complete else math.nan
    if not math.isfinite(t_stop):
        t_stop = float(t[-1]) if len(t) else 0.0
    s = summarize(t, x, stick, transient_fraction=args.transient) if len(t) >= 2 else None
    if status == "blowup":
        regime, detail = "blowup", "no regime: the run blew up"
    elif s is None:
        regime, detail = "unknown", "too few samples to tell"
    else:
        regime, detail = ("stick-slip" if s.regime == "stick-slip" else "steady"), s.regime
    dominant = s.dominant_hz if s is not None and math.isfinite(s.dominant_hz) and s.dominant_hz > 0 else None
    units = _recording_units(rec)
    out: dict[str, object] = {
        "regime": regime,
        "detail": detail,
        "status": status,
        "complete": rec.complete,
        "t_stop": t_stop,
        "message": rec.result.get("message"),
        "stick_fraction": s.stick_fraction if s else None,
        "dominant_hz": dominant,
        "dominant_hz_physical": units.hz(dominant) if units and dominant is not None else None,
        "duration": t_stop,
        "duration_s_physical": units.seconds(t_stop) if units else None,
        "amplitude": s.amplitude if s else None,
        "x1_min": s.x1_min if s else None,
        "x1_max": s.x1_max if s else None,
        "period": s.period if s else None,
        "t_start": s.t_start if s else None,
        "t_end": s.t_end if s else None,
        "window": (
            f"t in [{s.t_start:.6g}, {s.t_end:.6g}] (the run after its first {100 * args.transient:.0f} %)"
            if s
            else None
        ),
        "samples": len(t),
        "torn": rec.torn,
        "trimmed_samples": rec.trimmed,
        "friction": rec.properties.get("params", {}).get("friction"),
        "model": rec.properties.get("params", {}).get("model"),
        "code_version": rec.properties.get("run", {}).get("code_version"),
    }
    if status == "cut-off":
        why = rec.result.get("message") or "no end-of-run record"
        out["note"] = (
            f"the recording was cut off at t = {t_stop:.6g} ({why}); read as far as it is consistent"
            + (" (a torn last message skipped)" if rec.torn else "")
            + (f" ({rec.trimmed} samples past the common end trimmed)" if rec.trimmed else "")
        )
    out = {k: None if isinstance(v, float) and not math.isfinite(v) else v for k, v in out.items()}
    if args.json:
        print(json.dumps(out, indent=2, default=_json_default))
    else:
        print(_check_text(args.recording, out))
    return _check_expect(args, out)


def _check_series(rec: Recording) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """t, x1 and stick1 of a recording, on their common samples (empty where the file has none)."""
    import numpy as np

    series = [rec.scalars.get(e) for e in ("pads/upper/x", "pads/upper/stick")]
    if any(s is None for s in series):
        empty = np.zeros(0)
        return empty, empty, empty
    (t, x), (ts, stick) = series
    n = min(len(t), len(ts))
    return t[:n], x[:n], stick[:n]


def _recording_units(rec: Recording) -> Units | None:
    """`Units` of the recording's own parameters (None if they do not make a valid Params)."""
    from stickslip.model.description.params import ParamError, Params
    from stickslip.model.description.units import Units

    props = rec.properties.get("params") or {}
    try:
        return Units.of(Params(dict(props)))
    except (ParamError, TypeError, ValueError, KeyError):
        return None


def _check_text(path: Path, out: dict) -> str:
    status = out["status"]
    head = f"{path}: {out['regime']} ({out['detail']})"
    if status != "ok":
        head += f"  [{str(status).upper()} at t = {out['t_stop']:.6g}]"
    lines = [head]
    if status not in ("ok", "cut-off") and out.get("message"):
        lines.append(f"  {out['message']}")
    if out["stick_fraction"] is None:
        lines.append(f"  {out['samples']} samples: too few to judge")
    else:
        lines.append(f"  {out['window']}, {out['samples']:,} samples")
    if out["stick_fraction"] is not None:
        dom = out["dominant_hz"]
        phys = out["dominant_hz_physical"]
        dom_text = "none" if dom is None else f"{dom:.3f} Hz" + (f" ({phys:,.0f} Hz physical)" * bool(phys))
        lines.append(
            f"  stick time {100 * out['stick_fraction']:.1f} %, dominant {dom_text}, "
            f"amplitude {out['amplitude']:.4g}, x1 in [{out['x1_min']:.4g}, {out['x1_max']:.4g}]"
        )
    if out.get("note"):
        lines.append(f"  note: {out['note']}")
    return "\n".join(lines)


def _check_expect(args: argparse.Namespace, out: dict) -> int:
    """0, or EXIT_EXPECT with one line on stderr when --expect is not met."""
    if not args.expect:
        return 0
    status, where = out["status"], f"t = {out['t_stop']:.6g}"
    if status == "blowup":
        why = f"the run blew up at {where}"
    elif not (status == "ok" and out["complete"]) and not args.allow_incomplete:
        why = f"the run is {status} at {where}, not complete (--allow-incomplete judges the part recorded)"
    elif out["regime"] != args.expect:
        why = f"the recording shows {out['regime']}"
    else:
        return 0
    print(f"stickslip check: expected {args.expect}, but {why}", file=sys.stderr)
    return EXIT_EXPECT


# --- reproduce -------------------------------------------------------------------
def cmd_reproduce(args: argparse.Namespace) -> int:
    from stickslip.app.options import CliError, params_from_args
    from stickslip.app.paths import check_output_dir
    from stickslip.app.recorder import RecordingWriteError
    from stickslip.app.reproduce import reproduce

    params = params_from_args(args)
    out = check_output_dir(args.out, flag="--out")
    try:
        reproduce(params, out, quick=args.quick)
    except RecordingWriteError as exc:
        raise CliError(str(exc)) from None
    except OSError as exc:  # a figure or the table could not be written
        from stickslip.app.paths import os_reason

        raise CliError(f"--out {out}: {exc.filename or out}: {os_reason(exc)}") from None
    return 0
