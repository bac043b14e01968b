"""`stickslip reproduce`: the paper's cases as recordings, PNG figures and a table.

Fig. 5 (v = 2), Fig. 6 (v = 1), Fig. 9 (phase portraits), Fig. 10 (braking at
a-bar = -0.005 and -0.002), and `paper-vs-stickslip.md`. Fig. 8 (the
bifurcation diagram) comes from the sweep module (`stickslip.app.sweep.cli.fig8`). The
extended Fig. 8 (`extended_fig8`) adds the continued cycles, stable and unstable, with
the Hopf, grazing and fold speeds (`stickslip continue`'s modules). Each row of the table
states its criterion and its kind follows from it (`table_rows`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from stickslip.app.continuation.outputs import draw_png, json_summary
from stickslip.app.continuation.rrd import write_recording
from stickslip.app.continuation.run import Run, Task, run_task
from stickslip.app.options import Integration
from stickslip.app.recording.recorder import RerunLogger
from stickslip.app.sweep import cli as sweep
from stickslip.model.analysis import stability
from stickslip.model.analysis.regime import STEADY_AMPLITUDE, spectrum, stick_intervals, summarize
from stickslip.model.description.params import Params
from stickslip.model.description.units import Units
from stickslip.model.integration.simulate import Result, simulate

if TYPE_CHECKING:
    from stickslip.model.ensemble.sweep_result import SweepResult

BRAKING = (-0.005, -0.002)
EQUAL_SPEED = 0.6  # braking amplitudes compared at this instantaneous speed (docs/model.md)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _record(
    params: Params,
    path: Path,
    t_end: float,
    sample_every: int = 50,
    frame_rate: float = 10.0,
    how: Integration = Integration(),
) -> Result:
    logger = RerunLogger(
        path, frame_rate=frame_rate, properties={"case": path.stem, "integrator": how.said()}
    )
    r = simulate(
        params, t_end=t_end, observers=(logger,), sample_every=sample_every,
        integrator=how.integrator, rtol=how.rtol, atol=how.atol,
    )  # fmt: skip
    if not r.ok:
        raise RuntimeError(f"{path.stem}: {r.message}")
    return r


#: Fig. 6's panel (b): the disc's W over the last this many time units (~15 stick-slip cycles at
#: v = 1): over the whole run its ~300 cycles alias into a moiré at the figure's resolution.
W_WINDOW = 5.0
#: A phase portrait narrower than this (x1 or dx1/dt, half peak to peak: `regime.STEADY_AMPLITUDE`'s
#: scale) is steady sliding: drawn as its point on axes of at least `PORTRAIT_SPAN`, not as its
#: round-off magnified (Fig. 9 at v = 2 printed overlapping ticks like 0.0110741).
PORTRAIT_SPAN = 0.02


def _response_figure(r: Result, v: float, title: str, path: Path) -> None:
    """Figs. 5 and 6: x of the upper pad, the disc deflection, spectra of x and y."""
    plt = _plt()
    u = Units.of(r.params)
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    t = r["t"]
    t_label = f"t (dimensionless; 1 = {1e3 * u.second_per_unit:.3g} ms)"
    ax[0, 0].plot(t, r["x_u"], lw=0.6)
    ax[0, 0].set(xlabel=t_label, ylabel="x1 = X1 / L", title="(a) x displacement of the upper pad")
    late = t >= t[-1] - W_WINDOW
    ax[0, 1].plot(t[late], r["w"][late], lw=0.9, color="tab:green", marker=".", ms=1.5)
    ax[0, 1].set(
        xlabel=t_label,
        ylabel="W / h under the pads",
        title=f"(b) transverse deflection of the disc (last {W_WINDOW:g} time units)",
    )
    half = t >= t[-1] / 2
    for a, ch, lab in ((ax[1, 0], "x_u", "(c) spectrum of x1"), (ax[1, 1], "y_u", "(d) spectrum of y1")):
        f, amp = spectrum(t[half], r[ch][half])
        keep = (f > 0) & (f < 8)
        a.semilogy(f[keep], amp[keep] + 1e-16, lw=0.8)
        a.set(
            xlabel=f"frequency (cycles per time unit; 1 = {u.hz(1.0) / 1e3:.3g} kHz)",
            ylabel="amplitude (dimensionless)",
            title=lab,
        )
    fig.suptitle(f"{title}: v = {v:g} ({r.params.friction} friction law)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _phase_figure(runs: dict[float, Result], path: Path) -> None:
    from matplotlib.ticker import MaxNLocator

    plt = _plt()
    fig, ax = plt.subplots(1, len(runs), figsize=(5 * len(runs), 4.2))
    for a, (v, r) in zip(np.atleast_1d(ax), runs.items(), strict=True):
        half = r["t"] >= r["t"][-1] / 2
        x, xd = r["x_u"][half], r["xd_u"][half]
        a.plot(x, xd, lw=0.6)
        steady = max(np.ptp(x), np.ptp(xd)) / 2 <= STEADY_AMPLITUDE
        for lim, data in ((a.set_xlim, x), (a.set_ylim, xd)):
            mid, span = float(np.mean(data)), max(float(np.ptp(data)) * 1.1, PORTRAIT_SPAN)
            lim(mid - span / 2, mid + span / 2)
        if steady:
            a.plot(x[-1:], xd[-1:], "o", color="tab:blue")
            a.text(0.5, 0.9, "steady sliding: a point", transform=a.transAxes, ha="center")
        a.xaxis.set_major_locator(MaxNLocator(5))
        a.yaxis.set_major_locator(MaxNLocator(6))
        a.set(xlabel="x1 = X1 / L", ylabel="dx1/dt (dimensionless)", title=f"v = {v:g}")
    fig.suptitle("Fig. 9: phase portraits of the upper pad (second half of the run)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _braking_figure(runs: dict[float, Result], path: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(len(runs), 1, figsize=(11, 3.2 * len(runs)), sharex=False)
    for a, (decel, r) in zip(np.atleast_1d(ax), runs.items(), strict=True):
        a.plot(r["t"], r["x_u"], lw=0.4, label="x1")
        a.set(xlabel="t (dimensionless)", ylabel="x1 = X1 / L", title=f"a-bar = {decel:g}")
        b = a.twinx()
        b.plot(r["t"], r["v"], color="tab:red", lw=1.0, label="v")
        # a rotated lone "v" reads as ">": the words say what the axis is
        b.set_ylabel("disc speed v", color="tab:red")
        b.tick_params(axis="y", colors="tab:red")
    fig.suptitle("Fig. 10: braking from v0 = 2")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _braking_numbers(r: Result, decel: float, v0: float) -> dict[str, float]:
    iv = stick_intervals(r["t"], r["stick_u"])
    t_stop = v0 / -decel
    if not iv:
        return {"t_first": math.nan, "v_first": math.nan, "duration": 0.0, "amplitude": 0.0,
                "amplitude_at_v": math.nan}  # fmt: skip
    t_first = iv[0][0]
    m = (r["t"] >= t_first) & (r["t"] <= t_stop)
    at = np.abs(r["v"] - EQUAL_SPEED) < 0.01
    return {
        "t_first": t_first,
        "v_first": v0 + decel * t_first,
        "duration": t_stop - t_first,
        "amplitude": 0.5 * float(np.ptp(r["x_u"][m])),
        "amplitude_at_v": 0.5 * float(np.ptp(r["x_u"][at])) if at.any() else math.nan,
    }


def reproduce(
    params: Params, out: Path, quick: bool = False, how: Integration = Integration()
) -> dict[str, object]:
    """Run the paper's cases into ``out`` (Figs. 5, 6, 9, 10 and Fig. 8's sweeps integrated by
    ``how``: RK4 lanes or per-lane adaptive runs; the extended Fig. 8 is the tanh law's RK4 map);
    returns the numbers of the table."""
    out.mkdir(parents=True, exist_ok=True)
    t_end = 30.0 if quick else 100.0
    steady = {}
    for v, fig, name in ((2.0, "fig5", "Fig. 5"), (1.0, "fig6", "Fig. 6")):
        p = params.with_(v=v, decel=0.0)
        r = _record(p, out / f"{fig}_v{v:g}.rrd", t_end, how=how)
        _response_figure(r, v, name, out / f"{fig}.png")
        steady[v] = r
        print(f"  {fig}: {out / f'{fig}.png'}, {out / f'{fig}_v{v:g}.rrd'}")
    _phase_figure(steady, out / "fig9.png")
    print(f"  fig9: {out / 'fig9.png'}")
    braking: dict[float, Result] = {}
    for decel in BRAKING:
        v0 = 2.0
        t_stop = v0 / -decel
        p = params.with_(v=v0, decel=decel, init="equilibrium")
        braking[decel] = _record(
            p,
            out / f"fig10_a{decel:g}.rrd",
            t_stop + (10.0 if quick else 50.0),
            sample_every=200,
            frame_rate=1.0,
            how=how,
        )
    _braking_figure(braking, out / "fig10.png")
    print(f"  fig10: {out / 'fig10.png'}")

    numbers = _table_numbers(params, steady, braking)
    fig8 = _fig8(out, quick, params, how)
    (out / "paper-vs-stickslip.md").write_text(_table(numbers, fig8))
    print(f"  table: {out / 'paper-vs-stickslip.md'}")
    return numbers


def _fig8(out: Path, quick: bool, params: Params, how: Integration) -> dict:
    """Fig. 8 (the sweeps on ``how``'s integrator, `stickslip.app.sweep.cli.fig8`) and the extended
    Fig. 8 (the continuation with the same sweeps overlaid, `extended_fig8`)."""

    result = sweep.fig8_sweep(quick, params, how)
    numbers = sweep.fig8(out, quick=quick, result=result)
    numbers.update(extended_fig8(out, quick, params, result))
    return numbers


#: The extended Fig. 8: the speeds continued, where the branches start and the most points per
#: continuation (``--quick``: from the Hopf point only, fewer points).
EXTENDED_V = (0.5, 3.0)
EXTENDED_START = {False: "both", True: "hopf"}
EXTENDED_POINTS = {False: 200, True: 80}
#: The table's rows of the extended Fig. 8 that the paper has nothing to compare with.
EXTENDED_ROWS = (
    "grazing speed (the unstable cycle first sticks)",
    "fold of cycles (stick-slip cannot persist above)",
    "hysteresis width, fold − Hopf",
    "extended Fig. 8",
)


def extended_fig8(out: Path, quick: bool, params: Params, sweeps: SweepResult | None) -> dict[str, str]:
    """fig8_extended.png, .rrd and continuation.json: the cycles continued in v (tanh law) with Fig. 8's
    sweeps overlaid; the Hopf, grazing and fold speeds for the table."""

    task = Task(params, "tanh", None, *EXTENDED_V, EXTENDED_START[quick], EXTENDED_POINTS[quick])
    run = Run(params, (task,), (run_task(task),), None, sweeps)
    d = run.diagrams[0]
    draw_png(run, out / "fig8_extended.png")
    write_recording(run, out / "fig8_extended.rrd")
    (out / "continuation.json").write_text(json.dumps(json_summary(run), indent=2, allow_nan=False))
    names = ("fig8_extended.png", "fig8_extended.rrd", "continuation.json")
    print("  extended fig8: " + ", ".join(str(out / n) for n in names))

    def speed(v: float | None) -> str:
        return f"{v:.3f}" if v is not None else f"none in [{EXTENDED_V[0]:g}, {EXTENDED_V[1]:g}]"

    w = d.hysteresis_width
    return {
        "Hopf speed (continuation, tanh law)": speed(d.hopf_speed),
        "grazing speed (the unstable cycle first sticks)": speed(d.grazing_speed),
        "fold of cycles (stick-slip cannot persist above)": speed(d.fold_speed),
        "hysteresis width, fold − Hopf": f"{w:.3f}" if w is not None else "—",
    }


def _table_numbers(params: Params, steady: dict[float, Result], braking: dict[float, Result]) -> dict:
    freqs = stability.pad_frequencies_hz(params)
    eig = {v: stability.x_mode(params, stability.analyse(params, v).eigenvalues) for v in (1.0, 2.0)}
    lc = summarize(steady[1.0]["t"], steady[1.0]["x_u"], steady[1.0]["stick_u"])
    st = summarize(steady[2.0]["t"], steady[2.0]["x_u"], steady[2.0]["stick_u"])
    return {
        "freqs": freqs,
        "eig": eig,
        "v_c": stability.critical_speed(params),
        "lc": lc,
        "steady": st,
        "x_eq": float(steady[2.0]["x_u"][-1]),
        "disc_v1": stability.disc_mode(stability.analyse(params, 1.0)).imag / (2 * math.pi),
        "disc_v2": stability.disc_mode(stability.analyse(params, 2.0)).imag / (2 * math.pi),
        "params": params,
        "braking": {d: _braking_numbers(r, d, 2.0) for d, r in braking.items()},
    }


def _lasts(b: dict[str, float]) -> str:
    return f"{b['duration']:.0f} time units (from v = {b['v_first']:.2f} to standstill)"


#: The table's kinds: what the paper's row is to stickslip, each decided by the row's criterion.
REPRODUCED, NOT_REPRODUCED = "reproduced", "not reproduced"
CALIBRATED, BEYOND = "calibrated", "beyond the paper"
#: A printed two-digit number (3.1, 2.7, 1.3) is met within half its last digit.
PRINTED_DIGIT = 0.05
#: A printed frequency or speed is met within this relative difference (3.05 against 3.09: 1.3 %).
REL_TOL = 0.02
FITTED = "k and Δ were fitted to it (docs/model.md)"


@dataclass(frozen=True)
class Row:
    """One row of `paper-vs-stickslip.md`: its kind follows from ``met`` under ``criterion`` (None: the
    row is calibrated or beyond the paper, ``kind`` says which); ``claim``: the README's words for it."""

    result: str
    paper: str
    ours: str
    criterion: str
    met: bool | None = None
    kind: str = BEYOND
    claim: str = ""

    @property
    def verdict(self) -> str:
        return self.kind if self.met is None else (REPRODUCED if self.met else NOT_REPRODUCED)


def _near(ours: float, paper: float, tol: float) -> bool:
    return bool(math.isfinite(ours) and abs(ours - paper) <= tol)


def table_rows(n: dict, fig8: dict) -> list[Row]:
    """The rows of the table, each with its criterion and whether stickslip meets it."""
    f, e, b = n["freqs"], n["eig"], n["braking"]
    fast, slow = b[BRAKING[0]], b[BRAKING[1]]
    half, rel, none = (
        f"within {PRINTED_DIGIT:g} (half the printed digit)",
        f"within {REL_TOL:.0%}",
        "no number",
    )
    imag = f"real part: {FITTED}; imaginary part within 0.005"
    pads, lc, st = "the pads' frequencies", n["lc"], n["steady"]
    rows = [
        Row("Ω_x (Hz)", "3.1", f"{f['x']:.3f}", half, _near(f["x"], 3.1, PRINTED_DIGIT), claim=pads),
        Row("Ω_y (Hz)", "2.7", f"{f['y']:.3f}", half, _near(f["y"], 2.7, PRINTED_DIGIT), claim=pads),
        Row("Ω_φ (Hz)", "1.3", f"{f['phi']:.3f}", half, _near(f["phi"], 1.3, PRINTED_DIGIT), claim=pads),
        Row("eigenvalue at v = 1", "0.22 + 19.58i", f"{e[1.0].real:.3f} + {e[1.0].imag:.3f}i", imag,
            _near(e[1.0].imag, 19.58, 0.005), claim="the eigenvalues' 19.58"),
        Row("eigenvalue at v = 2", "−0.27 + 19.58i", f"{e[2.0].real:.3f} + {e[2.0].imag:.3f}i", imag,
            _near(e[2.0].imag, 19.58, 0.005), claim="the eigenvalues' 19.58"),
        Row("critical speed", "1.25", f"{n['v_c']:.3f}", FITTED, kind=CALIBRATED),
        Row("disc first mode at v = 1 (Hz)", "1.25", f"{n['disc_v1']:.3f}", FITTED, kind=CALIBRATED),
        Row("disc first mode at v = 2 (Hz)", "1.25", f"{n['disc_v2']:.3f}", FITTED, kind=CALIBRATED),
        Row("regime at v = 2 (Fig. 5)", "relative equilibrium", st.regime, "steady or decaying to it",
            st.regime in ("steady", "decaying"), claim="a steady pad at v = 2"),
        Row("x1 at equilibrium, v = 2", "2.5e-5", f"{n['x_eq']:.4g} (see docs/model.md, typo #14)",
            rel, _near(n["x_eq"], 2.5e-5, REL_TOL * 2.5e-5), claim="the x equilibrium 2.5e-5"),
        Row("regime at v = 1 (Fig. 6)", "stick-slip limit cycle", lc.regime, "stick-slip",
            lc.regime == "stick-slip", claim="stick-slip at v = 1"),
        Row("common frequency at v = 1 (Hz)", "3.05", f"{lc.dominant_hz:.3f}", rel,
            _near(lc.dominant_hz, 3.05, REL_TOL * 3.05), claim="stick-slip at v = 1 at 3.09 Hz"),
        Row("stick-slip amplitude of x1 at v = 1", "(Fig. 6)", f"{lc.amplitude:.4f}", none),
        Row("stick-time fraction at v = 1", "—", f"{lc.stick_fraction:.3f}", none),
    ]  # fmt: skip
    a, z = (f"braking {d:g}".replace("-", "−") for d in BRAKING)
    shorter, claim = fast["duration"] < slow["duration"], "faster braking shortening the stick-slip phase"
    rows += [
        Row(f"{a}: stick-slip lasts", "shorter", _lasts(fast), f"shorter than {z}'s", shorter, claim=claim),
        Row(f"{z}: stick-slip lasts", "longer", _lasts(slow), f"longer than {a}'s", shorter, claim=claim),
    ]  # fmt: skip
    for key, what in (
        ("amplitude", "largest amplitude"),
        ("amplitude_at_v", f"amplitude at v = {EQUAL_SPEED:g}"),
    ):
        larger, claim = fast[key] > (1 + REL_TOL) * slow[key], "faster braking enlarges the amplitude"
        crit = f"{a}'s larger than {z}'s by more than {REL_TOL:.0%}"
        rows += [
            Row(f"{a}: {what}", "larger", f"{fast[key]:.4f}", crit, larger, claim=claim),
            Row(f"{z}: {what}", "smaller", f"{slow[key]:.4f}", crit, larger, claim=claim),
        ]  # fmt: skip
    return rows + _fig8_rows(fig8)


def _fig8_rows(fig8: dict) -> list[Row]:
    """Fig. 8's rows: the down sweep's highest stick-slip speed and the Hopf speed against 1.25, the
    hysteresis (the up sweep keeps stick-slip above it); the extended Fig. 8's speeds are beyond it."""

    def num(key: str) -> float:
        try:
            return float(fig8.get(key, "nan"))
        except ValueError:  # "none"
            return math.nan

    step, hyst = num("grid step in v"), "the hysteresis of Fig. 8"
    down = num("critical speed, down sweep (highest stick-slip speed)")
    up = num("stick-slip persists up to (up sweep)")
    rows = []
    for key, value in fig8.items():
        label, ours = f"Fig. 8: {key}", f"{value}"
        if key == "critical speed, linear theory":
            rows.append(Row(label, "1.25", ours, FITTED, kind=CALIBRATED))
        elif key.startswith("critical speed, down sweep"):
            crit = f"within one grid step ({step:g})"
            rows.append(Row(label, "1.25", ours, crit, _near(down, 1.25, step), claim=hyst))
        elif key.startswith("stick-slip persists up to"):
            crit = "above the down sweep's speed by more than a grid step"
            rows.append(Row(label, "above v_c", ours, crit, bool(up > down + step), claim=hyst))
        elif key.startswith("Hopf speed"):
            rows.append(
                Row(label, "1.25", ours, f"within {REL_TOL:.0%}", _near(num(key), 1.25, REL_TOL * 1.25))
            )
        else:  # the extended Fig. 8's speeds, the sweeps' settings (grid step, run lengths)
            why = "the paper has none to compare with" if key in EXTENDED_ROWS else "a setting of the sweep"
            rows.append(Row(label, "—", ours, why))
    return rows


def _table(n: dict, fig8: dict) -> str:
    prm: Params = n["params"]
    lines = [
        "# The paper's numbers against stickslip's",
        "",
        "Made by `stickslip reproduce`; every number in the stickslip column was computed by this run,",
        f"in the {prm.frame} frame with k = {prm.k:g} N/m and Δ = {prm.delta:g}. Each row's kind follows",
        "from its criterion: reproduced where stickslip meets it, not reproduced where it does not,",
        "calibrated where k and Δ were fitted to the paper's number (docs/model.md), beyond the paper",
        "where the paper prints nothing to compare with.",
        "",
        "| result | paper | stickslip | kind | criterion |",
        "|---|---|---|---|---|",
    ]
    lines += [
        f"| {r.result} | {r.paper} | {r.ours} | {r.verdict} | {r.criterion} |" for r in table_rows(n, fig8)
    ]
    return "\n".join(lines) + "\n"
