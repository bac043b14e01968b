"""The live and replay pages' panels: readouts, time plots, spectrum, Campbell panel, Listen.

Layout (`configure_layout`): the controls and readouts dock to the right, a second panel
with the plots docks to the left, the 3D scene sits between them; at 1600x1000 every plot
is on screen without scrolling. `Readouts` draws one `Snapshot` (stickslip.app.live) at a time: the
fast numbers (t, v) with every frame, the tables and plots a few times a second. Values show
in the paper's dimensionless units or in SI (`Display`, a units toggle on the page), through
model.description.units. The Campbell panel's grid (stability.campbell) is computed on a worker
thread (`CampbellSource`), once per parameter set. Nothing here touches the simulation.
"""

from __future__ import annotations

import base64
import html
import math
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import viser
from stickslip.app.live import HISTORY_TIME
from stickslip.model.analysis import stability
from stickslip.model.analysis.regime import spectrum
from stickslip.model.description.params import Params
from stickslip.model.description.units import SYSTEMS, Units
from stickslip.model.integration.rk4 import CH
from stickslip.model.systems.reduced import PAD_SUFFIX
from viser import uplot

if TYPE_CHECKING:
    from stickslip.app.live import Snapshot

Num = float | np.ndarray

PLOT_POINTS = 400
PLOT_HEIGHT = 150
Y_TICK_SPACE_PX = 18
PLOTS_WIDTH = 360  # px: the left panel
CONTROLS_WIDTH = 365  # px: the right panel
#: Spectrum: window (time units) and upper frequency (cycles per time unit; the pads' modes
#: lie at 1.3-3.1, stick-slip harmonics above).
SPECTRUM_WINDOW = 20.0
SPECTRUM_MAX = 10.0
SPECTRUM_FLOOR_DB = -80.0
#: Campbell grid: speeds from CAMPBELL_V_LO to max(CAMPBELL_V_HI, 1.25 v), this many points.
CAMPBELL_V_LO, CAMPBELL_V_HI, CAMPBELL_POINTS = 0.2, 2.5, 60
LISTEN_SECONDS = 2.0
#: Pads (model.systems.reduced.PAD_SUFFIX order): upper solid blue, lower dashed orange (told apart by
#: colour and by dash).
PAD_STYLE = (
    ("upper pad", "#1f77b4", ()),
    ("lower pad", "#e8710a", (7.0, 5.0)),
)
MODE_COLOURS = {"pads x": "#d62728", "pads y": "#2ca02c", "pads phi": "#9467bd", "disc M": "#555555"}
NOW_COLOUR, CRITICAL_COLOUR = "#111111", "#d62728"
SUP = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def configure_layout(server: viser.ViserServer) -> None:
    """Controls docked right, no share button; the plots panel (see `Readouts`) docks left."""
    server.gui.configure_theme(control_width="medium", show_share_button=False, brand_color=(31, 119, 180))
    server.gui.main_panel.dock_right()
    server.gui.main_panel.set_width(CONTROLS_WIDTH)


# --- units -------------------------------------------------------------------------
@dataclass(frozen=True)
class Display:
    """How a value is shown: the paper's dimensionless units, or SI via stickslip.model.description.units."""

    units: Units
    system: str = "dimensionless"

    @property
    def physical(self) -> bool:
        return self.system == "physical"

    def time(self, t: Num) -> Num:
        return self.units.seconds(t) * 1e3 if self.physical else t

    def speed(self, v: Num) -> Num:
        return self.units.speed_m_s(v) if self.physical else v

    def freq(self, f: Num) -> Num:
        return self.units.hz(f) / 1e3 if self.physical else f

    def growth(self, r: Num) -> Num:
        return self.units.rate_per_s(r) if self.physical else r

    def x(self, x: Num) -> Num:
        return self.units.x_mm(x) if self.physical else x

    @property
    def t_unit(self) -> str:
        return "ms" if self.physical else "dimensionless"

    @property
    def v_unit(self) -> str:
        return "m/s" if self.physical else "dimensionless"

    @property
    def f_unit(self) -> str:
        return "kHz" if self.physical else "cycles per time unit"

    @property
    def growth_unit(self) -> str:
        return "1/s" if self.physical else "1 per time unit"

    @property
    def x_label(self) -> str:
        return "X (mm)" if self.physical else "x = X/L"

    def note(self) -> str:
        """One line on what the units are."""
        u = self.units
        ms = 1e3 * u.second_per_unit
        base = (
            f"1 time unit = {ms:.3g} ms, frequency 1 = {u.hz(1.0) / 1e3:.3g} kHz, "
            f"speed 1 = {u.speed_m_s(1.0):.4g} m/s, x = 1: {u.x_mm(1.0):.4g} mm"
        )
        if self.physical:
            return f"SI units (via Eq. 3's scales: {base})"
        return f"t, v, f and rates in the paper's dimensionless units (Eq. 3): {base}"


