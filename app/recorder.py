"""The Rerun logger: an observer that writes a run into a `.rrd` recording.

It never runs per RK4 step: the core hands it decimated chunks, and it sends
each quantity as one column per chunk (`send_columns`). Entity paths are
documented in docs/recordings.md; `ENTITIES` below is the single list of them.
Static data (mesh topology, colours, the blueprint, the parameters as
recording properties) is sent once; per frame only vertex positions and the
pads' stick/slip colour change.
"""

from __future__ import annotations

import math
import queue
import threading
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from app import geometry as geo
from app.version import code_version
from model.analysis import spectrum
from model.integrate import CH
from model.simulate import Chunk, Result, Simulator
from model.stability import pad_frequencies_hz

TIMELINE = "t"
APP_ID = "stickslip"
PADS = (("upper", "u"), ("lower", "l"))


def _entities() -> tuple[tuple[str, str, str], ...]:
    per_pad = (
        ("pads/{}/x", "x_{}", "horizontal displacement x = X/L"),
        ("pads/{}/y", "y_{}", "vertical displacement y = Y/h"),
        ("pads/{}/phi", "phi_{}", "rotation angle phi (rad)"),
        ("pads/{}/xd", "xd_{}", "dx/dt"),
        ("pads/{}/yd", "yd_{}", "dy/dt"),
        ("pads/{}/phid", "phid_{}", "dphi/dt"),
        ("pads/{}/stick", "stick_{}", "1 while the contact sticks, 0 while it slips"),
        ("contact/{}/pressure", "P_{}", "contact pressure P-bar = K_en alpha"),
        ("contact/{}/friction", "F_{}", "friction force F-bar = mu |P-bar|"),
        ("friction/{}/mu", "mu_{}", "Stribeck coefficient mu(v_r), Eq. (6)"),
        ("friction/{}/vr", "vr_{}", "relative velocity v_r = v - dx/dt"),
        ("friction/{}/sign", "s_{}", "sign variable S of the friction law"),
    )
    disc = (
        ("disc/M", "M", "modal amplitude M (reduced) or projection of W on Eq. (8) (fd)"),
        ("disc/Md", "Md", "dM/dt"),
        ("disc/w", "w", "disc deflection W under the pads"),
        ("disc/v", "v", "disc speed v(t)"),
        ("disc/sigma", "sigma", "contact position sigma = int v dt"),
    )
    pads = [(e.format(pad), c.format(s), m) for pad, s in PADS for e, c, m in per_pad]
    return (*pads, *disc)


#: (entity path, trace channel, meaning) for every scalar that is logged.
ENTITIES = _entities()
SPECTRA = tuple((f"spectra/{pad}/{q}", f"{q}_{s}") for pad, s in PADS for q in ("x", "y"))
PHASE = "phase/upper"
DISC_FIELD = "disc/W"  # FD model only: W(x) at the nodes, one strip of (x, W) per frame
SCENE_DISC, SCENE_PADS = "scene/disc", tuple(f"scene/pads/{pad}" for pad, _ in PADS)

#: Defaults: scalars every 50 RK4 steps (set on the Simulator), 10 mesh frames per
#: unit of simulated time, a spectrum (over the last 10 time units) every 10.
FRAME_RATE = 10.0
SPECTRUM_INTERVAL = 10.0
SPECTRUM_WINDOW = 10.0
SPECTRUM_MAX_HZ = 10.0  # the pads' frequencies are 1.3-3.1 Hz


