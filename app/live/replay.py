"""Playing a recording back in the live scene: the recorded scalars drive the same SceneView.

The recording is read with Rerun's reader (stickslip.app.recording.rrd); its parameters come from
the recording's properties. A playback clock (play/pause, speed, a time
slider, loop or stop at the end) picks the row to draw; GUI callbacks only
change that clock. The clock starts when the first browser connects, not when
the server does. `Player.snapshot` gives the same `Snapshot` as the live
simulation, so the replay page has the live page's readouts and plots.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stickslip.app.live.panels.snapshot import HISTORY_TIME, Snapshot, window_statistics
from stickslip.app.recording import rrd
from stickslip.app.recording.recorder import ENTITIES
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


@dataclass
class Player:
    """The playback clock over a recording's rows."""

    rows: np.ndarray
    params: Params
    path: Path
    speed: float = 1.0
    playing: bool = True
    t_now: float = 0.0
    loop: bool = False
    started: bool = False  # the clock stands until `start_clock` (the first viewer connects)
    _wall: float = field(default_factory=time.perf_counter)
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _slider: object = None
    _syncing: bool = False
    _seq: int = 0

    @property
    def v_col(self) -> int:
        return CH["v"]

    @classmethod
    def load(cls, path: Path, speed: float = 1.0, loop: bool = False) -> Player:
        rec = rrd.read(path)
        rows = recorded_rows(rec)
        t0 = float(rows[0, 0])
        return cls(rows=rows, params=recorded_params(rec), path=path, speed=speed, t_now=t0, loop=loop)

    def start_clock(self) -> None:
        """Start the playback clock (once; later calls change nothing)."""
        with self._lock:
            if not self.started:
                self.started, self._wall = True, time.perf_counter()

    @property
    def t_range(self) -> tuple[float, float]:
        return float(self.rows[0, 0]), float(self.rows[-1, 0])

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
                    else:
                        self.t_now, self.playing = t1, False
            self._wall = now
            return self.rows[self._index()]

    def _index(self) -> int:
        k = int(np.searchsorted(self.rows[:, 0], self.t_now, side="right")) - 1
        return max(0, min(k, len(self.rows) - 1))

    def recent(self, duration: float) -> np.ndarray:
        """The recorded rows of the ``duration`` time units up to the clock (spectrum, plots)."""
        with self._lock:
            k = self._index()
        t = self.rows[: k + 1, 0]
        first = int(np.searchsorted(t, t[-1] - duration, side="right"))
        return self.rows[first : k + 1]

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
            message=f"replay of {self.path.name}: {state}",
            seq=self._seq,
        )

    def seek(self, t: float) -> None:
        with self._lock:
            t0, t1 = self.t_range
            self.t_now = min(max(t, t0), t1)

    def set_playing(self, playing: bool) -> None:
        with self._lock:
            if playing and not self.playing and self.t_now >= self.t_range[1]:
                self.t_now = self.t_range[0]  # Play at the end starts again
            self.playing = playing
            self._wall = time.perf_counter()

    def set_loop(self, loop: bool) -> None:
        with self._lock:
            self.loop = loop

    def controls(self, server, view) -> None:
        gui = server.gui
        t0, t1 = self.t_range
        from stickslip.app.live.panels.snapshot import RATE_RANGE

        with gui.add_folder("Replay", order=0):
            gui.add_markdown(
                f"`{self.path.name}`: t in [{t0:.3f}, {t1:.3f}], "
                f"{self.params.model} model, {self.params.friction} friction"
            )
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

    def sync_gui(self) -> None:
        """Move the time slider with the clock (without seeking)."""
        if self._slider is not None and self._slider.value != self.t_now:  # type: ignore[attr-defined]
            self._syncing = True
            try:
                self._slider.value = self.t_now  # type: ignore[attr-defined]
            finally:
                self._syncing = False
