"""`stickslip check`: recompute the regime from a recording's own scalars, and say how the run ended.

The recording is read back with Rerun's reader (`stickslip.app.recording.rrd.read`), as far as it is
consistent: a cut-off file (a kill, a full disk) is judged on the part written and reported as
``cut-off``. The regime is recomputed from the recorded x1 and stick flag (`summarize`), never taken
from the file; `--expect` turns the verdict into an exit code for scripts and CI (1 when not met).
Heavy modules are imported inside the functions.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from stickslip.app.options import CliError
from stickslip.model.analysis.regime import summarize
from stickslip.model.description.params import ParamError, Params

if TYPE_CHECKING:  # heavy modules, imported by the functions that need them
    import numpy as np

    from stickslip.app.recording.rrd import Recording
    from stickslip.model.description.units import Units

EXIT_EXPECT = 1


#: The regimes `--expect` can ask for (`analysis.regime.Regime`; a blow-up always fails), written
#: out so the CLI starts without numpy: tests/test_regime.py checks them against Regime.
EXPECTABLE = ("steady", "decaying", "oscillating", "stick-slip")
#: What each regime says of the recorded window.
DETAIL = {
    "steady": "the pads at rest relative to the equilibrium",
    "decaying": "an oscillation dying out towards the equilibrium",
    "oscillating": "a sustained oscillation without sticking",
    "stick-slip": "the pads stick and slip",
}


#: The fraction of a run skipped as transient before the regime is judged.
TRANSIENT = 0.5


def register(sub: argparse._SubParsersAction, add_param_options: Callable) -> None:
    p = sub.add_parser("check", help="recompute the regime from a recording's scalars")
    p.add_argument("recording", type=Path)
    p.add_argument(
        "--expect",
        choices=EXPECTABLE,
        help="exit 1 unless the regime (analysis.regime.classify) is this and the run is complete and ok",
    )
    p.add_argument(
        "--allow-incomplete",
        action="store_true",
        help="with --expect: judge an interrupted or cut-off run on the part recorded (a blow-up fails)",
    )
    p.add_argument(
        "--transient",
        type=float,
        default=TRANSIENT,
        metavar="FRACTION",
        help=f"fraction of the run skipped as transient (default {TRANSIENT})",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_check)


def _json_default(value: object) -> object:
    return None if isinstance(value, float) and not math.isfinite(value) else str(value)


#: What `check` reports as `status`: the run's own (ok, blowup, interrupted) or cut-off.
CHECK_STATUSES = ("ok", "blowup", "interrupted", "cut-off")


def cmd_check(args: argparse.Namespace) -> int:
    """Recompute the regime of a recording, read as far as it is consistent; say how the run ended."""
    from stickslip.app.recording.rrd import RecordingError

    if not 0.0 <= args.transient < 1.0:
        raise CliError(f"--transient={args.transient}: must be in [0, 1)")
    try:
        out = check_summary(args.recording, args.transient)
    except RecordingError as exc:
        raise CliError(str(exc)) from None
    if args.json:
        print(json.dumps(out, indent=2, default=_json_default))
    else:
        print(_check_text(args.recording, out))
    return _check_expect(args, out)


def check_summary(path: str | Path, transient: float = TRANSIENT) -> dict[str, object]:
    """What `stickslip check` reports of a recording (its keys are the `--json` object's): how the
    run ended and the regime recomputed from its own scalars after the first ``transient``
    fraction. A file that cannot be read raises `RecordingError` (one line)."""
    from stickslip.app.recording.rrd import read

    rec = read(path, entities=("pads/upper/x", "pads/upper/stick"))
    t, x, stick = _check_series(rec)
    status = rec.status
    t_end = rec.result.get("t_end", math.nan)
    t_stop = float(t_end) if rec.complete and isinstance(t_end, int | float | str) else math.nan
    if not math.isfinite(t_stop):
        t_stop = float(t[-1]) if len(t) else 0.0
    s = summarize(t, x, stick, transient_fraction=transient) if len(t) >= 2 else None
    if status == "blowup":
        regime, detail = "blowup", "no regime: the run blew up"
    elif s is None:
        regime, detail = "unknown", "too few samples to tell"
    else:
        regime, detail = str(s.regime), DETAIL[str(s.regime)]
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
            f"t in [{s.t_start:.6g}, {s.t_end:.6g}] (the run after its first {100 * transient:.0f} %)"
            if s
            else None
        ),
        "samples": len(t),
        "torn": rec.torn,
        "trimmed_samples": rec.trimmed,
        "friction": rec.properties.get("params", {}).get("friction"),
        "model": rec.properties.get("params", {}).get("model"),
        "code_version": rec.properties.get("run", {}).get("code_version"),
        "thinning": _thinning(rec),
    }
    if status == "cut-off":
        why = rec.result.get("message") or "no end-of-run record"
        out["note"] = (
            f"the recording was cut off at t = {t_stop:.6g} ({why}); read as far as it is consistent"
            + (" (a torn last message skipped)" if rec.torn else "")
            + (f" ({rec.trimmed} samples past the common end trimmed)" if rec.trimmed else "")
        )
    return {k: None if isinstance(v, float) and not math.isfinite(v) else v for k, v in out.items()}


def _check_series(rec: Recording) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """t, x1 and stick1 of a recording, on their common samples (empty where the file has none)."""

    xs, sticks = (rec.scalars.get(e) for e in ("pads/upper/x", "pads/upper/stick"))
    if xs is None or sticks is None:
        empty = np.zeros(0)
        return empty, empty, empty
    (t, x), (ts, stick) = xs, sticks
    n = min(len(t), len(ts))
    return t[:n], x[:n], stick[:n]


def _recording_units(rec: Recording) -> Units | None:
    """`Units` of the recording's own parameters (None if they do not make a valid Params)."""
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
        khz = f" = {phys / 1e3:.3f} kHz" if phys else ""
        dom_text = "none" if dom is None else f"{dom:.3f} cycles/unit{khz}"
        lines.append(
            f"  stick time {100 * out['stick_fraction']:.1f} %, dominant {dom_text}, "
            f"amplitude {out['amplitude']:.4g}, x1 in [{out['x1_min']:.4g}, {out['x1_max']:.4g}]"
        )
    thin = out.get("thinning")
    if thin and thin["thinned"]:
        budget, nyq = thin["budget_rows_per_wall_s"], thin["nyquist_min"]
        lines.append(
            f"  thinned while recorded (live budget {budget:g} rows per wall second): at most 1 in "
            f"{thin['stride_max']} samples, {thin['rows_kept']:,} of {thin['rows_in']:,} rows kept; spacing "
            f"up to {thin['spacing_max']:.3g} time units"
            + (f" (frequencies above {nyq:.3g} cycles/unit alias)" if nyq else "")
        )
    if out.get("note"):
        lines.append(f"  note: {out['note']}")
    return "\n".join(lines)


def _thinning(rec: Recording) -> dict[str, object] | None:
    """How a live recording's rows were thinned (its `thinning` property; None if it has none)."""
    thin = rec.properties.get("thinning")
    if not thin:
        return None
    sample_dt = float(rec.properties.get("run", {}).get("sample_dt", 0.0) or 0.0)  # type: ignore[arg-type]
    stride = int(thin.get("stride_max", 1) or 1)  # type: ignore[call-overload]
    out = dict(thin)
    out["sample_dt"] = sample_dt
    out["spacing_max"] = stride * sample_dt
    out["nyquist_min"] = 1.0 / (2.0 * stride * sample_dt) if sample_dt > 0 else None
    return out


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
