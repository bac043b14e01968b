"""The viser scene: one adapter that owns every 3D scene handle.

`SceneView` builds the disc and pads once from app.geometry and
`update`s them from a snapshot inside one atomic block. The readouts and plots
live in app/panel.py, the server's start-up in app/server.py; controls live in
app/live_cli.py and only post commands. `render_loop` paces updates at about
30 per second.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable

import numpy as np
import viser

from app import geometry as geo
from model.integrate import CH
from model.params import Params

FRAME_HZ = 30.0
PLOT_HZ = 5.0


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
