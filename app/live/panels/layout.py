"""The live and replay pages' panels: layout, readouts, the plots panel and Listen.

Layout (`configure_layout`): the controls and readouts dock to the right, a second panel
with the plots docks to the left, the 3D scene sits between them; at 1600x1000 every plot
is on screen without scrolling. `Readouts` draws one `Snapshot` (stickslip.app.live.panels.snapshot) at
a time: the fast numbers (t, v) with every frame, the status banner, the table, the plots,
the Campbell and the Bifurcation tabs a few times a second; `Listen` plays the run's sound.
Values show in the paper's dimensionless units or in SI (the units toggle,
stickslip.app.live.panels.display). The charts themselves are plots.py's (time plots,
spectrum), campbell.py's (eigenvalues over v, computed off the render thread) and
bifurcation.py's (the continued cycles over v, loaded or computed in a niced child
process). Nothing here touches the simulation.
"""

from __future__ import annotations

import base64
import html
import os
import time
from collections.abc import Callable

import numpy as np
import viser
from viser import uplot

from stickslip.app.live.panels.bifurcation import BifurcationTab, DiagramSource
from stickslip.app.live.panels.campbell import CampbellTab, critical_range_text
from stickslip.app.live.panels.display import Display
from stickslip.app.live.panels.plots import (
    SPECTRUM_FLOOR_DB,
    SPECTRUM_MAX,
    SPECTRUM_WINDOW,
    Plot,
    pad_series,
    spectrum_db,
)
from stickslip.app.live.panels.snapshot import HISTORY_TIME, Snapshot, regime_text
from stickslip.model.description.params import Params
from stickslip.model.description.units import SYSTEMS, Units
from stickslip.model.systems.layout import CH
from stickslip.model.systems.reduced import PAD_SUFFIX

PLOT_POINTS = 400
#: The least span of each time plot's y axis, in the paper's units (`Plot`'s floor): a pad at rest or
#: in steady sliding is a flat line on plain ticks, not its round-off magnified (v_r at ×10⁻¹⁵ at rest,
#: mu at ×10⁻⁹ at v = 2). Stick-slip spans x ~0.1, v_r ~2 and mu ~0.25 at v = 1.
SPAN_FLOOR = {"x": 0.01, "v_r": 0.05, "mu": 0.02}
PLOTS_WIDTH = 360  # px: the left panel
CONTROLS_WIDTH = 365  # px: the right panel
LISTEN_SECONDS = 2.0


def configure_layout(server: viser.ViserServer) -> None:
    """Controls docked right, no share button; the plots panel (see `Readouts`) docks left."""
    server.gui.configure_theme(control_width="medium", show_share_button=False, brand_color=(31, 119, 180))
    server.gui.main_panel.dock_right()
    server.gui.main_panel.set_width(CONTROLS_WIDTH)


