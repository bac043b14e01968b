"""The readouts and live plots of the live and replay pages (viser GUI handles)."""

from __future__ import annotations

import numpy as np
import viser
from viser import uplot

from model.integrate import CH

PLOT_POINTS = 400


class Readouts:
    """Numbers and live plots beside the scene."""

    def __init__(self, server: viser.ViserServer) -> None:
        gui = server.gui
        with gui.add_folder("Readouts", order=1):
            self.t = gui.add_text("sim time t", "0", disabled=True)
            self.v = gui.add_text("disc speed v", "0", disabled=True)
            self.regime = gui.add_text("regime", "", disabled=True)
            self.stats = gui.add_text("stick time / dominant", "", disabled=True)
            self.rate = gui.add_text("sim rate", "", disabled=True)
            self.verdict = gui.add_markdown("")
            self.message = gui.add_markdown("")
        with gui.add_folder("Live plots", order=5):
            self.plot_x = _plot(gui, "pad x over the last 5 time units", ("x1", "x2"))
            self.plot_vr = _plot(gui, "relative velocity v_r", ("v_r1", "v_r2"))
            self.plot_mu = _plot(gui, "friction coefficient mu", ("mu1", "mu2"))

    def update_numbers(
        self,
        t: float,
        v: float,
        regime: str,
        stick: float,
        dominant: float,
        rate_text: str,
        verdict: str,
        message: str,
    ) -> None:
        self.t.value = f"{t:.4f}"
        self.v.value = f"{v:.4f}"
        self.regime.value = regime
        self.stats.value = f"{100 * stick:.1f} % stuck, {dominant:.3f} Hz"
        self.rate.value = rate_text
        self.verdict.content = f"**stability** {verdict}"
        self.message.content = message

    def update_plots(self, history: np.ndarray) -> None:
        if len(history) < 2:
            return
        step = max(1, len(history) // PLOT_POINTS)
        h = history[::step]
        t = h[:, CH["t"]]
        self.plot_x.data = (t, h[:, CH["x_u"]], h[:, CH["x_l"]])
        self.plot_vr.data = (t, h[:, CH["vr_u"]], h[:, CH["vr_l"]])
        self.plot_mu.data = (t, h[:, CH["mu_u"]], h[:, CH["mu_l"]])


def _plot(gui: viser.GuiApi, title: str, labels: tuple[str, str]) -> viser.GuiUplotHandle:
    """A uplot of two series (upper pad blue, lower orange) against t."""
    series = (
        uplot.Series(label="t"),
        uplot.Series(label=labels[0], stroke="#1f77b4"),
        uplot.Series(label=labels[1], stroke="#ff7f0e"),
    )
    return gui.add_uplot(
        (np.zeros(2), np.zeros(2), np.zeros(2)),
        series,
        title=title,
        aspect=2.0,
        scales={"x": uplot.Scale(time=False)},
    )
