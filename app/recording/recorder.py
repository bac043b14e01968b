"""The Rerun logger: an observer that writes a run into a `.rrd` recording.

It never runs per RK4 step: the core hands it decimated chunks, and it sends each quantity as one
column per batch (`send_columns`). `RerunLogger` owns what is drawn: the static data sent once (the
brake's meshes, the series' styles, the blueprint, the parameters as recording properties), then
per batch the scalars of `ENTITIES` and their physical copies (`PHYSICAL`), the phase portrait, the
brake's poses and colours at `frame_rate` (app/recording/scene.py) and the spectra. Time is the
timeline `time`, physical seconds (t / √η0, `model.description.units`). The entity tree and the
blueprint live in `stickslip.app.recording.layout`; when batches are written, on which thread, and
what a write failure becomes (`RecordingWriteError`, one line; the part written stays readable) is
the writer's (`stickslip.app.recording.writer`). Entity paths are documented in docs/recordings.md.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

# first: the writer sets RUST_LOG (Rerun's own log of a write failure off), read when rerun is first imported
from stickslip.app.recording.writer import (
    EAGER_ROWS,
    FLUSH_ROWS,
    FLUSH_S,
    Batch,
    BatchWriter,
    RecordingWriteError,
)

# isort: split
import numpy as np
import rerun as rr

from stickslip.app import brake as brk
from stickslip.app import geometry as geo
from stickslip.app.paths import check_output_path
from stickslip.app.recording.layout import (
    APP_ID,
    DISC_FIELD,
    ENTITIES,
    PHASE,
    PHYSICAL_F,
    PHYSICAL_P,
    PHYSICAL_SPECTRUM,
    PHYSICAL_V,
    PHYSICAL_VR,
    PHYSICAL_W,
    PHYSICAL_X,
    SCENE_PADS,
    SPECTRA,
    UNITS_NOTE,
    blueprint,
    series_styles,
)
from stickslip.app.recording.rrd import TIMELINE
from stickslip.app.recording.scene import BrakeScene
from stickslip.app.version import code_version
from stickslip.model.analysis.regime import spectrum
from stickslip.model.analysis.stability import pad_frequencies_hz
from stickslip.model.description.params import Params
from stickslip.model.description.units import Units, scale_note
from stickslip.model.integration.simulate import Chunk, Result, Simulator
from stickslip.model.systems.layout import CH

#: Defaults: scalars every 50 RK4 steps (set on the Simulator), 10 frames of the brake per unit
#: of simulated time (the blueprint plays one time unit per second: 10 frames per second, about 3
#: per v = 1 stick-slip cycle; `--frame-rate 30` gives the live page's 30, at 2.5x the scene's
#: cost), a spectrum (over the last 10 time units) every 10.
FRAME_RATE = 10.0
SPECTRUM_INTERVAL = 10.0
SPECTRUM_WINDOW = 10.0
SPECTRUM_MAX_HZ = 10.0  # the pads' frequencies are 1.3-3.1 Hz


def _time(t: np.ndarray, second_per_unit: float) -> list[rr.TimeColumn]:
    """The timeline `time`: physical seconds, rounded to Rerun's ns (it would truncate)."""
    ns = np.rint(np.asarray(t, dtype=np.float64) * (second_per_unit * 1e9)).astype("timedelta64[ns]")
    return [rr.TimeColumn(TIMELINE, duration=ns)]