# --- y axes whose ticks stay distinct ---------------------------------------------------
@dataclass(frozen=True)
class YFrame:
    """A y axis shown as (value - offset) / 10**exponent over [lo, hi] (display units).

    uPlot prints tick values with at most three decimals, so a flat signal (x at 0.0110 +-
    1e-6) would print "0.011" at every tick; scaling the displayed values keeps them distinct,
    and the axis label says what was done.
    """

    offset: float
    exponent: int
    lo: float
    hi: float

    def apply(self, y: np.ndarray) -> np.ndarray:
        return (y - self.offset) / 10.0**self.exponent

    def label(self, name: str) -> str:
        text = name
        if self.offset != 0.0:
            sign = "−" if self.offset > 0 else "+"
            text += f" {sign} {abs(self.offset):.6g}"
        if self.exponent != 0:
            text += f"  (×10{str(self.exponent).translate(SUP)})"
        return text

    def holds(self, lo: float, hi: float) -> bool:
        """True while data in [lo, hi] fits this frame and fills a fair part of it."""
        a, b = self.apply(np.array([lo, hi]))
        span = self.hi - self.lo
        return self.lo <= a and b <= self.hi and (b - a) > 0.2 * span


def y_frame(lo: float, hi: float) -> YFrame:
    """An offset, engineering exponent and padded range that show [lo, hi] with distinct ticks."""
    mag = max(abs(lo), abs(hi))
    span = hi - lo
    floor = max(mag * 1e-9, 1e-15)
    if not span > floor:  # flat (or a single value): show a band around it
        span = max(mag * 1e-6, 1e-12) if mag > 0 else 2.0
        lo, hi = lo - span / 2, hi + span / 2
    # three decimals resolve ticks of a span >= 0.01; below that (or for huge spans) scale by 10^3k
    exponent = 0 if 0.01 <= span < 1e5 else 3 * math.floor(math.log10(span) / 3)
    offset = 0.0
    if mag > 100.0 * span:  # the mean would swamp the ticks: subtract a rounded offset
        q = 10.0 ** math.floor(math.log10(span))
        offset = round(0.5 * (lo + hi) / q) * q
    scale = 10.0**exponent
    a, b = (lo - offset) / scale, (hi - offset) / scale
    pad = 0.08 * (b - a)
    return YFrame(offset, exponent, a - pad, b + pad)


