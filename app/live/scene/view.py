"""The viser scene: one adapter that owns every 3D scene handle.

`SceneView` builds the brake once from stickslip.app.brake (a vented disc of rigid
sectors coloured by its deflection W, the hat with its wheel studs, two pads with
backing plates coloured stick or slip, the caliper bracket) plus the overlays of
stickslip.app.live.scene.overlays (force arrows, the pads' trails) and a legend, poses them with
stickslip.app.geometry's kinematics, and `update`s them from a snapshot inside one
atomic block. The readouts and plots live in app/live/panels/layout.py, the server's start-up
in app/live/server.py; the controls live in app/live/controls.py and only post commands.
`render_loop` paces updates at about 30 per second.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable

import numpy as np
import viser

from stickslip.app import brake as brk
from stickslip.app import geometry as geo
from stickslip.app.live.scene import overlays as ov
from stickslip.model.description.params import Params
from stickslip.model.description.units import Units
from stickslip.model.systems.layout import CH

FRAME_HZ = 30.0
PLOT_HZ = 5.0
#: The GUI layout the scene is framed for: docked side panels (app/live/panels/layout.py `configure_layout`:
#: controls right, plots left) never cover the canvas, so zooming cannot push the pads behind them.
#: viser 1.1.1 deprecates configure_theme(control_layout=...) for main_panel.dock_right().
CONTROL_LAYOUT = "fixed"
CONTROL_WIDTH = "medium"
#: The background: a vertical gradient (top, bottom) behind a ground grid.
BACKGROUND_RGB = ((46, 52, 64), (118, 126, 140))
#: The disc's colour scale follows the run's own recent peak |W| (`brake.SCALE_SHARE` of it), which
#: decays by this factor per frame (an e-fold in ~3 s at 30 Hz): at v = 1 the mode's |W| peaks at
#: ~4e-5 h, under the recording's fixed floor (`brake.W_SCALE_FLOOR`, 5e-5 h), which left the page's
#: disc pale. The page's floor is only round-off's: below `W_SCALE_ROUNDOFF` h W is drawn neutral.
PEAK_DECAY = 0.99
PEAK_WINDOW_S = 1.0 / ((1.0 - PEAK_DECAY) * FRAME_HZ)
W_SCALE_ROUNDOFF = 1e-9
#: The drawn lift of the disc never exceeds this fraction of its radius: a larger W (the FD disc's
#: flutter, a diverging run) lowers the effective exaggeration instead of tearing the sectors apart.
MAX_LIFT_SHARE = 0.1
CALIPER_OPACITY = 0.45
BACKING_SHADE = 0.7
PADS = ("upper", "lower")
_PAD_ORIGIN = (np.zeros((2, 3)), np.zeros(2))  # pivots and tilts that make force_arrows pad-local
_SUFFIX = ("u", "l")


def _quat_z(angle: float) -> tuple[float, float, float, float]:
    return (math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2))


def _quat_x(angle: float) -> tuple[float, float, float, float]:
    return (math.cos(angle / 2), math.sin(angle / 2), 0.0, 0.0)


def _shade(rgb: tuple[int, int, int], k: float = BACKING_SHADE) -> tuple[int, int, int]:
    """The backing plate's darker shade of its pad's stick/slip colour."""
    return (int(rgb[0] * k), int(rgb[1] * k), int(rgb[2] * k))


def _look_down(elevation: float, azimuth: float) -> tuple[float, float, float, float]:
    """wxyz of a directional light shining from (elevation, azimuth) (rad) towards the origin."""
    # three.js directional lights shine along their node's -z: rotate -z onto -d
    d = np.array(
        [
            math.cos(elevation) * math.cos(azimuth),
            math.cos(elevation) * math.sin(azimuth),
            math.sin(elevation),
        ]
    )
    axis = np.cross((0.0, 0.0, 1.0), d)
    s = float(np.linalg.norm(axis))
    ang = math.atan2(s, float(d[2]))
    axis = axis / s if s > 0 else np.array([1.0, 0.0, 0.0])
    sn = math.sin(ang / 2)
    return (math.cos(ang / 2), float(axis[0]) * sn, float(axis[1]) * sn, float(axis[2]) * sn)


def linear_rgb(rgb: np.ndarray) -> np.ndarray:
    """sRGB colours (uint8) as the linear values viser 1.1.1's batched meshes take: their instance
    colours are drawn as if linear, so the BuRd blue (33, 102, 172) showed as a pale (150, 200, 220)
    and the disc read as uncoloured (checked beside plain meshes of the same colours in Chromium)."""
    x = np.asarray(rgb, dtype=np.float64) / 255.0
    lin = np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)
    return np.rint(255.0 * lin).astype(np.uint8)


def _hex(rgb: tuple[int, int, int] | np.ndarray) -> str:
    return "#" + "".join(f"{int(c):02x}" for c in rgb)


def _gradient(top: tuple[int, int, int], bottom: tuple[int, int, int], n: int = 256) -> np.ndarray:
    u = np.linspace(0.0, 1.0, n)[:, None, None]
    img = (1 - u) * np.asarray(top, dtype=float) + u * np.asarray(bottom, dtype=float)
    return np.repeat(img, 4, axis=1).astype(np.uint8)


class SceneView:
    """The disc turning and bending, and both pads with their forces, for one parameter set.

    ``disc_exaggeration`` scales W, ``pad_exaggeration`` the pads' own normal motion and
    tilt (x is drawn at true scale); ``exaggeration`` (the older single factor) sets both,
    keeping the defaults' ratio.
    """

    def __init__(self, server: viser.ViserServer, params: Params) -> None:
        self.server = server
        self.disc_exaggeration = geo.DISC_EXAGGERATION
        self.pad_exaggeration = geo.PAD_EXAGGERATION
        self._legend_key: tuple[float, str, float] | None = None
        self.legend = server.gui.add_html("", order=0.5)
        scene = server.scene
        scene.set_up_direction("+z")
        scene.set_background_image(_gradient(*BACKGROUND_RGB), format="png")
        scene.configure_default_lights(enabled=False, cast_shadow=False)
        scene.configure_environment_map("studio", environment_intensity=0.15)
        scene.add_light_ambient("/lights/ambient", intensity=0.4)
        scene.add_light_directional(
            "/lights/key", intensity=1.6, wxyz=_look_down(0.9, -0.5), position=(0, 0, 1)
        )
        self.rebuild(params)
        eye, target = geo.camera(self.brake.scene)
        server.initial_camera.position = eye
        server.initial_camera.look_at = target
        server.initial_camera.up = (0.0, 0.0, 1.0)
        server.initial_camera.fov = math.radians(45.0)

    @property
    def exaggeration(self) -> float:
        return self.disc_exaggeration

    @exaggeration.setter
    def exaggeration(self, value: float) -> None:
        """One factor for both: the disc's, and the pads' at the defaults' ratio (as `pad_vertices`)."""
        self.disc_exaggeration = float(value)
        self.pad_exaggeration = float(value) * geo.PAD_EXAGGERATION / geo.DISC_EXAGGERATION

    def rebuild(self, params: Params) -> None:
        """(Re)build every mesh for ``params``; handles with the same names replace the old ones."""
        self.params = params
        self.brake = b = brk.build_brake(params)
        self.geom = b.scene
        scene = self.server.scene
        n = len(b.sector_theta)
        r_out = b.outer_radius
        scene.add_grid(
            "/ground",
            width=6 * r_out,
            height=6 * r_out,
            plane="xy",
            position=(0.0, 0.0, -0.6 * r_out),
            cell_size=0.05,
            section_size=0.25,
            cell_color=(150, 158, 170),
            section_color=(190, 198, 210),
            shadow_opacity=0.0,
        )
        self.disc_frame = scene.add_frame("/disc", show_axes=False)
        self.sectors = scene.add_batched_meshes_simple(
            "/disc/sectors",
            b.sector.vertices,
            b.sector.faces,
            batched_wxyzs=geo.quat_zx(b.sector_theta, np.zeros(n)),
            batched_positions=np.zeros((n, 3)),
            batched_colors=linear_rgb(np.tile(np.asarray(ov.DIVERGING[4], dtype=np.uint8), (n, 1))),
            lod="off",
            flat_shading=True,
        )
        scene.add_mesh_simple("/disc/hat", b.hat.vertices, b.hat.faces, color=brk.HAT_RGB)
        scene.add_mesh_simple("/disc/studs", b.studs.vertices, b.studs.faces, color=brk.STUD_RGB)
        scene.add_mesh_simple(
            "/caliper", b.caliper.vertices, b.caliper.faces, color=brk.CALIPER_RGB, opacity=CALIPER_OPACITY
        )
        self.pad_frames, self.linings, self.backings = [], [], []
        for i, name in enumerate(PADS):
            pivot, _ = geo.pad_pose(b.scene, i, 0.0, b.scene.y_static[i], 0.0, 0.0, 1.0)
            self.pad_frames.append(scene.add_frame(f"/pads/{name}", show_axes=False, position=pivot[0]))
            self.linings.append(
                scene.add_mesh_simple(
                    f"/pads/{name}/lining", b.lining[i].vertices, b.lining[i].faces, color=geo.SLIP_RGB
                )
            )
            self.backings.append(
                scene.add_mesh_simple(
                    f"/pads/{name}/backing",
                    b.backing[i].vertices,
                    b.backing[i].faces,
                    color=_shade(geo.SLIP_RGB),
                )
            )
        self._stuck = [False, False]
        # the force arrows are children of their pad's frame (pad coordinates), so that they move with it
        pts, colours = ov.force_arrows(b, *_PAD_ORIGIN, np.zeros(2), np.zeros(2), np.ones(2))
        self.arrows = [
            scene.add_arrows(
                f"/pads/{name}/forces",
                pts[2 * i : 2 * i + 2],
                colours[2 * i : 2 * i + 2],
                shaft_radius=0.0022,
                head_radius=0.0055,
                head_length=0.012,
            )
            for i, name in enumerate(PADS)
        ]
        self.trails = scene.add_line_segments(
            "/trails",
            np.zeros((1, 2, 3)),
            np.zeros((1, 2, 3), dtype=np.uint8),
            thickness=3.0,
            thickness_units="screen",
        )
        self.label = scene.add_label(
            "/label", "", position=(0.0, 0.0, 0.55 * b.inner_radius), anchor="bottom-center"
        )
        self._trail = np.zeros((0, 5))  # (t, x_u, x_l, stick_u, stick_l) kept when no history is given
        self._peak = 0.0
        self.disc_ex_now = self.disc_exaggeration

    def update(
        self,
        row: np.ndarray,
        w_field: np.ndarray | None,
        x_nodes: np.ndarray | None,
        label: str,
        *,
        history: np.ndarray | None = None,
    ) -> None:
        """Move everything to the state in ``row`` (a trace row), in one atomic block.

        ``history`` (rows, oldest first) feeds the pads' trails; without it the view keeps
        the rows it was given.
        """
        b, g = self.brake, self.geom
        if w_field is not None and x_nodes is not None:

            def w_at(theta: np.ndarray) -> np.ndarray:
                return geo.field_deflection(theta, x_nodes, w_field, g.length)
        else:

            def w_at(theta: np.ndarray) -> np.ndarray:
                return geo.mode_deflection(theta, row[CH["M"]])

        w = w_at(b.sector_theta)
        self._peak = max(float(np.abs(w).max()), self._peak * PEAK_DECAY)
        w_scale = ov.nice_scale(brk.SCALE_SHARE * self._peak, floor=W_SCALE_ROUNDOFF)
        self.disc_ex_now = self.effective_disc_exaggeration()
        pos, wxyz = brk.sector_poses(b, w, self.disc_ex_now)
        colours = linear_rgb(ov.diverging_rgb(w, w_scale))
        angle = float(geo.disc_angle(row[CH["sigma"]], g.length))
        pivots, tilts = self._pad_poses(row, w_at, angle)
        arrows, _ = ov.force_arrows(  # in each pad's own frame
            b,
            *_PAD_ORIGIN,
            row[[CH[f"P_{s}"] for s in _SUFFIX]],
            row[[CH[f"F_{s}"] for s in _SUFFIX]],
            row[[CH[f"s_{s}"] for s in _SUFFIX]],
        )
        seg, seg_rgb = self._trail_segments(row, history)
        stuck = [bool(row[CH[f"stick_{s}"]] > 0.5) for s in _SUFFIX]
        with self.server.atomic():
            self.disc_frame.wxyz = _quat_z(angle)
            self.sectors.batched_positions = pos.astype(np.float32)
            self.sectors.batched_wxyzs = wxyz.astype(np.float32)
            self.sectors.batched_colors = colours
            for i in range(2):
                self.pad_frames[i].position = pivots[i]
                self.pad_frames[i].wxyz = _quat_x(float(tilts[i]))
                if stuck[i] != self._stuck[i]:
                    rgb = geo.STICK_RGB if stuck[i] else geo.SLIP_RGB
                    self.linings[i].color = rgb
                    self.backings[i].color = _shade(rgb)
                    self._stuck[i] = stuck[i]
            for i in range(2):
                self.arrows[i].points = arrows[2 * i : 2 * i + 2].astype(np.float32)
            if len(seg):
                self.trails.points = seg.astype(np.float32)
                self.trails.colors = seg_rgb
            self.label.text = label
            self._update_legend(w_scale)

    def effective_disc_exaggeration(self) -> float:
        """The disc exaggeration drawn now: the chosen one, lowered so that the lift stays within
        ``MAX_LIFT_SHARE`` of the radius (the legend says which is in force)."""
        cap_lift = MAX_LIFT_SHARE * self.geom.disc.radius
        lift = self._peak * self.geom.h * self.disc_exaggeration
        return self.disc_exaggeration if lift <= cap_lift else cap_lift / (self._peak * self.geom.h)

    def _pad_poses(
        self, row: np.ndarray, w_at: Callable[[np.ndarray], np.ndarray], angle: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Both pads' friction-face pivots (2, 3) and tilts (2,), riding on the drawn disc face."""
        g = self.geom
        pivots, tilts = np.empty((2, 3)), np.empty(2)
        d = 1e-3  # rad, for the drawn face's slope
        for i, s in enumerate(_SUFFIX):
            x = row[CH[f"x_{s}"]]
            theta = math.atan2(geo.SURFACE_Y * x * g.length, g.disc.radius) - angle  # material angle there
            w3 = w_at(np.array([theta - d, theta, theta + d]))
            p, t = geo.pad_pose(
                g,
                i,
                x,
                row[CH[f"y_{s}"]],
                row[CH[f"phi_{s}"]],
                row[CH["w"]],
                self.disc_ex_now,
                self.pad_exaggeration,
                w_drawn=w3[1],
                slope_drawn=(w3[2] - w3[0]) / (2 * d * g.disc.radius),
            )
            pivots[i], tilts[i] = p[0], t[0]
        return pivots, tilts

    def _trail_segments(self, row: np.ndarray, history: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Both pads' trail segments (m, 2, 3) and colours, from ``history`` or the rows seen so far."""
        t_now = float(row[CH["t"]])
        cols = [CH["t"], CH["x_u"], CH["x_l"], CH["stick_u"], CH["stick_l"]]
        if history is not None and len(history):
            tr = history[history[:, CH["t"]] >= t_now - ov.TRAIL_TIME][:, cols]
        else:
            keep = self._trail[(self._trail[:, 0] >= t_now - ov.TRAIL_TIME) & (self._trail[:, 0] < t_now)]
            self._trail = tr = np.concatenate([keep, row[cols][None, :]])
        step = max(1, len(tr) // 300)
        tr = np.concatenate([tr[:-1:step], tr[-1:]])
        seg, rgb = ov.trail_segments(self.brake, tr[:, 0], tr[:, 1:3].T, tr[:, 3:5].T, t_now)
        return seg.reshape(-1, 2, 3), rgb.reshape(-1, 2, 3)

    def _update_legend(self, w_scale: float) -> None:
        key = (w_scale, f"{self.disc_ex_now:.2g}", self.pad_exaggeration)
        if key == self._legend_key:
            return
        self._legend_key = key
        ms = 1e3 * Units.of(self.params).second_per_unit
        self.legend.content = legend_html(w_scale, self.geom.h, self.disc_ex_now, self.pad_exaggeration, ms)


def _ex_text(ex: float) -> str:
    """An exaggeration as people write it: 3000, 200, 3.3."""
    return f"{ex:.0f}" if ex >= 10 else f"{ex:.2g}"


def legend_html(w_scale: float, h: float, disc_ex: float, pad_ex: float, ms_per_unit: float) -> str:
    """The scene's key: the W colour bar with its scale, stick/slip swatches, arrows, trail, exaggerations."""
    bar = ", ".join(_hex(c) for c in ov.DIVERGING)
    um = w_scale * h * 1e6

    def swatch(rgb: tuple[int, int, int], text: str, width: str = "1.4em", height: str = "0.9em") -> str:
        box = (
            f"display:inline-block;width:{width};height:{height};background:{_hex(rgb)};vertical-align:middle"
        )
        return f'<span style="{box};border-radius:2px"></span>&nbsp;{text}'

    return (
        '<div style="font-size:0.8em;line-height:1.5;padding:2px 0">'
        f"<b>disc deflection W</b> (colour; lift ×{_ex_text(disc_ex)})"
        f'<div style="height:0.9em;border-radius:2px;background:linear-gradient(to right, {bar})"></div>'
        '<div style="display:flex;justify-content:space-between">'
        f"<span>−{w_scale:.0e} h</span><span>0</span><span>+{w_scale:.0e} h</span></div>"
        '<div style="text-align:center;opacity:0.8">'
        f"±{w_scale:.0e} h = ±{um:.3g} µm (blue down, red up; the scale follows "
        f"{100 * brk.SCALE_SHARE:.0f} % of the largest |W| of the last ~{PEAK_WINDOW_S:.0f} s)</div>"
        f"<b>pads</b> {swatch(geo.STICK_RGB, 'stick')} &nbsp; {swatch(geo.SLIP_RGB, 'slip')}"
        f" &nbsp;(normal motion, tilt ×{_ex_text(pad_ex)}; x true scale)<br>"
        f"<b>forces on the pads</b> {swatch(ov.NORMAL_RGB, 'normal P', height='0.3em')}"
        f" ({100 * ov.NORMAL_LENGTH:.0f} cm = preload) &nbsp; "
        f"{swatch(ov.FRICTION_RGB, 'friction F', height='0.3em')}"
        f" ({100 * ov.FRICTION_LENGTH:.0f} cm = f_s × preload)<br>"
        f"<b>trail</b>: each pad's x over the last {ov.TRAIL_TIME:g} time units "
        f"({ov.TRAIL_TIME * ms_per_unit:.3g} ms), older further out"
        "</div>"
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
