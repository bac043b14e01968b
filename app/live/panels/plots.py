"""The pages' time plots: uPlot charts whose y axes keep distinct ticks, and the spectrum.

`y_frame` picks an offset, an engineering exponent and a padded range so that uPlot's
three-decimal tick labels stay distinct however flat a signal is (`YFrame`), never narrower than
the chart's floor on its span (so a signal at rest, or in steady sliding, is a flat line on plain
ticks, not its round-off magnified to ×10⁻¹⁵); `Plot` is one chart framed that way, re-framed only
when the data leaves its frame; `pad_series` styles
the two pads apart (colour and dash); `spectrum_db` is x1's amplitude spectrum in dB for
the spectrum chart. The panel that lays these out is app/live/panels/layout.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import viser
from viser import uplot

from stickslip.model.analysis.regime import spectrum
from stickslip.model.systems.layout import CH

PLOT_HEIGHT = 150
Y_TICK_SPACE_PX = 18
#: Spectrum: window (time units) and upper frequency (cycles per time unit; the pads' modes
#: lie at 1.3-3.1, stick-slip harmonics above).
SPECTRUM_WINDOW = 20.0
SPECTRUM_MAX = 10.0
SPECTRUM_FLOOR_DB = -80.0
#: Pads (model.systems.reduced.PAD_SUFFIX order): upper solid blue, lower dashed orange (told apart by
#: colour and by dash).
PAD_STYLE = (
    ("upper pad", "#1f77b4", ()),
    ("lower pad", "#e8710a", (7.0, 5.0)),
)
SUP = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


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
    min_span: float = 0.0  # the floor on the span (data units) this frame was made with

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
        """True while data in [lo, hi] fits this frame and fills a fair part of it (or the frame
        is already at its floor)."""
        a, b = self.apply(np.array([lo, hi]))
        span = self.hi - self.lo
        at_floor = span <= 1.2 * self.min_span / 10.0**self.exponent
        return self.lo <= a and b <= self.hi and ((b - a) > 0.2 * span or at_floor)


def y_frame(lo: float, hi: float, min_span: float = 0.0) -> YFrame:
    """An offset, engineering exponent and padded range that show [lo, hi] with distinct ticks,
    spanning at least ``min_span`` (centred on the data): a narrower signal is drawn flat."""
    if hi - lo < min_span:
        mid = 0.5 * (lo + hi)
        lo, hi = mid - 0.5 * min_span, mid + 0.5 * min_span
    mag = max(abs(lo), abs(hi))
    span = hi - lo
    floor = max(mag * 1e-9, 1e-15)
    if not span > floor:  # flat (or a single value): show a band around it
        span = max(mag * 1e-6, 1e-12) if mag > 0 else 2.0
        lo, hi = lo - span / 2, hi + span / 2
    # three decimals resolve ticks of a span >= 0.01; below that (or for huge spans) scale by 10^3k
    exponent = (
        0 if 0.01 * (1 - 1e-9) <= span < 1e5 else 3 * math.floor(math.log10(span) / 3)
    )  # a floor of 0.01: plain
    offset = 0.0
    if mag > 100.0 * span:  # the mean would swamp the ticks: subtract a rounded offset
        q = 10.0 ** math.floor(math.log10(span))
        offset = round(0.5 * (lo + hi) / q) * q
    scale = 10.0**exponent
    a, b = (lo - offset) / scale, (hi - offset) / scale
    pad = 0.08 * (b - a)
    return YFrame(offset, exponent, a - pad, b + pad, min_span)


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
        min_span: float = 0.0,
    ) -> None:
        self.server, self.y_name, self.x_label, self.fixed_y = server, y_label, x_label, fixed_y
        self.min_span = min_span  # the floor on the y axis's span (display units): round-off stays flat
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

    def relabel(
        self, x_label: str, y_label: str, x_span: tuple[float, float], min_span: float | None = None
    ) -> None:
        """New axis names, x span and y floor (the units changed): the chart is made again."""
        if min_span is not None and min_span != self.min_span:
            self.min_span, self.frame = min_span, None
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
                self.frame = y_frame(lo, hi, self.min_span)
                with self.server.atomic():  # one client update
                    # the y axis keeps its name; the title says how the ticks are shifted and scaled
                    # (a vertical axis label has no room for it)
                    sym = self.y_name.split(" ", 1)[0]
                    shown = self.frame.label(sym)
                    self.handle.title = self.title if shown == sym else f"{self.title}  (ticks: {shown})"
                    self.handle.scales = self._scales((self.frame.lo, self.frame.hi))
            ys = [self.frame.apply(y) for y in ys]
        self.handle.data = (np.asarray(x, dtype=float), *(np.asarray(y, dtype=float) for y in ys))


def pad_series(symbol: str) -> tuple[uplot.Series, ...]:
    return (
        uplot.Series(label="t"),
        *(
            uplot.Series(label=f"{symbol}, {name}", stroke=colour, width=1.5, dash=dash)
            for name, colour, dash in PAD_STYLE
        ),
    )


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


__all__ = [
    "PAD_STYLE",
    "SPECTRUM_FLOOR_DB",
    "SPECTRUM_MAX",
    "SPECTRUM_WINDOW",
    "Plot",
    "YFrame",
    "pad_series",
    "spectrum_db",
    "y_frame",
]
