"""The Campbell tab: the reduced model's eigenvalues over the disc speed, next to the run.

`CampbellSource` computes stability.campbell (Section 2.2) on a worker thread (`KeyedWorker`), once per
parameter set (the grid covers every v, so the speed law and the run length are not part
of its key); `verdict_from` reads the growth rate at the running speed off that grid (the
replay's stability verdict); `CampbellTab` draws the frequency and growth-rate charts with
a line at the speed now and one at the critical speed v_c. The critical speed is searched in
`CRITICAL_V_RANGE`, stability.critical_speed's own default range. Nothing here touches the
simulation.
"""

from __future__ import annotations

import html
import inspect
import math
from typing import TYPE_CHECKING

import numpy as np
import viser
from viser import uplot

from stickslip.app.live.panels.display import Display
from stickslip.app.live.panels.worker import KeyedWorker
from stickslip.model.analysis import stability
from stickslip.model.description.params import Params

if TYPE_CHECKING:
    from stickslip.app.live.panels.snapshot import Snapshot

#: Campbell grid: speeds from CAMPBELL_V_LO to max(CAMPBELL_V_HI, 1.25 v), this many points.
CAMPBELL_V_LO, CAMPBELL_V_HI, CAMPBELL_POINTS = 0.2, 2.5, 60
MODE_COLOURS = {"pads x": "#d62728", "pads y": "#2ca02c", "pads phi": "#9467bd", "disc M": "#555555"}
NOW_COLOUR, CRITICAL_COLOUR = "#111111", "#d62728"
#: The speeds stability.critical_speed searches for v_c by default (what "none in [...]" reports).
_CRITICAL_DEFAULTS = inspect.signature(stability.critical_speed).parameters
CRITICAL_V_RANGE: tuple[float, float] = (
    float(_CRITICAL_DEFAULTS["v_lo"].default),
    float(_CRITICAL_DEFAULTS["v_hi"].default),
)


def critical_range_text() -> str:
    """'[0.2, 2]': the range searched for v_c, as the readouts say it."""
    lo, hi = CRITICAL_V_RANGE
    return f"[{lo:g}, {hi:g}]"


class CampbellSource(KeyedWorker[Params, tuple, stability.Campbell]):
    """Computes `stability.campbell` on a worker thread whenever the parameters change."""

    def __init__(self) -> None:
        super().__init__("campbell")

    @staticmethod
    def key(params: Params) -> tuple:
        """Everything but the speed law and the run length (the grid covers every v)."""
        rest = sorted((k, val) for k, val in params.values.items() if k not in ("v", "decel", "t_end"))
        return (*rest, grid_top(params.v))

    def compute(self, key: tuple, params: Params) -> stability.Campbell:
        p = params.with_(model="reduced")  # the linear analysis is the reduced model's
        grid = np.linspace(CAMPBELL_V_LO, grid_top(params.v), CAMPBELL_POINTS)
        return stability.campbell(p, grid)


def grid_top(v: float) -> float:
    """The Campbell grid's highest speed: CAMPBELL_V_HI, or 1.25 v rounded up when v is beyond it."""
    return CAMPBELL_V_HI if v <= 0.9 * CAMPBELL_V_HI else math.ceil(1.25 * v)


def verdict_from(camp: stability.Campbell, v: float) -> dict[str, float | None]:
    """The largest growth rate at v (interpolated on the grid) and the critical speed."""
    if v <= 0.0:
        return {"max_real": None, "critical_speed": camp.critical_speed}
    top = np.nanmax(camp.growth, axis=1)
    ok = np.isfinite(top)
    re = float(np.interp(v, camp.v[ok], top[ok])) if ok.any() else None
    return {"max_real": re, "critical_speed": camp.critical_speed}


def with_markers(
    v: np.ndarray, curves: np.ndarray, marks: list[float | None], span: tuple[float, float]
) -> tuple[np.ndarray, list[np.ndarray]]:
    """x with each mark inserted twice (a vertical line from span[0] to span[1]); the curves
    interpolated there so they stay continuous; one series per mark, NaN elsewhere."""
    xs, ys = v.copy(), [curves[:, j].copy() for j in range(curves.shape[1])]
    lines: list[np.ndarray] = [np.full(len(xs), np.nan) for _ in marks]
    for m, at in enumerate(marks):
        if at is None or not (xs[0] <= at <= xs[-1]):
            continue
        k = int(np.searchsorted(xs, at))
        at_y = [np.interp(at, xs, y) if np.isfinite(y).sum() > 1 else np.nan for y in ys]
        xs = np.insert(xs, [k, k], at)
        ys = [np.insert(y, [k, k], a) for y, a in zip(ys, at_y, strict=True)]
        lines = [np.insert(line, [k, k], np.nan) for line in lines]
        lines[m][k], lines[m][k + 1] = span
    return xs, ys + lines


