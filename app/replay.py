"""Playing a recording back in the live scene: the recorded scalars drive the same SceneView.

The recording is read with Rerun's reader (app.rrd); its parameters come from
the recording's properties. A playback clock (play/pause, speed, a time
slider) picks the row to draw; GUI callbacks only change that clock.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from app import rrd
from app.recorder import ENTITIES
from model.integrate import CH, N_CH
from model.params import SPECS, Params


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
    stored = rec.properties.get("params", {})
    return Params({k: v for k, v in stored.items() if k in SPECS})


@dataclass
class Player:
    """The playback clock over a recording's rows."""

    rows: np.ndarray
    params: Params
    path: Path
    speed: float = 1.0
    playing: bool = True
    t_now: float = 0.0
    _wall: float = field(default_factory=time.perf_counter)
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _slider: object = None
    _syncing: bool = False

    @property
    def v_col(self) -> int:
        return CH["v"]

    @classmethod
    def load(cls, path: Path, speed: float = 1.0) -> Player:
        rec = rrd.read(path)
        rows = recorded_rows(rec)
        return cls(rows=rows, params=recorded_params(rec), path=path, speed=speed, t_now=float(rows[0, 0]))

    @property
    def t_range(self) -> tuple[float, float]:
        return float(self.rows[0, 0]), float(self.rows[-1, 0])

    def row_now(self) -> np.ndarray:
        """Advance the clock by the wall time since the last call and return the row to draw."""
        with self._lock:
            now = time.perf_counter()
            if self.playing:
                self.t_now += self.speed * (now - self._wall)
                t1 = self.t_range[1]
                if self.t_now >= t1:
                    self.t_now, self.playing = t1, False
            self._wall = now
            k = int(np.searchsorted(self.rows[:, 0], self.t_now, side="right")) - 1
            return self.rows[max(0, min(k, len(self.rows) - 1))]

    def seek(self, t: float) -> None:
        with self._lock:
            t0, t1 = self.t_range
            self.t_now = min(max(t, t0), t1)

    def set_playing(self, playing: bool) -> None:
        with self._lock:
            self.playing = playing
            self._wall = time.perf_counter()

    def controls(self, server, view) -> None:
        gui = server.gui
        t0, t1 = self.t_range
        with gui.add_folder("Replay"):
            gui.add_markdown(
                f"`{self.path.name}`: t in [{t0:.3f}, {t1:.3f}], "
                f"{self.params.model} model, {self.params.friction} friction"
            )
            gui.add_button("Play").on_click(lambda _: self.set_playing(True))
            gui.add_button("Pause").on_click(lambda _: self.set_playing(False))
            speed = gui.add_number("speed (time units/s)", self.speed, min=0.01, max=1000.0, step=0.1)

            def set_speed(_: object) -> None:
                with self._lock:
                    self.speed = float(speed.value)

            speed.on_update(set_speed)
            self._slider = slider = gui.add_slider(
                "time", min=t0, max=t1, step=max((t1 - t0) / 2000, 1e-4), initial_value=t0
            )

            def seek(_: object) -> None:
                if not self._syncing:
                    self.seek(float(slider.value))

            slider.on_update(seek)
            ex = gui.add_slider(
                "exaggeration", min=0.0, max=10000.0, step=100.0, initial_value=view.exaggeration
            )

            def set_ex(_: object) -> None:
                view.exaggeration = ex.value

            ex.on_update(set_ex)

    def sync_gui(self) -> None:
        """Move the time slider with the clock (without seeking)."""
        if self._slider is not None and self.playing:
            self._syncing = True
            try:
                self._slider.value = self.t_now  # type: ignore[attr-defined]
            finally:
                self._syncing = False
