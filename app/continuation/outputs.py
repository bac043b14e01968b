"""The outputs of `stickslip continue`: the JSON object, the text summary and the figure.

`json_summary` is the issue's schema (`Diagram.to_json`) for one continuation, with the linear
critical speed and the sweeps' speeds beside it; several (``--law both``, ``--param``) come as a list
with the hysteresis width of each. `draw_png` draws the bifurcation diagram (x1's max and min over a
cycle against v, stable branches solid, unstable dashed, the relative equilibrium, the sweeps' Fig. 8
points, the Hopf, grazing and fold points labelled) and, with ``--param``, the hysteresis width
against the parameter. Heavy modules (matplotlib) are imported inside the functions.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from stickslip.app.paths import whole
from stickslip.app.sweep.outputs import COLORS, TRANSIENT_LABEL, TRANSIENT_STYLE, _samples
from stickslip.model.analysis import stability
from stickslip.model.description.params import SPECS

if TYPE_CHECKING:
    from stickslip.app.continuation.run import Run, Task
    from stickslip.model.cycles.continuation.diagram import Branch, Diagram
    from stickslip.model.description.params import Params

#: Colours of the laws' branches (one law), and the colour map of --param's values.
LAW_COLORS = {"tanh": "#1f77b4", "stick": "#9467bd"}
PARAM_CMAP = "viridis"
EQUILIBRIUM_COLOR = "0.45"
#: Speeds at which the relative equilibrium's x1 is drawn.
EQUILIBRIUM_POINTS = 60


def clean(x: Any) -> Any:
    """``x`` with every non-finite float as None and numpy scalars as Python numbers (strict JSON)."""
    if isinstance(x, dict):
        return {k: clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [clean(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


@functools.cache
def linear_critical(params: Params) -> float | None:
    return stability.critical_speed(params)


def _one(run: Run, task: Task, d: Diagram) -> dict[str, Any]:
    out = d.to_json()
    out["law"] = task.law
    out["linear_critical_speed"] = linear_critical(task.params)
    out["hysteresis_width"] = d.hysteresis_width
    if run.param_key is not None:
        out["param"] = {"key": run.param_key, "value": task.value}
    sweeps = run.sweeps
    if sweeps is not None:
        out["sweeps"] = {
            direction: sweeps.max_stick_slip_speed(direction, task.value) for direction in ("down", "up")
        }
    return out


def json_summary(run: Run) -> dict[str, Any]:
    """One continuation: the issue's object (plus law, linear critical speed, width, sweeps); several:
    ``{"diagrams": [...], "param": {...}}``."""
    items = [_one(run, t, d) for t, d in zip(run.tasks, run.diagrams, strict=True)]
    if len(items) == 1:
        return clean(items[0])
    out: dict[str, Any] = {"diagrams": items}
    if run.param_key is not None:
        values = sorted({t.value for t in run.tasks if t.value is not None})
        out["param"] = {
            "key": run.param_key,
            "values": values,
            "hysteresis_width": {
                law: [_width_at(items, law, v) for v in values]
                for law in dict.fromkeys(t.law for t in run.tasks)
            },
        }
    return clean(out)


def _width_at(items: list[dict[str, Any]], law: str, value: float) -> float | None:
    hits = [i["hysteresis_width"] for i in items if i["law"] == law and i["param"]["value"] == value]
    return hits[0] if hits else None


def _speed(x: float | None) -> str:
    return "not found" if x is None else f"{x:.4f}"


def print_summary(run: Run, outputs: dict[str, Path]) -> None:
    for task, d in zip(run.tasks, run.diagrams, strict=True):
        at = "" if task.value is None else f", {run.param_key} = {task.value:g}"
        v_c = linear_critical(task.params)
        print(f"{task.law} law{at}: linear critical speed {_speed(v_c)}")
        w = d.hysteresis_width
        print(
            f"  Hopf {_speed(d.hopf_speed)}, grazing {_speed(d.grazing_speed)}, fold {_speed(d.fold_speed)}"
            + (f"; hysteresis width (fold - Hopf) {w:.4f}" if w is not None else "")
        )
        for b in d.branches:
            pts = b.points
            bad = sum(not p.converged for p in pts)
            span = f"v in [{min(p.v for p in pts):.4f}, {max(p.v for p in pts):.4f}]" if pts else "empty"
            flag = f", {bad} NOT converged (residual >= 1e-8)" if bad else ", all converged"
            kind = "stable" if b.stable else "unstable"
            print(f"  {kind} branch from {b.start}: {len(pts)} points, {span}{flag}")
    if run.sweeps is not None:
        for task in {t.value: t for t in run.tasks}.values():
            at = "" if task.value is None else f" at {run.param_key} = {task.value:g}"
            down, up = (run.sweeps.max_stick_slip_speed(dr, task.value) for dr in ("down", "up"))
            print(f"sweeps{at}: highest stick-slip speed down {_speed(down)}, up {_speed(up)}")
    for opt, path in outputs.items():
        print(f"--{opt}: {path}")


# --- the figure -------------------------------------------------------------------------------
def _equilibrium(params: Params, v_min: float, v_max: float) -> tuple[np.ndarray, np.ndarray]:
    vs = np.linspace(v_min, v_max, EQUILIBRIUM_POINTS)
    return vs, np.array([stability.analyse(params, float(v)).state[0] for v in vs])


#: Line styles of the first and the second law (``--law both``): (stable, unstable).
LAW_STYLES = (("-", "--"), ("-.", ":"))


def _color(run: Run, task: Task) -> Any:
    import matplotlib

    values = sorted({t.value for t in run.tasks if t.value is not None})
    if task.value is None:
        return LAW_COLORS[task.law]
    # viridis up to 0.85: its last, pale yellow is hard to see on white
    return matplotlib.colormaps[PARAM_CMAP](0.85 * values.index(task.value) / max(1, len(values) - 1))


def _draw_diagram(ax: Any, run: Run) -> list[Any]:
    """The branches, the relative equilibrium, v_c, the sweeps and the special points; the legend's
    handles (colours name the law or --param's value, line styles the stability)."""
    from matplotlib.lines import Line2D

    laws = list(dict.fromkeys(t.law for t in run.tasks))
    handles: list[Any] = []
    by_value = {t.value: t for t in run.tasks}  # one equilibrium and v_c per parameter set
    for task in by_value.values():
        color = EQUILIBRIUM_COLOR if task.value is None else _color(run, task)
        vs, x_eq = _equilibrium(task.params, task.v_min, task.v_max)
        v_c = linear_critical(task.params)
        cut = v_c if v_c is not None else -math.inf
        ax.plot(vs[vs >= cut], x_eq[vs >= cut], color=color, lw=1.0, alpha=0.8)
        ax.plot(vs[vs <= cut], x_eq[vs <= cut], color=color, lw=1.0, ls=":", alpha=0.8)
        if v_c is not None:
            ax.axvline(v_c, color=color, ls=(0, (6, 2, 1, 2)), lw=0.8, alpha=0.8)
    v_c0 = linear_critical(run.tasks[0].params)
    handles.append(Line2D([], [], color=EQUILIBRIUM_COLOR, lw=1.0, label="steady sliding (dotted: unstable)"))
    if v_c0 is not None:
        what = f" v_c = {v_c0:.3f}" if len(by_value) == 1 else " v_c (each value)"
        handles.append(
            Line2D([], [], color="0.5", ls=(0, (6, 2, 1, 2)), lw=0.8, label=f"linear critical speed{what}")
        )
    if run.sweeps is not None:
        handles += _draw_sweeps(ax, run)
    for task, d in zip(run.tasks, run.diagrams, strict=True):
        color = _color(run, task)
        solid, dashed = LAW_STYLES[laws.index(task.law) % len(LAW_STYLES)]
        for b in d.branches:
            style: dict[str, Any] = {"lw": 1.8 if b.stable else 1.4, "ls": solid if b.stable else dashed}
            if _checks(d, b):  # a simulated start's branch the Hopf half covers: its points on that curve
                style = {"ls": "none", "marker": "o", "mfc": "none", "ms": 3.5, "mew": 0.8, "zorder": 4}
            for idx in b.monotone_runs():
                v = [b.points[i].v for i in idx]
                for key in ("x1_max", "x1_min"):
                    ax.plot(v, [getattr(b.points[i], key) for i in idx], color=color, **style)
        k = laws.index(task.law)  # each law's labels (one law, or the first value of --param)
        first = task.value == run.tasks[0].value
        _mark(ax, d, color, labelled=first, tag=f" ({task.law})" if len(laws) > 1 else "", row=k)
    notes = []
    for task, d in zip(run.tasks, run.diagrams, strict=True):
        who = task.law + ("" if task.value is None else f", {run.param_key} = {task.value:g}")
        special = (("Hopf", d.hopf_speed), ("grazing", d.grazing_speed), ("fold", d.fold_speed))
        missing = [n for n, v in special if v is None]
        if missing:
            notes.append(f"{who}: no {', no '.join(missing)} found in [{task.v_min:g}, {task.v_max:g}]")
        bad = sum(not p.converged for b in d.branches for p in b.points)
        if bad:
            notes.append(f"{who}: {bad} points not converged (residual >= 1e-8), drawn anyway")
    if notes:
        ax.text(0.99, 0.02, "\n".join(notes), transform=ax.transAxes, ha="right", va="bottom", fontsize=7,
                bbox={"fc": "white", "ec": "0.7", "alpha": 0.9})  # fmt: skip
    for i, law in enumerate(laws):
        solid, dashed = LAW_STYLES[i % len(LAW_STYLES)]
        color = LAW_COLORS[law] if run.param_key is None else "k"
        handles.append(
            Line2D(
                [], [], color=color, lw=1.8, ls=solid, label=f"cycle, {law} law: stable (max and min of x1)"
            )
        )
        handles.append(Line2D([], [], color=color, lw=1.4, ls=dashed, label=f"cycle, {law} law: unstable"))
    if any(_checks(d, b) for d in run.diagrams for b in d.branches):
        handles.append(Line2D([], [], color="0.3", marker="o", mfc="none", ms=3.5, ls="none",
                              label="cycle continued from a simulated start (the check)"))  # fmt: skip
    if run.param_key is not None:
        for task in by_value.values():
            handles.append(
                Line2D([], [], color=_color(run, task), lw=4, label=f"{run.param_key} = {task.value:g}")
            )
    for name, marker in (("Hopf", "o"), ("grazing (sticking begins)", "D"), ("fold of cycles", "s")):
        handles.append(Line2D([], [], color="0.6", mec="k", marker=marker, ls="none", label=name))
    return handles


#: Where each special point's label sits: (which end of the cycle it points at, offset in points,
#: alignment). Grazing and fold lie close together near the fold: one label left below, one right above.
LABELS = {
    "Hopf": ("mid", (10, -22), "left"),
    "grazing": ("min", (-14, -6), "right"),
    "fold": ("max", (14, 6), "left"),
}


def _mark(ax: Any, d: Diagram, color: Any, labelled: bool, tag: str = "", row: int = 0) -> None:
    """The Hopf (circle), grazing (diamond) and fold (square) points, each labelled with its speed
    (``tag`` names the law; ``row`` moves a second law's labels clear of the first's)."""
    for name, v, marker in (
        ("Hopf", d.hopf_speed, "o"),
        ("grazing", d.grazing_speed, "D"),
        ("fold", d.fold_speed, "s"),
    ):
        if v is None:
            continue
        p = d.nearest_point(v)
        if p is None:
            continue
        at = (p.x1_min, p.x1_max)
        ys = [0.5 * (at[0] + at[1])] if name == "Hopf" else list(at)
        ax.plot([v] * len(ys), ys, marker, color=color, mec="k", ms=7, zorder=5, ls="none")
        if labelled:
            end, (dx, dy), ha = LABELS[name]
            y = {"mid": ys[0], "min": at[0], "max": at[1]}[end]
            step = 16 if end == "min" else -16  # a second row of labels stays inside the axes
            ax.annotate(
                f"{name}{tag} v = {v:.3f}", (v, y), textcoords="offset points", xytext=(dx, dy + step * row),
                fontsize=7.5,
                color="k", ha=ha, va="center", arrowprops={"arrowstyle": "-", "color": "0.4", "lw": 0.6},
                bbox={"boxstyle": "round,pad=0.25", "fc": "white", "ec": "0.6", "alpha": 0.9}, zorder=6,
            )  # fmt: skip


def _draw_sweeps(ax: Any, run: Run) -> list[Any]:
    """The sweeps' Fig. 8 samples (x1 where dx1/dt = 0): down as large ▽, up as small △ (so that both
    show where they agree); coloured by direction, or by --param's value."""
    from matplotlib.lines import Line2D

    sweeps = run.sweeps
    assert sweeps is not None
    by_value = {t.value: t for t in run.tasks}
    handles = []
    transient = False
    for direction, marker, size in (("down", "v", 30), ("up", "^", 12)):
        tops = []
        for val in sweeps.spec.values:
            v, x = _samples(sweeps, direction, val, settled=True)
            rgb = np.array(COLORS[direction]) / 255 if val is None else _color(run, by_value[val])
            ax.scatter(
                v, x, s=size, marker=marker, facecolors="none", edgecolors=[rgb], linewidths=0.8, zorder=3
            )
            v, x = _samples(sweeps, direction, val, settled=False)  # a decaying transient: no attractor
            if len(v):
                ax.scatter(v, x, zorder=1, **TRANSIENT_STYLE)
                transient = True
            tops.append(sweeps.max_stick_slip_speed(direction, val))
        note = f", highest stick-slip v = {tops[0]:.2f}" if len(tops) == 1 and tops[0] is not None else ""
        rgb = np.array(COLORS[direction]) / 255 if run.param_key is None else "k"
        handles.append(
            Line2D([], [], marker=marker, ls="none", mfc="none", mec=rgb, ms=6 if direction == "down" else 4,
                   label=f"sweep {direction} (x1 at dx1/dt = 0, settled{note})")
        )  # fmt: skip
    if transient:
        handles.append(
            Line2D([], [], marker=TRANSIENT_STYLE["marker"], ls="none", mec=TRANSIENT_STYLE["color"], ms=6,
                   label=f"sweeps' {TRANSIENT_LABEL}")
        )  # fmt: skip
    return handles


def _draw_width(ax: Any, run: Run) -> None:
    """The hysteresis width fold − Hopf against --param's values (and the sweeps' up − linear)."""

    key = run.param_key
    assert key is not None
    for law in dict.fromkeys(t.law for t in run.tasks):
        pairs = [(t, d) for t, d in zip(run.tasks, run.diagrams, strict=True) if t.law == law]
        done = [(t.value, d.hysteresis_width) for t, d in pairs if d.hysteresis_width is not None]
        xs, ws = [x for x, _ in done], [w for _, w in done]
        ax.plot(xs, ws, "-o", color=LAW_COLORS[law], ms=5,
                label=f"continuation ({law} law): fold − Hopf")  # fmt: skip
        beyond = [
            (t.value, t.v_max - d.hopf_speed) for t, d in pairs if d.fold_speed is None and d.hopf_speed
        ]
        if beyond:
            ax.plot(*zip(*beyond, strict=True), "^", color=LAW_COLORS[law], mfc="none", ms=7,
                    label=f"no fold below v = {run.tasks[0].v_max:g}: width at least")  # fmt: skip
    if run.sweeps is not None:
        pts = []
        for val in run.sweeps.spec.values:
            up, v_c = run.sweeps.max_stick_slip_speed("up", val), run.sweeps.linear_critical.get(val)
            if up is not None and v_c is not None:
                pts.append((val, up - v_c))
        if pts:
            speeds = run.sweeps.spec.speeds
            step = abs(speeds[1] - speeds[0]) if len(speeds) > 1 else 0.0
            label = (
                f"up sweep's last stick-slip v − v_c (grid step {step:.2f}):\n"
                "a lower bound (a coarse sweep can lose the cycle before the fold)"
            )
            at, up_width = zip(*pts, strict=True)
            ax.plot(at, up_width, "^", color=np.array(COLORS["up"]) / 255, mfc="none", ms=7, label=label)
    spec = SPECS.get(key)
    unit = f", {spec.unit}" if spec is not None and spec.unit not in ("", "-", "1") else ""
    ax.set_xlabel(f"{key} ({spec.doc.split(' (')[0]}{unit})" if spec is not None else key, fontsize=8)
    ax.set_ylabel("hysteresis width: fold − Hopf speed (dimensionless v)")
    ax.set_title("Margin above the Hopf speed in which stick-slip can persist", fontsize=9)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")


def _checks(d: Diagram, b: Branch) -> bool:
    """Whether ``b`` (from a simulated start) only checks a branch of the Hopf half: one of the same
    stability spans its speeds."""
    lo, hi = min(p.v for p in b.points), max(p.v for p in b.points)
    return b.start == "simulation" and any(
        h.start == "hopf" and h.stable == b.stable and min(p.v for p in h.points) <= lo + 1e-3
        and max(p.v for p in h.points) >= hi - 1e-3 for h in d.branches
    )  # fmt: skip


def draw_png(run: Run, path: Path) -> None:
    """The bifurcation diagram; with --param a second panel: the hysteresis width against it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = 2 if run.param_key is not None else 1
    fig, axes = plt.subplots(1, panels, figsize=(7.6 if panels == 1 else 14.0, 6.6), dpi=150, squeeze=False)
    ax = axes[0, 0]
    handles = _draw_diagram(ax, run)
    ax.set_xlabel("v (dimensionless disc speed)")
    ax.set_ylabel("x1 = X1/L (upper pad): max and min over a cycle")
    law = ", ".join(dict.fromkeys(t.law for t in run.tasks))
    ax.set_title(
        f"Extended Fig. 8: cycles continued in v ({law} law; solid stable, dashed unstable)", fontsize=9
    )
    ax.set_xlim(run.tasks[0].v_min, run.tasks[0].v_max)
    ax.grid(alpha=0.3)
    ax.legend(
        handles=handles, fontsize=6.5, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, frameon=False
    )
    if panels == 2:
        _draw_width(axes[0, 1], run)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    with whole(path) as tmp:
        fig.savefig(tmp)
    plt.close(fig)


__all__ = ["clean", "draw_png", "json_summary", "print_summary"]