def blueprint(scene: geo.Scene) -> rrb.Blueprint:
    """The layout a person sees on opening the file."""
    eye, target = geo.camera(scene)
    trail = rrb.VisibleTimeRange(
        TIMELINE,
        start=rrb.TimeRangeBoundary.cursor_relative(seconds=-1.0),
        end=rrb.TimeRangeBoundary.cursor_relative(),
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(
                    origin="/scene",
                    name="disc and pads (deflections exaggerated)",
                    eye_controls=rrb.EyeControls3D(position=eye, look_target=target, eye_up=(0, 0, 1)),
                ),
                rrb.Horizontal(
                    rrb.BarChartView(origin="/spectra/upper/x", name="spectrum of x1 (Hz)"),
                    rrb.Spatial2DView(
                        origin="/phase", name="phase portrait: x1 vs (dx1/dt) / omega_x", time_ranges=trail
                    ),
                ),
                row_shares=[3, 2],
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(name="pad x", contents=_both("/pads/{}/x")),
                rrb.TimeSeriesView(
                    name="relative velocity v_r and disc speed v",
                    contents=[*_both("/friction/{}/vr"), "/disc/v"],
                ),
                rrb.TimeSeriesView(name="friction force and contact pressure", contents=["/contact/**"]),
                rrb.TimeSeriesView(name="stick (1) / slip (0)", contents=_both("/pads/{}/stick")),
                rrb.TimeSeriesView(name="disc mode M", contents=["/disc/M"]),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def _both(pattern: str) -> list[str]:
    return [pattern.format(pad) for pad, _ in PADS]


def _time(t: np.ndarray) -> list[rr.TimeColumn]:
    return [rr.TimeColumn(TIMELINE, duration=np.asarray(t, dtype=np.float64))]


class RerunLogger:
    """Observer writing the run to ``path``: scalars, spectra, phase portrait, meshes.

    With ``threaded`` (the default) the Rerun calls run on a worker thread fed by
    a bounded queue, so the simulation (whose kernel releases the GIL) goes on
    while the previous chunk is being encoded; `end` drains the queue.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        frame_rate: float = FRAME_RATE,
        spectrum_interval: float = SPECTRUM_INTERVAL,
        spectrum_window: float = SPECTRUM_WINDOW,
        exaggeration: float = geo.EXAGGERATION,
        properties: Mapping[str, object] | None = None,
        recording_id: str | None = None,
        threaded: bool = True,
    ) -> None:
        if frame_rate <= 0:
            raise ValueError("frame_rate must be > 0")
        self.path = Path(path)
        self.frame_rate = frame_rate
        self.spectrum_interval = spectrum_interval
        self.spectrum_window = spectrum_window
        self.exaggeration = exaggeration
        self.extra = dict(properties or {})
        self.recording_id = recording_id
        self.rec: rr.RecordingStream | None = None
        self._last_frame = -1
        self._next_spectrum = spectrum_interval
        self._window: np.ndarray | None = None
        self.frames = 0
        self.threaded = threaded
        self._queue: queue.Queue[Chunk | None] = queue.Queue(maxsize=8)
        self._worker: threading.Thread | None = None
        self._error: BaseException | None = None

    # --- observer protocol ---------------------------------------------------
    def start(self, sim: Simulator) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.rec = rec = rr.RecordingStream(APP_ID, recording_id=self.recording_id)
        p = sim.params
        self.scene = geo.build_scene(p)
        rec.save(self.path, default_blueprint=blueprint(self.scene))
        # the phase portrait is drawn as (x1, x1'/omega_x): a cycle looks round, not a line
        self.omega_x = 2.0 * math.pi * pad_frequencies_hz(p)["x"]
        rec.send_property("params", rr.AnyValues(**p.as_dict()))
        rec.send_property(
            "run",
            rr.AnyValues(
                code_version=code_version(),
                model=p.model,
                friction=p.friction,
                disc=p.disc,
                sample_every=sim.sample_every,
                sample_dt=sim.sample_every * p.dt,
                frame_rate=self.frame_rate,
                exaggeration=self.exaggeration,
                phase_scale=self.omega_x,
                **{k: str(v) for k, v in self.extra.items()},
            ),
        )
        self.x_nodes = getattr(sim, "x_nodes", None)
        for path, _, _ in ENTITIES:
            rec.log(path, rr.SeriesLines(names=path.split("/", 1)[1]), static=True)
        disc = self.scene.disc
        rec.log(
            SCENE_DISC,
            rr.Mesh3D(
                vertex_positions=disc.vertices,
                triangle_indices=disc.faces,
                albedo_factor=[*geo.DISC_RGB, 255],
            ),
            static=True,
        )
        for path in SCENE_PADS:
            rec.log(
                path,
                rr.Mesh3D(vertex_positions=self.scene.pad.vertices, triangle_indices=self.scene.pad.faces),
                static=True,
            )
        rec.log(PHASE, rr.Points2D.from_fields(radii=0.0015, colors=[[40, 120, 220]]), static=True)
        self._write(Chunk(sim.row()[None, :], p))
        if self.threaded:
            self._worker = threading.Thread(target=self._drain, name="rerun-logger", daemon=True)
            self._worker.start()

    def chunk(self, chunk: Chunk) -> None:
        if self._worker is None:
            self._write(chunk)
        elif self._error is None:
            self._queue.put(chunk)

    def _drain(self) -> None:
        while (chunk := self._queue.get()) is not None:
            try:
                if self._error is None:
                    self._write(chunk)
            except BaseException as exc:  # re-raised in end()
                self._error = exc

    def _write(self, chunk: Chunk) -> None:
        rows = chunk.rows
        if self.rec is None or len(rows) == 0:
            return
        rec = self.rec
        time = _time(rows[:, CH["t"]])
        for path, channel, _ in ENTITIES:
            rec.send_columns(path, indexes=time, columns=rr.Scalars.columns(scalars=rows[:, CH[channel]]))
        rec.send_columns(
            PHASE,
            indexes=time,
            columns=rr.Points2D.columns(
                positions=np.column_stack([rows[:, CH["x_u"]], rows[:, CH["xd_u"]] / self.omega_x])
            ),
        )
        self._frames(chunk)
        self._spectra(rows)

    def end(self, result: Result) -> None:
        if self.rec is None:
            return
        if self._worker is not None:
            self._queue.put(None)
            self._worker.join()
            self._worker = None
        self.rec.send_property(
            "result",
            rr.AnyValues(
                status=result.status,
                message=result.message,
                t_end=result.t_end,
                steps=result.steps,
                wall_s=result.wall_s,
                complete=True,
            ),
        )
        self.rec.flush()
        self.rec.disconnect()
        self.rec = None
        if self._error is not None:
            raise RuntimeError(f"writing {self.path} failed: {self._error}") from self._error

    # --- parts ---------------------------------------------------------------
    def _frames(self, chunk: Chunk) -> None:
        rows = chunk.rows
        t = rows[:, CH["t"]]
        k = np.floor(t * self.frame_rate + 1e-9).astype(np.int64)
        new = np.nonzero(k > np.maximum.accumulate(np.concatenate([[self._last_frame], k[:-1]])))[0]
        if len(new) == 0:
            return
        self._last_frame = int(k[new[-1]])
        sel = rows[new]
        tf = sel[:, CH["t"]]
        field = getattr(chunk, "w_field", None)
        theta = self.scene.disc.theta
        if field is not None and self.x_nodes is not None:
            w_theta = geo.field_deflection(theta, self.x_nodes, field[new], self.scene.length)
            strips = [np.column_stack([self.x_nodes, w]) for w in field[new]]
            self.rec.send_columns(
                DISC_FIELD, indexes=_time(tf), columns=rr.LineStrips2D.columns(strips=strips)
            )
        else:
            w_theta = geo.mode_deflection(theta, sel[:, CH["M"]])
        disc = geo.disc_vertices(
            self.scene, w_theta, geo.disc_angle(sel[:, CH["sigma"]], self.scene.length), self.exaggeration
        )
        n_f = len(sel)
        self.rec.send_columns(
            SCENE_DISC,
            indexes=_time(tf),
            columns=rr.Mesh3D.columns(vertex_positions=disc.reshape(-1, 3)).partition([disc.shape[1]] * n_f),
        )
        for i, ((_, s), path) in enumerate(zip(PADS, SCENE_PADS, strict=True)):
            verts = geo.pad_vertices(
                self.scene,
                i,
                sel[:, CH[f"x_{s}"]],
                sel[:, CH[f"y_{s}"]],
                sel[:, CH[f"phi_{s}"]],
                sel[:, CH["w"]],
                self.exaggeration,
            )
            stuck = sel[:, CH[f"stick_{s}"]] > 0.5
            colors = np.where(stuck[:, None], [*geo.STICK_RGB, 255], [*geo.SLIP_RGB, 255]).astype(np.uint8)
            self.rec.send_columns(
                path,
                indexes=_time(tf),
                columns=[
                    *rr.Mesh3D.columns(vertex_positions=verts.reshape(-1, 3)).partition(
                        [verts.shape[1]] * n_f
                    ),
                    *rr.Mesh3D.columns(albedo_factor=colors),
                ],
            )
        self.frames += n_f

    def _spectra(self, rows: np.ndarray) -> None:
        """A spectrum of each pad's x and y every interval, over the last window."""
        cols = [CH["t"]] + [CH[c] for _, c in SPECTRA]
        win = rows[:, cols]
        buf = win if self._window is None else np.concatenate([self._window, win])
        t_now = float(win[-1, 0])
        while t_now >= self._next_spectrum - 1e-12:
            t_s = self._next_spectrum
            w = buf[(buf[:, 0] > t_s - self.spectrum_window - 1e-12) & (buf[:, 0] <= t_s + 1e-12)]
            if len(w) >= 16:
                self.rec.set_time(TIMELINE, duration=t_s)
                for j, (path, _) in enumerate(SPECTRA):
                    f, amp = spectrum(w[:, 0], w[:, 1 + j])
                    keep = f <= SPECTRUM_MAX_HZ
                    self.rec.log(
                        path,
                        rr.BarChart(amp[keep], abscissa=f[keep], widths=np.full(keep.sum(), f[1] - f[0])),
                    )
            self._next_spectrum += self.spectrum_interval
        self._window = buf[buf[:, 0] > t_now - self.spectrum_window - 1e-12]
