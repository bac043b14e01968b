"""The Bifurcation tab: the continued stick-slip cycles over v (`stickslip continue`), with v now marked.

The diagram comes from diagrams.py's `DiagramSource` (a saved file, the cache, or a niced child
process computing it, with its progress). `BifurcationTab` draws x1's max and min over a cycle against
v (stable branches solid, unstable dashed) with lines at v now, at the Hopf speed, at the grazing and at
the fold, says in words where v now lies (below the Hopf speed, in the hysteresis band, or above the
fold) and, while the diagram is computed, how far that is. Nothing here touches the simulation.
"""

from __future__ import annotations

import html
from typing import TYPE_CHECKING

import numpy as np
import viser
from viser import uplot

from stickslip.app.live.panels.campbell import with_markers
from stickslip.app.live.panels.diagrams import (
    CACHE_DIR,
    LAW,
    NICE,
    START,
    V_RANGE,
    DiagramError,
    DiagramSource,
    Progress,
    continue_command,
    diagram_key,
    load_diagram,
    parse_diagram,
)
from stickslip.app.live.panels.display import Display
from stickslip.model.cycles.continuation.diagram import Branch, Diagram
from stickslip.model.description.params import Params

if TYPE_CHECKING:
    from stickslip.app.live.panels.snapshot import Snapshot

STABLE_COLOUR, UNSTABLE_COLOUR = "#1f77b4", "#ff7f0e"
NOW_COLOUR, HOPF_COLOUR, GRAZING_COLOUR, FOLD_COLOUR = "#111111", "#d62728", "#2ca02c", "#9467bd"


def runs_of(b: Branch) -> list[list[int]]:
    """The branch's point indices cut where v turns back (uPlot needs x increasing)."""
    return b.monotone_runs()


def branch_series(d: Diagram) -> tuple[np.ndarray, np.ndarray, list[bool]]:
    """(v, curves, stable): every branch's x1 max and min as columns on the union of their speeds,
    interpolated within each monotone run of a branch and NaN outside it."""
    pieces = []
    for b in d.branches:
        for idx in runs_of(b):
            if len(idx) < 2:
                continue
            v = np.array([b.points[i].v for i in idx])
            order = np.argsort(v)
            for key in ("x1_max", "x1_min"):
                x = np.array([getattr(b.points[i], key) for i in idx])
                pieces.append((v[order], x[order], b.stable))
    if not pieces:
        return np.zeros(0), np.zeros((0, 0)), []
    grid = np.unique(np.concatenate([p[0] for p in pieces]))
    curves = np.full((len(grid), len(pieces)), np.nan)
    for j, (v, x, _) in enumerate(pieces):
        inside = (grid >= v[0]) & (grid <= v[-1])
        curves[inside, j] = np.interp(grid[inside], v, x)
    return grid, curves, [p[2] for p in pieces]


def where_text(d: Diagram, v: float, speed: str) -> str:
    """Where v lies against the Hopf speed and the fold, in an engineer's words."""
    hopf, fold = d.hopf_speed, d.fold_speed
    if hopf is None:
        return "no Hopf speed found in this range"
    if v < hopf:
        return f"below the Hopf speed {speed}: steady sliding is unstable, stick-slip grows"
    if fold is None or v <= fold:
        top = "the top of the range" if fold is None else "the fold"
        return (
            f"in the hysteresis band (Hopf to {top}): steady sliding and stick-slip are both stable; "
            "which one runs depends on the history"
        )
    return "above the fold: no stick-slip cycle exists, the pads settle to steady sliding"