def _axis_batches(f: np.ndarray) -> list[Any]:
    """A bar chart's abscissa ``f`` and its bars' widths (the grid's step), as Rerun's component
    batches (`rr.log` takes them beside the values)."""
    chart = rr.BarChart(np.zeros(len(f), np.float32), abscissa=f, widths=np.full(len(f), f[1] - f[0]))
    batches = chart.as_component_batches()
    return [b for b in batches if b.component_descriptor().component != "BarChart:values"]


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

    ``eager_rows``: the rows go to the writer thread as soon as it is idle and this many have
    gathered (None: in batches of ``flush_rows`` or ``flush_s`` only, as live does).
    ``open_later`` (with ``threaded``): the blueprint and Rerun's open are the writer thread's
    first job (`BatchWriter.open`); False opens the file in `start` (the live budget sends a
    property at once).

    ``max_bytes`` (the live budget's cap, less room for the end-of-run record): the rows stop
    where the file would pass it (`full`), the batch that would pass it cut to the rows that fit.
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
        confirm: bool = False,
        max_bytes: float | None = None,
        eager_rows: int | None = EAGER_ROWS,
        open_later: bool = True,
    ) -> None:
        if frame_rate <= 0:
            raise ValueError("frame_rate must be > 0")
        self.path = Path(path)
        self._writer = BatchWriter(
            self.path,
            self._write,
            self._estimate_bytes,
            threaded=threaded,
            flush_rows=flush_rows,
            flush_s=flush_s,
            confirm=confirm,
            max_bytes=max_bytes,
            eager_rows=eager_rows,
        )
        self.frame_rate = frame_rate
        self.spectrum_interval = spectrum_interval
        self.spectrum_window = spectrum_window
        self.exaggeration = exaggeration
        self.extra = dict(properties or {})
        self.recording_id = recording_id
        self.footer = footer
        self.open_later = open_later
        self._last_frame = -1
        self._frame_rate_next: float | None = None  # set_frame_rate's, applied by the writer thread
        self._next_spectrum = spectrum_interval
        self._window: np.ndarray | None = None
        self._axis_key: tuple[int, float, float] | None = None
        self._axis: tuple[list[Any], list[Any]]
        self.frames = 0

    @property
    def rec(self) -> rr.RecordingStream | None:
        """The open recording (None before `start` and after `close`)."""
        return self._writer.rec

    @property
    def error(self) -> BaseException | None:
        """The write failure that stopped the recording (None while all is well)."""
        return self._writer.error

    @property
    def full(self) -> bool:
        """The data reached ``max_bytes``: later rows are dropped (the live budget closes the file)."""
        return self._writer.full

    @property
    def batches(self) -> int:
        """Batches written so far (each is one Rerun chunk per entity)."""
        return self._writer.batches

    @property
    def t_written(self) -> float:
        """The time of the last row written."""
        return self._writer.t_written

    # --- observer protocol ---------------------------------------------------
    def start(self, sim: Simulator) -> None:
        """Open the file (a refusal is one line, here); the static data follow on the writer thread.

        Only what refuses a file at once runs on the simulation's thread: the path check and the
        free space (and, without ``open_later``, the blueprint and Rerun's open). Rerun's open
        (~15 ms with the blueprint), the brake's meshes (12 ms), the static data (the properties,
        the series' styles, the meshes, the units note) and the t = 0 row are the writer thread's
        first job, beside the first chunk's integration (`_static`); a failure there stops the
        run at its next chunk, in one line, as a write failure does."""
        try:
            check_output_path(self.path, None, "recording")
        except Exception as exc:  # CliError: a plain one-line reason
            raise RecordingWriteError(str(exc)) from None
        rec = rr.RecordingStream(APP_ID, recording_id=self.recording_id)
        p = sim.params
        self.units = Units.of(p)
        scene = functools.cache(lambda: geo.build_scene(p))  # one ring for the blueprint and the brake
        layout = lambda: blueprint(scene(), self.units)  # noqa: E731
        self._writer.open(rec, layout, self.footer, self.open_later)
        # the phase portrait is drawn as (x1, x1'/omega_x): a cycle looks round, not a line
        self.omega_x = 2.0 * math.pi * pad_frequencies_hz(p)["x"]
        self.x_nodes = sim.system.x_nodes
        first = Batch(sim.row()[None, :])  # t = 0 (the FD field comes with the first chunk)
        self._writer.start_thread(lambda: self._static(p, sim.sample_every, scene()), first)

    def _static(self, p: Params, sample_every: int, scene: geo.Scene) -> None:
        """The data sent once: the parameters and the run as properties, the styles, the meshes
        (the brake is built here, on the writer thread)."""
        rec = self.rec
        if rec is None:
            return
        self.brake = brk.build_brake(p, scene=scene)
        self.drawn = BrakeScene(self.brake, self.exaggeration)
        rec.send_property("params", rr.AnyValues(**p.as_dict()))  # type: ignore[arg-type]  # stubs: bool
        rec.send_property(
            "run",
            rr.AnyValues(
                code_version=code_version(),
                model=p.model,
                friction=p.friction,
                disc=p.disc,
                sample_every=sample_every,
                sample_dt=sample_every * p.dt,
                frame_rate=self.frame_rate,
                exaggeration=self.exaggeration,
                phase_scale=self.omega_x,
                second_per_unit=self.units.second_per_unit,
                **{k: str(v) for k, v in self.extra.items()},  # type: ignore[arg-type]  # stubs: bool
            ),
        )
        for path, style in series_styles().items():
            rec.log(path, style, static=True)  # type: ignore[arg-type]
        self.drawn.log_static(rec)
        rec.log(PHASE, rr.Points2D.from_fields(radii=0.0015, colors=[[40, 120, 220]]), static=True)
        note = scale_note(self.units, p.v if p.v > 0.0 else 1.0)  # the run's speed: the page's sentence
        rec.log(UNITS_NOTE, rr.TextDocument(note[0].upper() + note[1:] + "."), static=True)

    def chunk(self, chunk: Chunk) -> None:
        """Take a chunk of rows; write them once enough rows or wall time have gathered.

        Raises `RecordingWriteError` (the run should stop) once writing has failed.
        """
        self._writer.add(chunk)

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

    def close(
        self,
        status: str,
        message: str,
        t_end: float,
        steps: int = 0,
        wall_s: float = 0.0,
        drop_pending: bool = False,
    ) -> None:
        """Close the recording with a result record (also after a failure: then status is cut-off).

        ``drop_pending`` (the live budget's size cap): the rows not yet handed to Rerun are dropped,
        so the file ends within one batch of where it was when the cap was seen."""
        self._writer.close(
            dict(status=status, message=message, t_end=t_end, steps=steps, wall_s=wall_s),
            drop_pending=drop_pending,
        )

    # --- drawing (called by the writer, one batch at a time) -------------------
    def _estimate_bytes(self, batch: Batch) -> float:
        """An upper estimate of a batch's bytes on disk: the scalars and the mesh frames."""
        n = len(batch.rows)
        span = float(batch.rows[-1, CH["t"]] - batch.rows[0, CH["t"]])
        frames = span * self.frame_rate + 1
        poses = len(self.brake.sector_theta) + len(brk.DIVERGING) + 3 * len(SCENE_PADS) + 1
        return n * (len(ENTITIES) + 8) * 16 + frames * poses * 40  # scalars; poses and colours

    def _write(self, chunk: Batch) -> None:
        """Send one batch: the scalars, the phase portrait, the mesh frames and the spectra."""
        rows = chunk.rows
        if self.rec is None or len(rows) == 0:
            return
        rec = self.rec
        time = _time(rows[:, CH["t"]], self.units.second_per_unit)
        for path, channel, _ in ENTITIES:
            rec.send_columns(path, indexes=time, columns=rr.Scalars.columns(scalars=rows[:, CH[channel]]))
        u = self.units
        physical = [(p, u.x_mm(rows[:, CH[c]])) for p, c, _ in PHYSICAL_X]
        physical += [(p, u.speed_m_s(rows[:, CH[c]])) for p, c, _ in (*PHYSICAL_VR, PHYSICAL_V)]
        physical.append((PHYSICAL_W[0], u.y_mm(rows[:, CH[PHYSICAL_W[1]]]) * 1e3))  # mm -> µm
        physical += [(p, u.force_kn(rows[:, CH[c]])) for p, c, _ in (*PHYSICAL_P, *PHYSICAL_F)]
        for path, values in physical:
            rec.send_columns(path, indexes=time, columns=rr.Scalars.columns(scalars=values))
        rec.send_columns(
            PHASE,
            indexes=time,
            columns=rr.Points2D.columns(
                positions=np.column_stack([rows[:, CH["x_u"]], rows[:, CH["xd_u"]] / self.omega_x])
            ),
        )
        self._frames(chunk)
        self._spectra(rows)

    def set_frame_rate(self, frame_rate: float) -> None:
        """Mesh frames per time unit from the next batch drawn on (the live recording's budget,
        app/live/recording.py, lowers it at high rates); the frames go on from the last one drawn."""
        if not frame_rate > 0:
            raise ValueError("frame_rate must be > 0")
        self._frame_rate_next = float(frame_rate)

    def _frames(self, chunk: Batch) -> None:
        """The mesh frames due in this batch (``frame_rate`` per unit of time): disc, pads, FD field."""
        rec = self.rec
        if rec is None:
            return
        rows = chunk.rows
        t = rows[:, CH["t"]]
        if self._frame_rate_next is not None:  # set_frame_rate: the same last frame on the new grid
            rate, self._frame_rate_next = self._frame_rate_next, None
            self._last_frame = math.floor((self._last_frame + 1e-9) * rate / self.frame_rate)
            self.frame_rate = rate
        k = np.floor(t * self.frame_rate + 1e-9).astype(np.int64)
        new = np.nonzero(k > np.maximum.accumulate(np.concatenate([[self._last_frame], k[:-1]])))[0]
        if len(new) == 0:
            return
        self._last_frame = int(k[new[-1]])
        sel = rows[new]
        index = _time(sel[:, CH["t"]], self.units.second_per_unit)
        field = chunk.w_field[new] if chunk.w_field is not None and self.x_nodes is not None else None
        if field is not None and self.x_nodes is not None:
            strips = [np.column_stack([self.x_nodes, w]) for w in field]
            rec.send_columns(DISC_FIELD, indexes=index, columns=rr.LineStrips2D.columns(strips=strips))
        self.drawn.log_frames(rec, index, sel, field, self.x_nodes)
        self.frames += len(sel)

    def _axes(self, f: np.ndarray) -> tuple[list[Any], list[Any]]:
        """The bar charts' abscissa and widths for the frequencies ``f`` (cycles per unit), and in
        kHz: converted for Rerun once per frequency grid (each spectrum logs them beside its bars,
        as before; the conversion was half a spectrum's cost)."""
        key = (len(f), float(f[0]), float(f[-1]))
        if self._axis_key != key:
            self._axis_key = key
            f_k = self.units.hz(f) / 1e3
            self._axis = (_axis_batches(f), _axis_batches(f_k))
        return self._axis

    def _spectra(self, rows: np.ndarray) -> None:
        """A spectrum of each pad's x and y every interval, over the last window."""
        rec = self.rec
        if rec is None:
            return
        cols = [CH["t"]] + [CH[c] for _, c in SPECTRA]
        win = rows[:, cols]
        buf = win if self._window is None else np.concatenate([self._window, win])
        t_now = float(win[-1, 0])
        while t_now >= self._next_spectrum - 1e-12:
            t_s = self._next_spectrum
            w = buf[(buf[:, 0] > t_s - self.spectrum_window - 1e-12) & (buf[:, 0] <= t_s + 1e-12)]
            if len(w) >= 16:
                ns = round(t_s * self.units.second_per_unit * 1e9)
                rec.set_time(TIMELINE, duration=np.timedelta64(ns, "ns"))
                for j, (path, _) in enumerate(SPECTRA):
                    f, amp = spectrum(w[:, 0], w[:, 1 + j])
                    keep = f <= SPECTRUM_MAX_HZ
                    bars = amp.astype(np.float32)  # Rerun encodes a float32 tensor ~2.5x faster (profiled)
                    axis, axis_mm = self._axes(f[keep])
                    rec.log(path, rr.BarChart(bars[keep]), axis)
                    if j == 0:  # x1 in physical units: mm against kHz
                        values = self.units.x_mm(bars[keep])
                        rec.log(PHYSICAL_SPECTRUM, rr.BarChart(values), axis_mm)
            self._next_spectrum += self.spectrum_interval
        self._window = buf[buf[:, 0] > t_now - self.spectrum_window - 1e-12]


__all__ = ["ENTITIES", "FRAME_RATE", "RecordingWriteError", "RerunLogger"]