class CampbellTab:
    """The Campbell tab's text and its two charts (made inside the tab by app/live/panels/layout.py)."""

    def __init__(self, server: viser.ViserServer) -> None:
        gui = server.gui
        self.server = server
        self.source = CampbellSource()
        self._drawn: tuple | None = None
        self._frame: dict[int, tuple] = {}
        self.md = gui.add_markdown("*Campbell diagram: computing the eigenvalues ...*")
        self.freq = gui.add_uplot(
            (np.zeros(2), np.zeros(2)), (uplot.Series(label="v"), uplot.Series(label="…")), height=230
        )
        self.growth = gui.add_uplot(
            (np.zeros(2), np.zeros(2)), (uplot.Series(label="v"), uplot.Series(label="…")), height=230
        )

    def draw(self, snap: Snapshot, d: Display) -> None:
        """Ask for the grid of ``snap``'s parameters; draw it (with v now) once it is there."""
        self.source.request(snap.params)
        camp = self.source.latest()
        if camp is None:
            why = self.source.error
            self.md.content = (
                f"**Campbell diagram failed:** {html.escape(why)}"
                if why
                else "*Campbell diagram: computing the eigenvalues over v ...*"
            )
            return
        v_now = snap["v"]
        key = (id(camp), round(v_now, 3), d.system)
        if key == self._drawn:
            return
        self._drawn = key
        v_c = camp.critical_speed
        crit = (
            f"no v_c in {critical_range_text()}"
            if v_c is None
            else f"critical speed v_c = {d.speed(v_c):.4g} {d.v_unit}"
        )
        verdict = verdict_from(camp, v_now)["max_real"]
        where = (
            "unstable: stick-slip expected"
            if verdict is not None and verdict > 0
            else "stable"
            if verdict is not None
            else "at rest"
        )
        self.md.content = (
            f"**now v = {d.speed(v_now):.4g} {d.v_unit}** ({where}); {crit}. "
            "Black line: now; red line: v_c. A mode above zero growth grows."
        )
        vs = d.speed(camp.v)
        freq, grow = d.freq(camp.frequency), d.growth(camp.growth)
        marks = [d.speed(v_now), d.speed(v_c) if v_c is not None else None]
        fin = freq[np.isfinite(freq)]
        fspan = (0.0, float(fin.max()) * 1.05) if fin.size else (0.0, 1.0)
        gin = grow[np.isfinite(grow)]
        gspan = (min(float(gin.min()), 0.0), max(float(gin.max()), 0.0)) if gin.size else (-1.0, 1.0)
        series = (*_mode_series(camp.names), *_MARK_SERIES)
        x_label = f"v ({d.v_unit})"
        frame = (id(camp), d.system)
        for handle, curves, span, y_label, title in (
            (self.freq, freq, fspan, f"f ({d.f_unit})", "frequency Im(λ)/2π of each mode"),
            (self.growth, grow, gspan, f"Re(λ) ({d.growth_unit})", "growth rate Re(λ): above 0 grows"),
        ):
            xs, ys = with_markers(vs, curves, marks, span)
            zero: tuple[uplot.Series, ...] = ()
            if handle is self.growth:  # the stability boundary Re = 0
                ys.append(np.zeros(len(xs)))
                zero = (uplot.Series(label="Re = 0", stroke="#999999", width=1.0),)
            if self._frame.get(id(handle)) != frame:  # a new grid or units: set the chart up
                self._frame[id(handle)] = frame
                pad = 0.05 * (span[1] - span[0])
                with self.server.atomic():
                    handle.series = (uplot.Series(label="v"), *series, *zero)
                    handle.title = title
                    handle.axes = (
                        uplot.Axis(label=x_label, labelSize=18, size=30),
                        uplot.Axis(label=y_label, labelSize=18, size=52),
                    )
                    handle.legend = uplot.Legend(show=True, live=False)
                    handle.cursor = uplot.Cursor(show=False)
                    # a fixed y range: the NaN gaps (markers, lost modes) would spoil uPlot's own
                    handle.scales = {
                        "x": uplot.Scale(time=False, range=(float(xs[0]), float(xs[-1]))),
                        "y": uplot.Scale(range=(span[0] - pad, span[1] + pad)),
                    }
                    handle.data = (xs, *ys)
            else:
                handle.data = (xs, *ys)


_MARK_SERIES = (
    uplot.Series(label="now", stroke=NOW_COLOUR, width=2.0),
    uplot.Series(label="v_c", stroke=CRITICAL_COLOUR, width=2.0, dash=(3.0, 3.0)),
)


def _mode_series(names: tuple[str, ...] | list[str]) -> list[uplot.Series]:
    """One series per mode, coloured by its kind; a second mode of a kind dashed."""
    out = []
    count = {n: names.count(n) for n in names}
    seen: dict[str, int] = {}
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        label = name if count[name] == 1 else f"{name} ({seen[name]})"
        dash = () if seen[name] == 1 else (6.0, 4.0)
        colour = MODE_COLOURS.get(name, "#888888")
        out.append(uplot.Series(label=label, stroke=colour, width=1.5, dash=dash))
    return out


__all__ = [
    "CAMPBELL_POINTS",
    "CAMPBELL_V_HI",
    "CAMPBELL_V_LO",
    "CRITICAL_V_RANGE",
    "CampbellSource",
    "CampbellTab",
    "critical_range_text",
    "grid_top",
    "verdict_from",
    "with_markers",
]