class BifurcationTab:
    """The tab's text and its chart (made inside the tab by app/live/panels/layout.py)."""

    def __init__(self, server: viser.ViserServer, source: DiagramSource | None = None) -> None:
        self.server = server
        self.source = source or DiagramSource()
        self._drawn: tuple | None = None
        self._waiting = ""
        self.md = server.gui.add_markdown("*Bifurcation diagram: waiting for the simulation to start ...*")
        self.chart = server.gui.add_uplot(
            (np.zeros(2), np.zeros(2)), (uplot.Series(label="v"), uplot.Series(label="…")), height=330
        )
        self.chart.visible = False  # no empty axes while there is nothing to draw

    def draw(self, snap: Snapshot, d: Display) -> None:
        if getattr(snap, "phase", "running") != "running" or not self.server.get_clients():
            return  # nothing starts before the simulation runs and someone looks at the page
        self.source.request(snap.params)
        diagram = self.source.latest()
        if diagram is None:
            why, progress = self.source.error, self.source.progress
            text = (
                f"**Bifurcation diagram failed:** {html.escape(why)}"
                if why
                else "*Bifurcation diagram: computing the continuation of the cycles in the background "
                "(`stickslip continue`; cached for the next start)"
                + (f": {html.escape(progress.text(d))}" if progress is not None else "")
                + " ...*"
            )
            if text != self._waiting:  # sent only when it changes: no re-render of the page at 5 Hz
                self.md.content = self._waiting = text
            return
        v_now = snap["v"]
        key = (id(diagram), round(v_now, 3), d.system)
        if key == self._drawn:
            return
        self._drawn, self._waiting = key, ""
        self._draw(diagram, v_now, d, snap.params)

    def _draw(self, diagram: Diagram, v_now: float, d: Display, params: Params) -> None:
        def sp(v: float | None) -> str:
            return "—" if v is None else f"{d.speed(v):.4g}"

        hopf, graze, fold = diagram.hopf_speed, diagram.grazing_speed, diagram.fold_speed
        self.md.content = (
            f"**now v = {d.speed(v_now):.4g} {d.v_unit}**: {where_text(diagram, v_now, sp(hopf))}. "
            f"Hopf {sp(hopf)}, grazing {sp(graze)}, fold {sp(fold)} ({d.v_unit}). "
            "x1's max and min over a cycle: solid blue stable, dashed orange unstable; "
            "black line: now, red: Hopf, green: grazing, purple: fold. "
            f"{law_text(diagram, params)}"
        )
        v, curves, stable = branch_series(diagram)
        if not len(v):
            self.md.content += " (no branch points)"
            return
        vs, ys = d.speed(v), d.x(curves)
        fin = ys[np.isfinite(ys)]
        span = (float(fin.min()), float(fin.max())) if fin.size else (-1.0, 1.0)
        marks = [float(d.speed(v_now)), sp_or_none(d, hopf), sp_or_none(d, graze), sp_or_none(d, fold)]
        xs, cols = marked_columns(vs, ys, marks, span)
        series = [
            uplot.Series(
                label=("stable" if s else "unstable") + (" max" if j % 2 == 0 else " min"),
                stroke=STABLE_COLOUR if s else UNSTABLE_COLOUR, width=2.0 if s else 1.5,
                dash=() if s else (6.0, 4.0),
            )
            for j, s in enumerate(stable)
        ]  # fmt: skip
        series += [
            uplot.Series(label="now", stroke=NOW_COLOUR, width=2.0),
            uplot.Series(label="Hopf", stroke=HOPF_COLOUR, width=1.5, dash=(3.0, 3.0)),
            uplot.Series(label="grazing", stroke=GRAZING_COLOUR, width=2.0, dash=(2.0, 3.0)),
            uplot.Series(label="fold", stroke=FOLD_COLOUR, width=2.0, dash=(3.0, 3.0)),
        ]
        pad = 0.05 * (span[1] - span[0] or 1.0)
        x_pad = 0.03 * (float(xs[-1] - xs[0]) or 1.0)  # the fold's line sits at the branches' end
        with self.server.atomic():
            self.chart.visible = True
            self.chart.series = (uplot.Series(label="v"), *series)
            self.chart.title = "cycles continued in v: x1 max and min"
            self.chart.axes = (
                uplot.Axis(label=f"v ({d.v_unit})", labelSize=18, size=30),
                uplot.Axis(label=f"x1 max / min ({d.x_label})", labelSize=18, size=60),
            )
            self.chart.legend = uplot.Legend(show=False)
            self.chart.cursor = uplot.Cursor(show=False)
            self.chart.scales = {
                "x": uplot.Scale(time=False, range=(float(xs[0]) - x_pad, float(xs[-1]) + x_pad)),
                "y": uplot.Scale(range=(span[0] - pad, span[1] + pad)),
            }
            self.chart.data = (xs, *cols)


def law_text(diagram: Diagram, params: Params) -> str:
    """Which friction law the cycles were continued with, and whether the page runs another."""
    laws = sorted({b.law for b in diagram.branches})
    if not laws:
        return ""
    width = f" (ε = {params.eps:g})"
    names = " and ".join(f"the {law} law" + (width if law == "tanh" else "") for law in laws)
    other = params.friction not in laws
    return f"Cycles of {names}" + (
        f"; this page runs the {params.friction} law (docs/continuation.md compares them)." if other else "."
    )


def sp_or_none(d: Display, v: float | None) -> float | None:
    return None if v is None else float(d.speed(v))


def marked_columns(
    vs: np.ndarray, ys: np.ndarray, marks: list[float | None], span: tuple[float, float]
) -> tuple[np.ndarray, list[np.ndarray]]:
    """The chart's x and columns: the curves, then one vertical line per mark. The grid is first
    widened (NaN rows) to every mark outside the branches: v now anywhere, and the fold, which
    `refine` puts between the last two points of a branch, up to ~1e-5 beyond the last point
    (a line that `with_markers` would leave out)."""
    outside = sorted({m for m in marks if m is not None and not vs[0] <= m <= vs[-1]})
    if outside:
        vs = np.concatenate([vs, outside])
        ys = np.vstack([ys, np.full((len(outside), ys.shape[1]), np.nan)])
        order = np.argsort(vs, kind="stable")
        vs, ys = vs[order], ys[order]
    return with_markers(vs, ys, marks, span)


__all__ = [  # the diagrams' names too: where the page and the CLI have always found them
    "CACHE_DIR", "LAW", "NICE", "START", "V_RANGE", "BifurcationTab", "DiagramError", "DiagramSource",
    "Progress", "branch_series", "continue_command", "diagram_key", "law_text", "load_diagram",
    "marked_columns", "parse_diagram", "where_text",
]  # fmt: skip