# --- the readouts and plots ---------------------------------------------------------------
class Readouts:
    """Numbers, status, time plots, spectrum, Campbell panel and the Listen control.

    ``listen`` (optional) is called on the render thread with the number of physical seconds
    wanted and returns WAV bytes and their level line (or raises with a message for the page).
    ``diagram`` is where the Bifurcation tab gets its diagram (default: the cache, or computed in
    the background).
    """

    def __init__(
        self,
        server: viser.ViserServer,
        params: Params,
        listen: Callable[[float], tuple[bytes, str]] | None = None,
        order: float = 1.0,
        diagram: DiagramSource | None = None,
    ) -> None:
        gui = server.gui
        self.server = server
        self.display = Display(Units.of(params))
        self._listen_fn = listen
        self._listen_wanted = False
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
            floor = span_floors(d)
            self.plot_x = Plot(
                server, "pad displacement x", pad_series("x"), tl, d.x_label, x_span=span, min_span=floor["x"]
            )
            self.plot_vr = Plot(
                server,
                "relative velocity v_r",
                pad_series("v_r"),
                tl,
                "v_r",
                x_span=span,
                min_span=floor["v_r"],
            )
            self.plot_mu = Plot(
                server, "friction mu (Eq. 6)", pad_series("mu"), tl, "mu", x_span=span, min_span=floor["mu"]
            )
            self.plot_f = Plot(
                server,
                spectrum_title(d),
                (uplot.Series(label="f"), uplot.Series(label="|X1|", stroke="#1f77b4", width=1.5)),
                f"f ({d.f_unit})",
                "dB re peak",
                fixed_y=(SPECTRUM_FLOOR_DB, 5.0),
                x_span=(0.0, float(d.freq(SPECTRUM_MAX))),
            )
        with self.plots.add_tab("Campbell", viser.Icon.CHART_DOTS):
            self.campbell_tab = CampbellTab(server)
        with self.plots.add_tab("Bifurcation", viser.Icon.CHART_DOTS_2):
            self.bifurcation_tab = BifurcationTab(server, diagram)
        self.campbell = self.campbell_tab.source  # the grid (the replay's verdict reads it)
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
        self.t.value = f"{d.time(snap.t):.4f}"  # type: ignore[misc]  # viser's stubs: read-only; a setter at run time
        self.v.value = f"{d.speed(snap['v']):.4f}"  # type: ignore[misc]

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
        self.campbell_tab.draw(snap, d)
        self.bifurcation_tab.draw(snap, d)
        if self._listen_wanted:
            self._listen_wanted = False
            self._listen()

    def _plots(self, snap: Snapshot, rows_for: Callable[[float], np.ndarray], d: Display) -> None:
        h = snap.history
        if len(h) < 2:
            return
        h = h[:: max(1, len(h) // PLOT_POINTS)]
        t = h[:, CH["t"]] - h[-1, CH["t"]]  # time before now: the x range stays [-HISTORY_TIME, 0]
        if t[0] > -HISTORY_TIME:  # a young run: a gap (NaN, not drawn) back to the window's start
            h, t = np.concatenate([np.full((1, h.shape[1]), np.nan), h]), np.concatenate([[-HISTORY_TIME], t])
        t = d.time(t)
        tl, span = _t_label(d), (-float(d.time(HISTORY_TIME)), 0.0)
        floor = span_floors(d)
        self.plot_x.relabel(tl, d.x_label, span, floor["x"])
        self.plot_vr.relabel(tl, "v_r" + (" (m/s)" if d.physical else ""), span, floor["v_r"])
        self.plot_mu.relabel(tl, "mu", span, floor["mu"])
        self.plot_x.draw(t, [d.x(h[:, CH[f"x_{s}"]]) for s in PAD_SUFFIX])
        self.plot_vr.draw(t, [d.speed(h[:, CH[f"vr_{s}"]]) for s in PAD_SUFFIX])
        self.plot_mu.draw(t, [h[:, CH[f"mu_{s}"]] for s in PAD_SUFFIX])
        f, db = spectrum_db(rows_for(SPECTRUM_WINDOW))
        self.plot_f.relabel(f"f ({d.f_unit})", "dB re peak", (0.0, float(d.freq(SPECTRUM_MAX))))
        if self.plot_f.title != spectrum_title(d):
            self.plot_f.title = self.plot_f.handle.title = spectrum_title(d)
        self.plot_f.draw(d.freq(f), [db])

    # --- Listen --------------------------------------------------------------------------
    def _want_listen(self) -> None:
        self._listen_wanted = True  # the render thread makes the clip (callbacks only set flags)

    def _listen(self) -> None:
        assert self._listen_fn is not None
        try:
            wav, level = self._listen_fn(LISTEN_SECONDS)
        except Exception as exc:  # shown on the page: the control must say why there is no sound
            self.audio.content = f"<p style='color:#b00020'>no sound: {html.escape(str(exc))}</p>"
            return
        self.audio.content = audio_html(wav, level)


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


def span_floors(d: Display) -> dict[str, float]:
    """`SPAN_FLOOR` in the page's units now (x in mm and v_r in m/s when physical)."""
    return {
        "x": float(d.x(SPAN_FLOOR["x"])),
        "v_r": float(d.speed(SPAN_FLOOR["v_r"])),
        "mu": SPAN_FLOOR["mu"],
    }


def spectrum_title(d: Display) -> str:
    return f"spectrum of x1, upper pad (last {window_text(SPECTRUM_WINDOW, d)})"


def _t_label(d: Display) -> str:
    return f"t − now ({d.t_unit})"


def audio_html(wav: bytes, level: str = "") -> str:
    """An <audio> element that plays ``wav`` (a data URI; see DEPENDENCIES.md), with its level line."""
    data = base64.b64encode(wav).decode("ascii")
    note = (
        f"<div id='stickslip-listen-level' style='font-size:0.8em'>{html.escape(level)}</div>"
        if level
        else ""
    )
    return (
        f"<audio controls autoplay data-bytes='{len(wav)}' style='width:100%' "
        f"src='data:audio/wav;base64,{data}'></audio>{note}"
    )


def banner_html(snap: Snapshot) -> str:
    """The status line on top of the readouts: an error (red), start-up (amber), a message."""
    error: str | None = getattr(snap, "error", None)
    if error:
        return (
            "<div id='stickslip-error' style='background:#fde8e8;color:#8b0000;padding:6px;"
            f"border-radius:4px;font-weight:600'>error: {html.escape(error)}</div>"
        )
    if getattr(snap, "phase", "running") == "starting":
        elapsed = time.perf_counter() - snap.phase_since if snap.phase_since else 0.0
        return (
            "<div id='stickslip-compiling' style='background:#fff4d6;color:#6b4e00;padding:6px;"
            f"border-radius:4px'>{html.escape(snap.message)}: {elapsed:.0f} s so far</div>"
        )
    if snap.message.startswith("error: "):  # a recording that stopped on a write failure; the run goes on
        return (
            "<div id='stickslip-recording-error' style='background:#fde8e8;color:#8b0000;padding:6px;"
            f"border-radius:4px'>{html.escape(snap.message)}</div>"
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


def rate_text(rate: float, d: Display) -> str:
    """A simulation rate (time units per wall second) in the page's units: ms of the run per s."""
    return f"{d.time(rate):.3g} ms of the run per s" if d.physical else f"{rate:.3g} time units/s"


def window_text(duration: float, d: Display) -> str:
    """A window of simulated time (time units) in the page's units: '5 time units' or '3.46 ms'."""
    return f"{d.time(duration):.3g} ms" if d.physical else f"{duration:g} time units"


def frequency_text(hz: float, d: Display) -> str:
    """The dominant frequency in the page's units; 0 (`window_statistics`: no oscillation) as a dash."""
    if hz <= 0.0:
        return "— (no oscillation)"
    return f"{d.freq(hz):.4g} {'kHz' if d.physical else 'cycles/unit'}"


def table_html(snap: Snapshot, d: Display) -> str:
    """Regime, statistics, rate, stability verdict and recording, as a compact table."""
    re, v_c = snap.verdict.get("max_real"), snap.verdict.get("critical_speed")
    if re is None:
        stab = "disc at rest: no sliding equilibrium"
    else:
        state = "UNSTABLE (stick-slip expected)" if re > 0 else "stable (oscillations decay)"
        stab = f"{state}; largest Re(λ) {d.growth(re):+.3g} {d.growth_unit}"
    crit = f"{d.speed(v_c):.4g} {d.v_unit}" if v_c is not None else f"none in {critical_range_text()}"
    f_dom = frequency_text(snap.dominant_hz, d)
    sps = snap.steps_per_s
    if getattr(snap, "phase", "running") == "starting":
        rate = "starting"
    elif sps > 0:
        rate = f"{rate_text(sps * snap.params.dt, d)} ({sps / 1e6:.2f} M steps/s)"
    else:
        rate = rate_text(snap.rate, d)
    rate += "" if snap.playing else "  [paused]"
    if getattr(snap, "phase", "running") != "running" and snap.steps_per_s == 0 and snap.t == 0.0:
        wait = "once the kernels are ready" if snap.phase == "starting" else "—"
        return f"<table style='font-size:0.8em'><tr><td>readouts {wait}</td></tr></table>"
    rows = (
        ("regime", regime_text(snap)),
        ("stick time", f"{100 * snap.stick_fraction:.1f} % of the last {window_text(HISTORY_TIME, d)}"),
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
    "Readouts",
    "audio_html",
    "banner_html",
    "configure_layout",
    "exaggeration_sliders",
    "frequency_text",
    "rate_text",
    "recording_text",
    "span_floors",
    "spectrum_title",
    "table_html",
    "window_text",
]
