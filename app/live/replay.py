"""Playing a recording back in the live scene: the recorded scalars drive the same SceneView.

The recording is streamed with Rerun's reader into a row file on disk with a sparse time index
(stickslip.app.recording.rows): the page is served once the first rows are in, a thread reads the
rest, and every frame reads only its window, so a recording of any size plays in bounded memory
and a seek is two small reads. Its parameters come from the recording's properties. A playback
clock (play/pause, speed, a time slider, loop or stop at the end) picks the row to draw; GUI
callbacks only change that clock. The clock starts when the first browser connects, not when
the server does. `Player.snapshot` gives the same `Snapshot` as the live
simulation, so the replay page has the live page's readouts and plots.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from stickslip.app.live.panels.snapshot import HISTORY_TIME, RATE_RANGE, Snapshot, window_statistics
from stickslip.app.recording import rrd
from stickslip.app.recording.layout import ENTITIES
from stickslip.app.recording.rows import RowFile, stream_rows
from stickslip.model.description.params import RENAMED, SPECS, Params
from stickslip.model.systems.layout import CH, N_CH


def recorded_rows(rec: rrd.Recording) -> np.ndarray:
    """The recorded scalars as trace rows (CHANNELS layout) on the common time grid."""
    t, _ = rec.series("pads/upper/x")
    rows = np.zeros((len(t), N_CH))
    rows[:, CH["t"]] = t
    for entity, channel, _ in ENTITIES:
        if entity in rec.scalars:
            te, ve = rec.scalars[entity]
            rows[:, CH[channel]] = ve if len(te) == len(t) else np.interp(t, te, ve)
    return rows


def recorded_params(rec: rrd.Recording) -> Params:
    """The recording's parameters; an older recording's ``fd_frame`` is read as ``frame``
    (`params.renamed`), keys no longer known are dropped."""
    stored = rec.properties.get("params", {})
    return Params({k: v for k, v in stored.items() if k in SPECS or k in RENAMED})


class Player:
    """The playback clock over a recording's rows, read by window from a `RowFile`.

    `open` returns at once with the rows read so far (the first block: the file's parameters
    and start are known) while a thread reads the rest; `load` waits for all of them. The clock
    plays over what has been read: the end grows while the file is read (`progress`)."""

    def __init__(
        self, store: RowFile, params: Params, path: Path, speed: float = 1.0, loop: bool = False
    ) -> None:
        self.store, self.params, self.path = store, params, path
        self.speed, self.loop = speed, loop
        self.playing = True
        self.started = False  # the clock stands until `start_clock` (the first viewer connects)
        self.t_now = store.t_first
        self.reading = True  # the reading thread is at work
        self.read_error: str | None = None
        self._wall = time.perf_counter()
        self._lock = threading.Lock()
        self._slider: Any = None
        self._header: Any = None
        self._syncing = False
        self._seq = 0
        self._on_read: Callable[[str], None] | None = None

    @property
    def v_col(self) -> int:
        return CH["v"]

    @classmethod
    def open(
        cls, path: Path, speed: float = 1.0, loop: bool = False, on_read: Callable[[str], None] | None = None
    ) -> Player:
        """Start reading ``path``; return once its first rows are in (RecordingError if unreadable).
        ``on_read`` gets one line when the reading thread is done (all read, or why not)."""
        rec = rrd.Recording(Path(path))
        blocks = stream_rows(path, [(e, c) for e, c, _ in ENTITIES], rec)
        try:
            store = RowFile()
        except OSError as exc:
            raise rrd.RecordingError(f"{path}: no room for replay's row file ({exc.strerror})") from None
        try:
            first = next(blocks, None)
            if first is None:
                raise rrd.RecordingError(f"{path}: holds no scalars (is it a stickslip recording?)")
            store.append(first)
        except OSError as exc:
            store.close()
            raise rrd.RecordingError(f"{path}: no room for replay's row file ({exc.strerror})") from None
        except BaseException:
            store.close()
            raise
        player = cls(store, recorded_params(rec), Path(path), speed=speed, loop=loop)
        player._on_read = on_read
        threading.Thread(target=player._read, args=(blocks,), name="replay-reader", daemon=True).start()
        return player

    @classmethod
    def load(cls, path: Path, speed: float = 1.0, loop: bool = False, timeout: float = 600.0) -> Player:
        """`open`, then wait until the whole file is read."""
        player = cls.open(path, speed=speed, loop=loop)
        deadline = time.monotonic() + timeout
        while player.reading and time.monotonic() < deadline:
            time.sleep(0.01)
        if player.read_error is not None:
            raise rrd.RecordingError(player.read_error)
        return player

    def _read(self, blocks: Iterator[np.ndarray]) -> None:
        """The reading thread: append the rest of the file's rows; a failure is kept (the rows
        read so far stay playable)."""
        try:
            for block in blocks:
                self.store.append(block)
        except (rrd.RecordingError, OSError) as exc:
            self.read_error = str(exc)
        finally:
            self.reading = False
        if self._on_read is not None:
            s = self.store
            done = f"read all of {self.path}" if self.read_error is None else f"read part of {self.path}"
            why = f" ({self.read_error})" if self.read_error else ""
            self._on_read(f"{done}: t in [{s.t_first:.6g}, {s.t_last:.6g}], {s.n:,} rows{why}")

    @property
    def progress(self) -> str:
        """'' once the file is read, else what has been read so far."""
        if self.read_error:
            return f"read up to t = {self.store.t_last:.6g}: {self.read_error}"
        return f"reading the file: up to t = {self.store.t_last:.6g} so far" if self.reading else ""

    def start_clock(self) -> None:
        """Start the playback clock (once; later calls change nothing)."""
        with self._lock:
            if not self.started:
                self.started, self._wall = True, time.perf_counter()

    @property
    def t_range(self) -> tuple[float, float]:
        """The times of the first and last rows read so far."""
        return self.store.t_first, self.store.t_last

    def row_now(self) -> np.ndarray:
        """Advance the clock by the wall time since the last call and return the row to draw."""
        with self._lock:
            now = time.perf_counter()
            if self.playing and self.started:
                self.t_now += self.speed * (now - self._wall)
                t0, t1 = self.t_range
                if self.t_now >= t1:
                    if self.loop and t1 > t0:
                        self.t_now = t0 + (self.t_now - t1) % (t1 - t0)
                    elif self.reading:  # the end read so far: wait there for the rest
                        self.t_now = t1
                    else:
                        self.t_now, self.playing = t1, False
            self._wall = now
            t_now = self.t_now
        return self.store.at(t_now)

    def recent(self, duration: float) -> np.ndarray:
        """The recorded rows of the ``duration`` time units up to the clock (spectrum, plots)."""
        with self._lock:
            t_now = self.t_now
        return self.store.window(t_now, duration)

    def snapshot(self, panel=None) -> Snapshot:
        """The row now and the last HISTORY_TIME of rows, as the live page's `Snapshot`.

        The stability verdict comes from ``panel``'s Campbell grid (its `campbell`:
        stickslip.app.live.panels.campbell.CampbellSource) once that is computed."""
        row = self.row_now()
        win = self.recent(HISTORY_TIME)
        verdict: dict[str, float | None] = {}
        camp = panel.campbell.latest() if panel is not None else None
        if camp is not None:
            from stickslip.app.live.panels.campbell import verdict_from

            verdict = verdict_from(camp, float(row[CH["v"]]))
        self._seq += 1
        stick, dom = window_statistics(win)
        state = "playing" if self.playing and self.started else "paused"
        if not self.started:
            state = "waiting for a viewer"
        elif not self.playing and self.t_now >= self.t_range[1]:
            state = "at the end (Play starts again)"
        return Snapshot(
            t=float(row[CH["t"]]),
            row=row,
            w_field=None,
            playing=self.playing,
            rate=self.speed,
            params=self.params,
            history=win,
            stick_fraction=stick,
            dominant_hz=dom,
            verdict=verdict,
            message=f"replay of {self.path.name}: {state}" + (f" ({self.progress})" if self.progress else ""),
            seq=self._seq,
        )

    def seek(self, t: float) -> None:
        with self._lock:
            t0, t1 = self.t_range
            self.t_now = min(max(t, t0), t1)

    def set_playing(self, playing: bool) -> None:
        with self._lock:
            if playing and not self.playing and self.t_now >= self.t_range[1] and not self.reading:
                self.t_now = self.t_range[0]  # Play at the end starts again
            self.playing = playing
            self._wall = time.perf_counter()

    def set_loop(self, loop: bool) -> None:
        with self._lock:
            self.loop = loop

    def controls(self, server, view) -> None:
        gui = server.gui
        t0, t1 = self.t_range

        with gui.add_folder("Replay", order=0):
            self._header = gui.add_markdown(self._header_text())
            run = gui.add_button_group("playback", ("Play", "Pause"))
            run.on_click(lambda ev: self.set_playing(ev.target.value == "Play"))
            lo, hi = RATE_RANGE
            speed = gui.add_number("speed (time units/s)", self.speed, min=lo, max=hi, step=0.1)

            def set_speed(_: object) -> None:
                value = float(speed.value)
                if lo <= value <= hi:
                    with self._lock:
                        self.speed = value

            speed.on_update(set_speed)
            loop = gui.add_checkbox("loop at the end", self.loop, hint="off: stop at the end")
            loop.on_update(lambda _: self.set_loop(bool(loop.value)))
            self._slider = slider = gui.add_slider(
                "time", min=t0, max=t1, step=max((t1 - t0) / 2000, 1e-4), initial_value=t0
            )

            def seek(_: object) -> None:
                if not self._syncing:
                    self.seek(float(slider.value))

            slider.on_update(seek)
        with gui.add_folder("View", order=3):
            from stickslip.app.live.panels.layout import exaggeration_sliders

            exaggeration_sliders(gui, view)

    def _header_text(self) -> str:
        t0, t1 = self.t_range
        more = f" ({self.progress})" if self.progress else ""
        p = self.params
        return f"`{self.path.name}`: t in [{t0:.3f}, {t1:.3f}]{more}, {p.model} model, {p.friction} friction"

    def sync_gui(self) -> None:
        """Move the time slider with the clock (without seeking); widen it while the file is read."""
        if self._slider is not None and self._slider.max < self.t_range[1]:
            self._slider.max = self.t_range[1]
            self._slider.step = max((self.t_range[1] - self.t_range[0]) / 2000, 1e-4)
            self._header.content = self._header_text()
        elif self._header is not None and not self.reading and "reading" in self._header.content:
            self._header.content = self._header_text()
        if self._slider is not None and self._slider.value != self.t_now:  # type: ignore[attr-defined]
            self._syncing = True
            try:
                self._slider.value = self.t_now  # type: ignore[attr-defined]
            finally:
                self._syncing = False
