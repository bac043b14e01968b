"""The Rerun logger: an observer that writes a run into a `.rrd` recording.

It never runs per RK4 step: the core hands it decimated chunks, and it sends
each quantity as one column per chunk (`send_columns`). Entity paths are
documented in docs/recordings.md; `ENTITIES` below is the single list of them.
Static data (mesh topology, colours, the blueprint, the parameters as
recording properties) is sent once; per frame only vertex positions and the
pads' stick/slip colour change.

Chunks are coalesced before they are written: `stickslip live` hands the
logger a few rows every ~10 ms, `stickslip run` thousands at a time, and both
files come out the same (one Rerun chunk per entity per `FLUSH_ROWS` rows or
`FLUSH_S` wall seconds, whichever comes first). Rerun keeps a few hundred bytes
per chunk in memory until the footer is written, so the chunk count is what
bounds the process's memory on a long live session.

Write failures (disk full, a file system gone read-only) stop the run with
`RecordingWriteError`, one line naming the file and the reason; the part
already written stays readable (`stickslip check` reports it as cut off).
"""

from __future__ import annotations

import math
import os
import queue
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

# Rerun's file writer logs a write failure as several lines of its own; the logger reports it in
# one line (RecordingWriteError). Read by rerun_bindings when first imported; a user's RUST_LOG wins.
os.environ.setdefault("RUST_LOG", "warn,re_log_encoding::rrd=off,re_sdk::recording_stream=off")

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from stickslip.app import geometry as geo
from stickslip.app.rrd import TIMELINE
from stickslip.app.version import code_version
from stickslip.model.analysis.regime import spectrum
from stickslip.model.analysis.stability import pad_frequencies_hz
from stickslip.model.integration.rk4 import CH
from stickslip.model.integration.simulate import Chunk, Result, Simulator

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
#: Coalescing: write a batch once it holds this many scalar rows (82 time units at the
#: default sample rate) or once its first row has waited this many wall seconds.
FLUSH_ROWS = 4096
#: With less free space than this, each batch waits for Rerun's writer (a full disk is then seen at
#: once); with more, the writer runs on beside the next batch (waiting cost ~0.5x in `run` time).
FLUSH_CHECK_BYTES = 2e9
FLUSH_S = 2.0
#: Free space kept for the end-of-run record and the footer; below it the run stops cleanly.
RESERVE_BYTES = 512 * 1024
#: A write failure with less than this free is reported as a full disk.
FULL_BYTES = 1 << 20
#: How long a flush may wait for the file writer before the recording counts as failed
#: (polled every FLUSH_POLL_S; a full disk fails at the first poll).
FLUSH_TIMEOUT_S = 60.0
FLUSH_POLL_S = 2.0


class RecordingWriteError(RuntimeError):
    """The recording could not be written on (disk full, read-only, ...): one line, path and reason."""


@dataclass
class _Batch:
    """Coalesced rows (and, for the FD model, W at the nodes per row)."""

    rows: np.ndarray
    w_field: np.ndarray | None = None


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


def _free_bytes(path: Path) -> int | None:
    """Bytes free for unprivileged writers on the file system holding ``path`` (None if unknown)."""
    try:
        st = os.statvfs(path.parent if not path.exists() else path)
    except OSError:
        return None
    return st.f_bavail * st.f_frsize


def _time(t: np.ndarray) -> list[rr.TimeColumn]:
    return [rr.TimeColumn(TIMELINE, duration=np.asarray(t, dtype=np.float64))]


