"""The viser scene: one adapter that owns every scene and readout handle.

`serve` starts a viser server on loopback (a busy port is an error, never a
silent move). `SceneView` builds the disc and pads once from app.geometry and
`update`s them from a snapshot inside one atomic block; `Readouts` shows the
numbers and the live plots. Controls live in app/live_cli.py and only post
commands. `render_loop` paces updates at about 30 per second.
"""

from __future__ import annotations

import math
import socket
import threading
import time
from collections.abc import Callable

import numpy as np
import viser
from viser import uplot

from app import geometry as geo
from model.integrate import CH
from model.params import Params

FRAME_HZ = 30.0
PLOT_HZ = 5.0
PLOT_POINTS = 400


class PortBusy(RuntimeError):
    pass


def serve(host: str, port: int) -> viser.ViserServer:
    """A viser server on host:port; refuses a busy port with a message saying how to choose another."""
    if port != 0:
        with socket.socket() as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                s.bind((host, port))
            except OSError:
                raise PortBusy(
                    f"port {port} on {host} is busy: choose another with --port N "
                    "(or --port 0 for any free port)"
                ) from None
    server = viser.ViserServer(host=host, port=port, verbose=False)
    if port != 0 and server.get_port() != port:  # viser moved to another port: refuse it
        server.stop()
        raise PortBusy(
            f"port {port} on {host} is busy: choose another with --port N (or --port 0 for any free port)"
        )
    return server


def _quat_z(angle: float) -> tuple[float, float, float, float]:
    return (math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2))


class SceneView:
    """The disc turning and bending, and both pads, for one parameter set."""

    def __init__(self, server: viser.ViserServer, params: Params) -> None:
        self.server = server
        self.exaggeration = geo.EXAGGERATION
        self.rebuild(params)
        eye, target = geo.camera(self.geom)
        server.initial_camera.position = eye
        server.initial_camera.look_at = target
        server.initial_camera.up = (0.0, 0.0, 1.0)

    def rebuild(self, params: Params) -> None:
        self.params = params
        self.geom = geo.build_scene(params)
        disc = self.geom.disc
        self.disc_frame = self.server.scene.add_frame("/disc", show_axes=False)
        self.disc = self.server.scene.add_mesh_simple(
            "/disc/ring", disc.vertices, disc.faces.astype(np.uint32), color=geo.DISC_RGB, flat_shading=False
        )
        self.pads = [
            self.server.scene.add_mesh_simple(
                f"/pads/{name}",
                geo.pad_vertices(self.geom, i, 0.0, self.geom.y_static[i], 0.0, 0.0, 1.0),
                self.geom.pad.faces.astype(np.uint32),
                color=geo.SLIP_RGB,
            )
            for i, name in enumerate(("upper", "lower"))
        ]
        self.label = self.server.scene.add_label("/label", "", position=(0.0, 0.0, 0.09))

    def update(
        self, row: np.ndarray, w_field: np.ndarray | None, x_nodes: np.ndarray | None, label: str
    ) -> None:
        """Move everything to the state in ``row`` (a trace row), in one atomic block."""
        g, ex = self.geom, self.exaggeration
        theta = g.disc.theta
        if w_field is not None and x_nodes is not None:
            w = geo.field_deflection(theta, x_nodes, w_field, g.length)
        else:
            w = geo.mode_deflection(theta, row[CH["M"]])
        verts = geo.disc_vertices(g, w, 0.0, ex)
        angle = float(geo.disc_angle(row[CH["sigma"]], g.length))
        with self.server.atomic():
            self.disc_frame.wxyz = _quat_z(angle)
            self.disc.vertices = verts
            for i, (pad, s) in enumerate(zip(self.pads, ("u", "l"), strict=True)):
                pad.vertices = geo.pad_vertices(
                    g, i, row[CH[f"x_{s}"]], row[CH[f"y_{s}"]], row[CH[f"phi_{s}"]], row[CH["w"]], ex
                )
                pad.color = geo.STICK_RGB if row[CH[f"stick_{s}"]] > 0.5 else geo.SLIP_RGB
            self.label.text = label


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


def render_loop(
    server: viser.ViserServer, frame: Callable[[bool], None], stop: threading.Event, hz: float = FRAME_HZ
) -> dict[str, float]:
    """Call ``frame(plots_due)`` about ``hz`` times a second until ``stop``; returns rates.

    Frames are skipped while no client is connected (nothing piles up).
    """
    period, plot_period = 1.0 / hz, 1.0 / PLOT_HZ
    frames, t0, next_plot = 0, time.perf_counter(), 0.0
    while not stop.is_set():
        start = time.perf_counter()
        if server.get_clients():
            due = start >= next_plot
            if due:
                next_plot = start + plot_period
            frame(due)
            frames += 1
        time.sleep(max(0.0, period - (time.perf_counter() - start)))
    return {"frames": frames, "wall_s": time.perf_counter() - t0}