# --- one plot ---------------------------------------------------------------------------
class Plot:
    """A uPlot whose y axis is framed by `y_frame` (re-framed only when the data leaves it)."""

    def __init__(
        self,
        server: viser.ViserServer,
        title: str,
        series: tuple[uplot.Series, ...],
        x_label: str,
        y_label: str,
        fixed_y: tuple[float, float] | None = None,
        height: int = PLOT_HEIGHT,
        x_span: tuple[float, float] = (-1.0, 0.0),
    ) -> None:
        self.server, self.y_name, self.x_label, self.fixed_y = server, y_label, x_label, fixed_y
        self.title = title
        self.frame: YFrame | None = None
        n = len(series)
        # a fixed x range (x_span): viser's client would otherwise carry the old relative x bounds
        # into a chart that was made again (a new y frame), and show an empty window
        self.x_span = x_span
        self.handle = server.gui.add_uplot(
            (np.array(x_span, dtype=float), *(np.zeros(2) for _ in range(n - 1))),
            series,
            title=title,
            height=height,
            scales=self._scales(fixed_y or (-1.0, 1.0)),
            axes=self._axes(y_label),
            legend=uplot.Legend(show=True, live=False),
            cursor=uplot.Cursor(show=False),
        )

    def _scales(self, y_range: tuple[float, float]) -> dict[str, uplot.Scale]:
        return {"x": uplot.Scale(time=False, range=self.x_span), "y": uplot.Scale(range=y_range)}

    def _axes(self, y_label: str) -> tuple[uplot.Axis, uplot.Axis]:
        return (
            uplot.Axis(label=self.x_label, labelSize=18, size=30),
            # space: the least pixels between y ticks (uPlot's 30 lets a short chart fall back to a
            # single "0" tick when its range spans just under two increments)
            uplot.Axis(label=y_label, labelSize=18, size=52, space=Y_TICK_SPACE_PX),
        )

    def relabel(self, x_label: str, y_label: str, x_span: tuple[float, float]) -> None:
        """New axis names and x span (the units changed): the chart is made again."""
        if (x_label, y_label, x_span) != (self.x_label, self.y_name, self.x_span):
            self.x_label, self.y_name, self.x_span, self.frame = x_label, y_label, x_span, None
            with self.server.atomic():
                self.handle.axes = self._axes(y_label)
                self.handle.scales = self._scales(self.fixed_y or (-1.0, 1.0))

    def draw(self, x: np.ndarray, ys: list[np.ndarray]) -> None:
        """Show ys against x (display units); frames the y axis unless it is fixed."""
        if self.fixed_y is None:
            finite = np.concatenate([y[np.isfinite(y)] for y in ys] or [np.zeros(1)])
            lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 0.0)
            if self.frame is None or not self.frame.holds(lo, hi):
                self.frame = y_frame(lo, hi)
                with self.server.atomic():  # one client update
                    # the y axis keeps its name; the title says how the ticks are shifted and scaled
                    # (a vertical axis label has no room for it)
                    sym = self.y_name.split(" ", 1)[0]
                    shown = self.frame.label(sym)
                    self.handle.title = self.title if shown == sym else f"{self.title}:  axis = {shown}"
                    self.handle.scales = self._scales((self.frame.lo, self.frame.hi))
            ys = [self.frame.apply(y) for y in ys]
        self.handle.data = (np.asarray(x, dtype=float), *(np.asarray(y, dtype=float) for y in ys))


def _pad_series(symbol: str) -> tuple[uplot.Series, ...]:
    return (
        uplot.Series(label="t"),
        *(
            uplot.Series(label=f"{symbol}, {name}", stroke=colour, width=1.5, dash=dash)
            for name, colour, dash in PAD_STYLE
        ),
    )