class RerunLogger:
    """Observer writing the run to ``path``: scalars, spectra, phase portrait, meshes.

    With ``threaded`` (the default) the Rerun calls run on a worker thread fed by
    a bounded queue, so the simulation (whose kernel releases the GIL) goes on
    while the previous chunk is being encoded; `end` drains the queue.

    ``footer=False`` is for sessions of unbounded length (`stickslip live`): Rerun
    keeps ~3 KB per chunk in memory for the footer's manifest until the file is
    closed (about 100 KB per batch of ~34 chunks, measured), so only a file without
    a footer keeps the process flat. Such a file is read from the start (`rrd.read`,
    the viewer); `rerun rrd verify` wants a footer (`rerun rrd optimize` adds one).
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
        flush_rows: int = FLUSH_ROWS,
        flush_s: float = FLUSH_S,
        footer: bool = True,
    ) -> None:
        if frame_rate <= 0:
            raise ValueError("frame_rate must be > 0")
        if flush_rows < 1 or not flush_s > 0:
            raise ValueError("flush_rows must be >= 1 and flush_s > 0")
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
        self.flush_rows = int(flush_rows)
        self.flush_s = float(flush_s)
        self.footer = footer
        self.batches = 0  # batches written (each is one Rerun chunk per entity)
        self.t_written = 0.0  # time of the last row written
        self._queue: queue.Queue[_Batch | None] = queue.Queue(maxsize=4)
        self._worker: threading.Thread | None = None
        self._error: BaseException | None = None
        self._failed = False  # the file writer itself failed: never wait on it again
        self._lock = threading.Lock()  # guards the pending rows (simulation thread vs worker)
        self._pending: list[Chunk] = []
        self._pending_rows = 0
        self._pending_since = 0.0
        self._bytes_per_row = 0.0
        self._rows_total = 0
        self._size0: int | None = None

    # --- observer protocol ---------------------------------------------------
    def start(self, sim: Simulator) -> None:
        from stickslip.app.paths import check_output_path

        try:
            check_output_path(self.path, None, "recording")
        except Exception as exc:  # CliError: a plain one-line reason
            raise RecordingWriteError(str(exc)) from None
        self.rec = rec = rr.RecordingStream(APP_ID, recording_id=self.recording_id)
        p = sim.params
        self.scene = geo.build_scene(p)
        try:
            rec.save(self.path, default_blueprint=blueprint(self.scene), write_footer=self.footer)
        except RuntimeError:
            raise RecordingWriteError(f"recording {self.path}: {self._reason()}") from None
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
        self._write_batch(_Batch(sim.row()[None, :]))  # t = 0 (the FD field comes with the first chunk)
        if self._error is not None:
            raise self._error
        if self.threaded:
            self._worker = threading.Thread(target=self._drain, name="rerun-logger", daemon=True)
            self._worker.start()

    @property
    def error(self) -> BaseException | None:
        """The write failure that stopped the recording (None while all is well)."""
        return self._error

    def chunk(self, chunk: Chunk) -> None:
        """Take a chunk of rows; write them once enough rows or wall time have gathered.

        Raises `RecordingWriteError` (the run should stop) once writing has failed.
        """
        if self._error is not None:
            raise self._error
        if self.rec is None or len(chunk.rows) == 0:
            return
        with self._lock:
            if not self._pending:
                self._pending_since = time.monotonic()
            self._pending.append(chunk)
            self._pending_rows += len(chunk.rows)
            due = (
                self._pending_rows >= self.flush_rows
                or time.monotonic() - self._pending_since >= self.flush_s
            )
            batch = self._take_pending() if due else None
            if batch is not None and self._worker is not None:
                # enqueued under the lock, so batches reach the worker in time order; put() blocks
                # while the worker is 4 batches behind (memory stays bounded), and the worker's
                # get() needs no lock
                self._queue.put(batch)
                return
        if batch is not None:
            self._write_batch(batch)
            if self._error is not None:
                raise self._error

    def _take_pending(self) -> _Batch | None:
        """The pending rows as one batch (call with the lock held)."""
        if not self._pending:
            return None
        parts, self._pending, self._pending_rows = self._pending, [], 0
        rows = np.concatenate([c.rows for c in parts])
        fields = [getattr(c, "w_field", None) for c in parts]
        w_field = None
        if all(f is not None and len(f) == len(c.rows) for f, c in zip(fields, parts, strict=True)):
            w_field = np.concatenate(fields)  # type: ignore[arg-type]
        return _Batch(rows, w_field)

    def _drain(self) -> None:
        """The worker: write batches as they come; flush rows that waited too long (a paused session)."""
        while True:
            try:
                batch = self._queue.get(timeout=self.flush_s / 2)
            except queue.Empty:
                with self._lock:  # rows that waited too long, if no earlier batch is still queued
                    stale = time.monotonic() - self._pending_since >= self.flush_s
                    batch = self._take_pending() if stale and self._queue.empty() else None
                if batch is None:
                    continue
            if batch is None:
                return
            self._write_batch(batch)

    def _write_batch(self, batch: _Batch) -> None:
        """Write one batch and wait for the file writer; on failure keep the error and stop writing."""
        if self._error is not None or self.rec is None:
            return
        try:
            need = self._batch_bytes(batch) * 1.2 + RESERVE_BYTES
            free = _free_bytes(self.path)
            if free is not None and free < need:
                raise RecordingWriteError(
                    f"recording {self.path}: no space left on the device ({free / 1e6:.1f} MB free, "
                    f"about {need / 1e6:.1f} MB needed); stopped at t = {self.t_written:.6g}"
                )
            self._write(batch)
            if free is None or free < FLUSH_CHECK_BYTES:  # a disk that may fill: confirm each batch
                self._flush()
        except RecordingWriteError as exc:
            self._error = exc
            return
        except RuntimeError:  # the file writer failed (the Rust side says only that it stopped)
            self._writer_failed()
            self._error = RecordingWriteError(
                f"recording {self.path}: {self._reason()}; stopped at t = {self.t_written:.6g}"
            )
            return
        except BaseException as exc:  # re-raised by chunk() and end()
            self._error = exc
            return
        self.batches += 1
        self.t_written = float(batch.rows[-1, CH["t"]])
        try:  # bytes per row of the data batches (the first holds the static data too), for the space check
            size = self.path.stat().st_size
        except OSError:
            return
        if self._size0 is None:
            self._size0 = size
        else:
            self._rows_total += len(batch.rows)
            self._bytes_per_row = (size - self._size0) / self._rows_total

    def _writer_failed(self) -> None:
        """Rerun's file writer failed: never wait on it again.

        Disconnecting a failed writer (or Rerun's own flush at interpreter exit) was seen to block
        for good after a "flush timed out": the recording is left open, and Rerun's exit hook is
        removed (every recording this app makes is flushed and closed explicitly by `close`).
        """
        self._failed = True
        rr.unregister_shutdown()

    def _flush(self) -> None:
        """Wait until Rerun's file writer has written everything; raise RuntimeError if it failed.

        A slow disk may take long: the wait goes on (up to FLUSH_TIMEOUT_S) while there is space;
        a writer that stopped, or a wait with the disk full, fails at once.
        """
        waited = 0.0
        while True:
            try:
                self.rec.flush(timeout_sec=FLUSH_POLL_S)  # type: ignore[union-attr]
                return
            except RuntimeError as exc:
                waited += FLUSH_POLL_S
                free = _free_bytes(self.path)
                full = free is not None and free < FULL_BYTES
                if "timed out" not in str(exc) or full or waited >= FLUSH_TIMEOUT_S:
                    raise

    def _batch_bytes(self, batch: _Batch) -> float:
        """Bytes a batch will take on disk: measured on the batches so far, else an upper estimate."""
        n = len(batch.rows)
        if self._bytes_per_row > 0:
            return self._bytes_per_row * n
        span = float(batch.rows[-1, CH["t"]] - batch.rows[0, CH["t"]])
        frames = span * self.frame_rate + 1
        verts = len(self.scene.disc.vertices) + len(SCENE_PADS) * len(self.scene.pad.vertices)
        return n * (len(ENTITIES) + 2) * 16 + frames * verts * 12

    def _reason(self) -> str:
        """Why writing to the file fails, as far as the file system tells."""
        from stickslip.app.paths import os_reason

        free = _free_bytes(self.path)
        if free is not None and free < FULL_BYTES:
            return "no space left on the device"
        try:
            with open(self.path, "ab"):
                pass
        except OSError as exc:
            return os_reason(exc)
        return "the file writer stopped (see Rerun's message above)"

    def _write(self, chunk: Chunk | _Batch) -> None:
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
        """Write what is pending and the end-of-run record, and close the file.

        After a write failure the file is closed as it is (marked cut off when
        there is room for that) and `RecordingWriteError` is raised.
        """
        if self.rec is None:
            return
        self.close(result.status, result.message, result.t_end, result.steps, result.wall_s)

    def close_quietly(self) -> None:
        """Close after the run was stopped by a write error (already reported): raises nothing."""
        try:
            self.close("cut-off", "stopped by a write error", self.t_written)
        except RecordingWriteError:
            pass

    def close(self, status: str, message: str, t_end: float, steps: int = 0, wall_s: float = 0.0) -> None:
        """Close the recording with a result record (also after a failure: then status is cut-off)."""
        if self.rec is None:
            return
        if self._worker is not None:
            self._queue.put(None)
            self._worker.join()
            self._worker = None
        with self._lock:
            batch = self._take_pending()
        if batch is not None:
            self._write_batch(batch)
        error = self._error
        if isinstance(error, RecordingWriteError):
            status, message, t_end = "cut-off", str(error), self.t_written
        rec, self.rec = self.rec, None
        if not self._failed:
            try:
                rec.send_property(
                    "result",
                    rr.AnyValues(
                        status=status,
                        message=message,
                        t_end=t_end,
                        steps=steps,
                        wall_s=wall_s,
                        complete=error is None,
                    ),
                )
                rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
                rec.disconnect()
            except RuntimeError:
                self._writer_failed()
                if error is None:
                    error = RecordingWriteError(f"recording {self.path}: {self._reason()}")
        if error is not None:
            raise error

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