# --- the Campbell grid, off the render thread ---------------------------------------------
class CampbellSource:
    """Computes `stability.campbell` on a worker thread whenever the parameters change."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.error: str | None = None  # why the last grid could not be computed
        self._wanted: tuple | None = None
        self._params: Params | None = None
        self._result: tuple[tuple, stability.Campbell] | None = None
        self._wake = threading.Event()
        self._thread = threading.Thread(target=self._run, name="campbell", daemon=True)
        self._thread.start()

    @staticmethod
    def key(params: Params) -> tuple:
        """Everything but the speed law and the run length (the grid covers every v)."""
        rest = sorted((k, val) for k, val in params.values.items() if k not in ("v", "decel", "t_end"))
        return (*rest, grid_top(params.v))

    def request(self, params: Params) -> None:
        key = self.key(params)
        with self._lock:
            if key != self._wanted:
                self._wanted, self._params = key, params
                self._wake.set()

    def latest(self) -> stability.Campbell | None:
        """The grid for the last requested parameters, or None while it is being computed."""
        with self._lock:
            if self._result is not None and self._result[0] == self._wanted:
                return self._result[1]
            return None

    def _run(self) -> None:
        while True:
            self._wake.wait()
            self._wake.clear()
            with self._lock:
                key, params = self._wanted, self._params
            if params is None:
                continue
            p = params.with_(model="reduced")  # the linear analysis is the reduced model's
            grid = np.linspace(CAMPBELL_V_LO, grid_top(params.v), CAMPBELL_POINTS)
            try:
                result = stability.campbell(p, grid)
            except Exception as exc:  # shown on the page (`error`), the worker goes on
                with self._lock:
                    self.error, self._result = f"{type(exc).__name__}: {exc}", None
                continue
            with self._lock:
                self.error, self._result = None, (key, result)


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


def _with_markers(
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


# --- the readouts and plots ---------------------------------------------------------------
class Readouts:
    """Numbers, status, time plots, spectrum, Campbell panel and the Listen control.

    ``listen`` (optional) is called on the render thread with the number of physical seconds
    wanted and returns WAV bytes (or raises with a message for the page).
    """

    def __init__(
        self,
        server: viser.ViserServer,
        params: Params,
        listen: Callable[[float], bytes] | None = None,
        order: float = 1.0,
    ) -> None:
        gui = server.gui
        self.server = server
        self.display = Display(Units.of(params))
        self.campbell = CampbellSource()
        self._listen_fn = listen
        self._listen_wanted = False
        self._drawn_campbell: tuple | None = None
        self._campbell_frame: dict[int, tuple] = {}
        with gui.add_folder("Readouts", order=order):
            self.banner = gui.add_html("")
            self.t = gui.add_text("sim time t", "0", disabled=True)
            self.v = gui.add_text("disc speed v", "0", disabled=True)
            self.table = gui.add_html("")
            self.units = gui.add_dropdown("units", SYSTEMS, initial_value="dimensionless")
            self.units_note = gui.add_markdown("")
        if listen is not None:
            with gui.add_folder("Listen", order=order + 0.5, expand_by_default=True):
                self.listen_button = gui.add_button(
                    f"Listen (last {LISTEN_SECONDS:g} s)",
                    hint="the run's sound (app/sound.py), in physical time",
                )
                self.audio = gui.add_html("")
            self.listen_button.on_click(lambda _: self._want_listen())

        self.plots = gui.add_panel()
        with self.plots.add_tab("Signals", viser.Icon.CHART_LINE):
            d = self.display
            span = (-float(d.time(HISTORY_TIME)), 0.0)
            tl = _t_label(d)
            self.plot_x = Plot(server, "pad displacement x", _pad_series("x"), tl, d.x_label, x_span=span)
            self.plot_vr = Plot(server, "relative velocity v_r", _pad_series("v_r"), tl, "v_r", x_span=span)
            self.plot_mu = Plot(server, "friction mu (Eq. 6)", _pad_series("mu"), tl, "mu", x_span=span)
            self.plot_f = Plot(
                server,
                f"spectrum of x1, upper pad (last {SPECTRUM_WINDOW:g} time units)",
                (uplot.Series(label="f"), uplot.Series(label="|X1|", stroke="#1f77b4", width=1.5)),
                f"f ({d.f_unit})",
                "dB re peak",
                fixed_y=(SPECTRUM_FLOOR_DB, 5.0),
                x_span=(0.0, float(d.freq(SPECTRUM_MAX))),
            )
        with self.plots.add_tab("Campbell", viser.Icon.CHART_DOTS):
            self.camp_md = gui.add_markdown("*Campbell diagram: computing the eigenvalues ...*")
            self.camp_f = gui.add_uplot(
                (np.zeros(2), np.zeros(2)), (uplot.Series(label="v"), uplot.Series(label="…")), height=230
            )
            self.camp_g = gui.add_uplot(
                (np.zeros(2), np.zeros(2)), (uplot.Series(label="v"), uplot.Series(label="…")), height=230
            )
        self.plots.dock_left()
        self.plots.set_width(PLOTS_WIDTH)

        def on_units(_: object) -> None:
            self.display = Display(self.display.units, self.units.value)

        self.units.on_update(on_units)

    # --- called from the render thread -------------------------------------------------
    def update_fast(self, snap: Snapshot) -> None:
        """The numbers that move with every frame (same snapshot as the 3D label)."""
        d = self.display
        self.t.label = "sim time t" + (f" ({d.t_unit})" if d.physical else "")
        self.v.label = "disc speed v" + (f" ({d.v_unit})" if d.physical else "")
        self.t.value = f"{d.time(snap.t):.4f}"
        self.v.value = f"{d.speed(snap['v']):.4f}"

    def update_slow(self, snap: Snapshot, rows_for: Callable[[float], np.ndarray]) -> None:
        """Status, tables and plots (a few times a second). ``rows_for(duration)`` gives the
        last ``duration`` time units of trace rows (for the spectrum and Listen)."""
        d = self.display
        if d.units.sqrt_eta0 != Units.of(snap.params).sqrt_eta0:
            self.display = d = Display(Units.of(snap.params), d.system)
        self.banner.content = banner_html(snap)
        self.table.content = table_html(snap, d)
        self.units_note.content = f"<small>{html.escape(d.note())}</small>"
        self._plots(snap, rows_for, d)
        self._campbell(snap, d)
        if self._listen_wanted:
            self._listen_wanted = False
            self._listen()

    def _plots(self, snap: Snapshot, rows_for: Callable[[float], np.ndarray], d: Display) -> None:
        h = snap.history
        if len(h) < 2:
            return
        h = h[:: max(1, len(h) // PLOT_POINTS)]
        t = h[:, CH["t"]] - h[-1, CH["t"]]  # time before now: the x range stays [-5, 0]
        if t[0] > -HISTORY_TIME:  # a young run: a gap (NaN, not drawn) back to the window's start
            h, t = np.concatenate([np.full((1, h.shape[1]), np.nan), h]), np.concatenate([[-HISTORY_TIME], t])
        t = d.time(t)
        tl, span = _t_label(d), (-float(d.time(HISTORY_TIME)), 0.0)
        self.plot_x.relabel(tl, d.x_label, span)
        self.plot_vr.relabel(tl, "v_r" + (" (m/s)" if d.physical else ""), span)
        self.plot_mu.relabel(tl, "mu", span)
        self.plot_x.draw(t, [d.x(h[:, CH[f"x_{s}"]]) for s in PAD_SUFFIX])
        self.plot_vr.draw(t, [d.speed(h[:, CH[f"vr_{s}"]]) for s in PAD_SUFFIX])
        self.plot_mu.draw(t, [h[:, CH[f"mu_{s}"]] for s in PAD_SUFFIX])
        f, db = spectrum_db(rows_for(SPECTRUM_WINDOW))
        self.plot_f.relabel(f"f ({d.f_unit})", "dB re peak", (0.0, float(d.freq(SPECTRUM_MAX))))
        self.plot_f.draw(d.freq(f), [db])

    def _campbell(self, snap: Snapshot, d: Display) -> None:
        self.campbell.request(snap.params)
        camp = self.campbell.latest()
        if camp is None:
            why = self.campbell.error
            self.camp_md.content = (
                f"**Campbell diagram failed:** {html.escape(why)}"
                if why
                else "*Campbell diagram: computing the eigenvalues over v ...*"
            )
            return
        v_now = snap["v"]
        key = (id(camp), round(v_now, 3), d.system)
        if key == self._drawn_campbell:
            return
        self._drawn_campbell = key
        v_c = camp.critical_speed
        crit = "no v_c in [0.2, 2]" if v_c is None else f"critical speed v_c = {d.speed(v_c):.4g} {d.v_unit}"
        verdict = verdict_from(camp, v_now)["max_real"]
        where = (
            "unstable: stick-slip expected"
            if verdict is not None and verdict > 0
            else "stable"
            if verdict is not None
            else "at rest"
        )
        self.camp_md.content = (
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
        mode_series = []
        count = {n: camp.names.count(n) for n in camp.names}
        seen: dict[str, int] = {}
        for name in camp.names:
            seen[name] = seen.get(name, 0) + 1
            label = name if count[name] == 1 else f"{name} ({seen[name]})"
            dash = () if seen[name] == 1 else (6.0, 4.0)
            colour = MODE_COLOURS.get(name, "#888888")
            mode_series.append(uplot.Series(label=label, stroke=colour, width=1.5, dash=dash))
        tail = (
            uplot.Series(label="now", stroke=NOW_COLOUR, width=2.0),
            uplot.Series(label="v_c", stroke=CRITICAL_COLOUR, width=2.0, dash=(3.0, 3.0)),
        )
        x_label = f"v ({d.v_unit})"
        frame = (id(camp), d.system)
        for handle, curves, span, y_label, title in (
            (self.camp_f, freq, fspan, f"f ({d.f_unit})", "frequency Im(λ)/2π of each mode"),
            (self.camp_g, grow, gspan, f"Re(λ) ({d.growth_unit})", "growth rate Re(λ): above 0 grows"),
        ):
            xs, ys = _with_markers(vs, curves, marks, span)
            if handle is self.camp_g:  # the stability boundary Re = 0
                ys.append(np.zeros(len(xs)))
            if self._campbell_frame.get(id(handle)) != frame:  # a new grid or units: set the chart up
                self._campbell_frame[id(handle)] = frame
                zero = (
                    (uplot.Series(label="Re = 0", stroke="#999999", width=1.0),)
                    if handle is self.camp_g
                    else ()
                )
                pad = 0.05 * (span[1] - span[0])
                with self.server.atomic():
                    handle.series = (uplot.Series(label="v"), *mode_series, *tail, *zero)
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

    # --- Listen --------------------------------------------------------------------------
    def _want_listen(self) -> None:
        self._listen_wanted = True  # the render thread makes the clip (callbacks only set flags)

    def _listen(self) -> None:
        assert self._listen_fn is not None
        try:
            wav = self._listen_fn(LISTEN_SECONDS)
        except Exception as exc:  # shown on the page: the control must say why there is no sound
            self.audio.content = f"<p style='color:#b00020'>no sound: {html.escape(str(exc))}</p>"
            return
        self.audio.content = audio_html(wav)


def exaggeration_sliders(gui: viser.GuiApi, view: object) -> None:
    """The drawn deflections' scales (drawing only): disc and pads apart when the scene has both."""
    both = hasattr(view, "pad_exaggeration")
    names = ("disc_exaggeration", "pad_exaggeration") if both else ("exaggeration",)
    for name in names:
        now = float(getattr(view, name))
        label = name.replace("_", " ")
        slider = gui.add_slider(label, min=0.0, max=max(10000.0, now), step=100.0, initial_value=now)

        def apply(_: object, name: str = name, slider: viser.GuiSliderHandle = slider) -> None:
            setattr(view, name, float(slider.value))  # a view setting: drawing only

        slider.on_update(apply)


def _t_label(d: Display) -> str:
    return f"t − now ({d.t_unit})"


def spectrum_db(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x1's amplitude spectrum (stickslip.model.analysis.regime.spectrum) in dB re its peak, bins up to
    SPECTRUM_MAX, starting at 0 and ending at SPECTRUM_MAX (the chart's x range never moves);
    the floor where there is no data yet."""
    floor = (np.array([0.0, SPECTRUM_MAX]), np.full(2, SPECTRUM_FLOOR_DB))
    if len(rows) < 64:
        return floor
    f, amp = spectrum(rows[:, CH["t"]], rows[:, CH["x_u"]])
    keep = f <= SPECTRUM_MAX
    f, amp = f[keep], amp[keep]
    peak = amp[f > 0].max() if (f > 0).any() else 0.0
    if not peak > 0:
        return floor
    db = np.maximum(20.0 * np.log10(np.maximum(amp, 1e-300) / peak), SPECTRUM_FLOOR_DB)
    if f[-1] < SPECTRUM_MAX:
        f, db = np.append(f, SPECTRUM_MAX), np.append(db, db[-1])
    return f, db


def audio_html(wav: bytes) -> str:
    """An <audio> element that plays ``wav`` (a data URI; see DEPENDENCIES.md)."""
    data = base64.b64encode(wav).decode("ascii")
    return (
        f"<audio controls autoplay data-bytes='{len(wav)}' style='width:100%' "
        f"src='data:audio/wav;base64,{data}'></audio>"
    )


def banner_html(snap: Snapshot) -> str:
    """The status line on top of the readouts: an error (red), start-up (amber), a message."""
    if getattr(snap, "error", None):
        return (
            "<div id='stickslip-error' style='background:#fde8e8;color:#8b0000;padding:6px;"
            f"border-radius:4px;font-weight:600'>error: {html.escape(snap.error)}</div>"
        )
    if getattr(snap, "phase", "running") == "starting":
        elapsed = time.perf_counter() - snap.phase_since if snap.phase_since else 0.0
        return (
            "<div id='stickslip-compiling' style='background:#fff4d6;color:#6b4e00;padding:6px;"
            f"border-radius:4px'>{html.escape(snap.message)}: {elapsed:.0f} s so far</div>"
        )
    if snap.message:
        return f"<div style='color:#333;font-size:0.85em'>{html.escape(snap.message)}</div>"
    return ""


def recording_text(path: str | None) -> str:
    """'recording to PATH (1.2 MB)' while recording, else 'not recording'."""
    if not path:
        return "not recording"
    try:
        size = os.path.getsize(path)
    except OSError:
        size = 0
    return f"recording to {path} ({size / 1e6:.1f} MB)"


def table_html(snap: Snapshot, d: Display) -> str:
    """Regime, statistics, rate, stability verdict and recording, as a compact table."""
    from stickslip.app.live import regime_text

    re, v_c = snap.verdict.get("max_real"), snap.verdict.get("critical_speed")
    if re is None:
        stab = "disc at rest: no sliding equilibrium"
    else:
        state = "UNSTABLE (stick-slip expected)" if re > 0 else "stable (oscillations decay)"
        stab = f"{state}; largest Re(λ) {d.growth(re):+.3g} {d.growth_unit}"
    crit = f"{d.speed(v_c):.4g} {d.v_unit}" if v_c is not None else "none in [0.2, 2]"
    f_dom = f"{d.freq(snap.dominant_hz):.4g} {'kHz' if d.physical else 'cycles/unit'}"
    sps = snap.steps_per_s
    if getattr(snap, "phase", "running") == "starting":
        rate = "starting"
    elif sps > 0:
        rate = f"{sps * snap.params.dt:.3g} time units/s ({sps / 1e6:.2f} M steps/s)"
    else:
        rate = f"{snap.rate:g} time units/s"
    rate += "" if snap.playing else "  [paused]"
    if getattr(snap, "phase", "running") != "running" and snap.steps_per_s == 0 and snap.t == 0.0:
        wait = "once the kernels are ready" if snap.phase == "starting" else "—"
        return f"<table style='font-size:0.8em'><tr><td>readouts {wait}</td></tr></table>"
    rows = (
        ("regime", regime_text(snap)),
        ("stick time", f"{100 * snap.stick_fraction:.1f} % of the last 5 units"),
        ("dominant frequency", f_dom),
        ("sim rate", rate),
        ("stability", stab),
        ("critical speed", crit),
        ("recording", recording_text(snap.recording)),
    )
    body = "".join(
        f"<tr><td style='color:#666;padding-right:8px;white-space:nowrap'>{html.escape(k)}</td>"
        f"<td>{html.escape(v)}</td></tr>"
        for k, v in rows
    )
    return f"<table style='font-size:0.8em;line-height:1.25'>{body}</table>"


__all__ = [
    "CampbellSource",
    "Display",
    "Plot",
    "Readouts",
    "YFrame",
    "audio_html",
    "configure_layout",
    "exaggeration_sliders",
    "spectrum_db",
    "verdict_from",
    "y_frame",
]
