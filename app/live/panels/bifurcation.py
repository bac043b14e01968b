"""The Bifurcation tab: the continued stick-slip cycles over v (`stickslip continue`), with v now marked.

`DiagramSource` gets the diagram for the page's parameters without touching the simulation or the
render loop: from a saved diagram JSON (``live --diagram FILE.json``), from the cache
(`CACHE_DIR`/KEY.json, KEY a hash of the parameters, the law, the start, the speed range and the
model's sources), or else by running ``stickslip continue --json`` in a child process, started from a
worker thread (`worker.KeyedWorker`) once the simulation runs and a browser is connected (a
headless session or a benchmark computes nothing), and cached for the next start. The child reports
each cycle it finds (``--progress``); it compiles its kernels and finds the first cycle at the page's
priority (a cold numba cache, a fresh install: minutes at the lowest priority beside the page, 12.5 min
under load), and is lowered to the lowest (`NICE`) once the first cycle is there. Meanwhile the tab
says how far it is (`Progress`: cycles found, the speed reached, seconds). `BifurcationTab` draws
x1's max and min over a cycle against v (stable branches solid, unstable dashed) with lines at v now,
at the Hopf speed, at the grazing and at the fold, and says in words where v now lies: below the
Hopf speed, in the hysteresis band, or above the fold. Nothing here touches the simulation.
"""

from __future__ import annotations

import atexit
import hashlib
import html
import json
import os
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import viser
from viser import uplot

from stickslip.app.live.panels.campbell import with_markers
from stickslip.app.live.panels.display import Display
from stickslip.app.live.panels.worker import KeyedWorker
from stickslip.app.paths import input_problem, os_reason
from stickslip.model.cycles.continuation.diagram import Branch, Diagram
from stickslip.model.description.params import Params
from stickslip.model.jit import KERNELS

if TYPE_CHECKING:
    from stickslip.app.live.panels.snapshot import Snapshot

#: Where computed diagrams are kept, the law and the speeds the page continues.
CACHE_DIR = Path("recordings/continuation")
LAW, START, V_RANGE = "tanh", "hopf", (0.5, 3.0)
#: Parameters that do not change the diagram (the speed law, the run's length and start).
NOT_IN_KEY = ("v", "decel", "t_end", "init")
STABLE_COLOUR, UNSTABLE_COLOUR = "#1f77b4", "#ff7f0e"
NOW_COLOUR, HOPF_COLOUR, GRAZING_COLOUR, FOLD_COLOUR = "#111111", "#d62728", "#2ca02c", "#9467bd"
#: The child's CPU priority once its first cycle is found (its kernels compiled): the lowest.
NICE = 19
#: A diagram JSON larger than this is refused unread (200 points of 7 DOF are ~1 MB; /dev/zero never ends).
MAX_DIAGRAM_BYTES = 64 << 20
#: The numbers every point of a diagram JSON must hold (finite or not, but numbers: a string here
#: passed `Diagram.from_json` and then killed the render thread when the page drew it).
POINT_NUMBERS = ("v", "period", "x1_min", "x1_max", "stick_fraction", "residual")
#: A branch's own fields and their types (key, type, in words): ``"law": 5`` passed `Diagram.from_json`
#: and then killed the render thread in `law_text`.
BRANCH_FIELDS = (("law", str, "a string"), ("start", str, "a string"), ("stable", bool, "true or false"))


class DiagramError(ValueError):
    """A diagram file that cannot be read or is not a diagram of `stickslip continue --json`."""


def _number(x: object) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def parse_diagram(text: str | bytes, where: str) -> Diagram:
    """A diagram of `stickslip continue --json`, its types checked before `Diagram.from_json`: the
    special speeds numbers or null, every point's `POINT_NUMBERS` numbers and its multipliers pairs of
    numbers. DiagramError (one line naming ``where`` and the first field that is wrong) otherwise."""
    try:
        data = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise DiagramError(
            f"{where}: not a diagram of stickslip continue --json (not JSON: {str(exc)[:80]})"
        ) from None
    if not isinstance(data, dict) or not isinstance(data.get("branches"), list):
        raise DiagramError(f"{where}: not a diagram of stickslip continue --json (no list 'branches')")
    for name in ("hopf_speed", "grazing_speed", "fold_speed"):
        if name not in data or not (data[name] is None or _number(data[name])):
            raise DiagramError(f"{where}: {name} must be a number or null, not {data.get(name)!r:.40}")
    for i, b in enumerate(data["branches"]):
        points = b.get("points") if isinstance(b, dict) else None
        if not isinstance(points, list):
            raise DiagramError(f"{where}: branches[{i}] has no list 'points'")
        for key, kind, name in BRANCH_FIELDS:  # a number for the law passed, then crashed the page's draw
            if key in b and not isinstance(b[key], kind):
                raise DiagramError(f"{where}: branches[{i}].{key} must be {name}, not {b[key]!r:.40}")
        for j, pt in enumerate(points):
            at = f"branches[{i}].points[{j}]"
            if not isinstance(pt, dict):
                raise DiagramError(f"{where}: {at} is not an object")
            bad = next((k for k in POINT_NUMBERS if not _number(pt.get(k))), None)
            if bad is not None:
                raise DiagramError(f"{where}: {at}.{bad} must be a number, not {pt.get(bad)!r:.40}")
            for key in ("multipliers", "multipliers_symmetric", "multipliers_antisymmetric"):
                pairs = pt.get(key, [])
                if not isinstance(pairs, list) or not all(
                    isinstance(z, list) and len(z) == 2 and all(map(_number, z)) for z in pairs
                ):
                    raise DiagramError(f"{where}: {at}.{key} must be a list of [re, im] number pairs")
    try:
        return Diagram.from_json(data)
    except (ValueError, KeyError, TypeError) as exc:
        raise DiagramError(f"{where}: not a diagram of stickslip continue --json ({exc!r:.80})") from None


def load_diagram(path: Path) -> Diagram:
    """`parse_diagram` of a file: a regular file (a FIFO or a device is never opened) of at most
    `MAX_DIAGRAM_BYTES`, read bounded (``/dev/zero`` is refused, not read forever)."""

    problem = input_problem(path)
    if problem is not None:
        raise DiagramError(f"{path}: {problem}")
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_DIAGRAM_BYTES + 1)
    except OSError as exc:
        raise DiagramError(f"{path}: cannot read ({os_reason(exc)})") from None
    if len(raw) > MAX_DIAGRAM_BYTES:
        raise DiagramError(f"{path}: larger than {MAX_DIAGRAM_BYTES >> 20} MiB, not a diagram")
    return parse_diagram(raw, str(path))


def diagram_key(params: Params, law: str = LAW, v_range: tuple[float, float] = V_RANGE) -> str:
    """A name for the diagram of ``params``: the values that change it, the law, the speeds, the model."""

    values = {k: v for k, v in sorted(params.as_dict().items()) if k not in NOT_IN_KEY}
    text = json.dumps([values, law, START, list(v_range), KERNELS.stamp], sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def continue_command(params: Params, law: str = LAW, v_range: tuple[float, float] = V_RANGE) -> list[str]:
    """``stickslip continue --json --progress`` for ``params`` (from the Hopf point, no sweeps), started
    at this process's priority: `DiagramSource` lowers it to `NICE` once its first cycle is reported
    (every kernel compiled: ``continue --nice`` lowers it before the shooting's kernels compile,
    minutes at nice 19 beside the page)."""
    defaults = Params().as_dict()
    sets = [f"{k}={v}" for k, v in params.as_dict().items() if k not in NOT_IN_KEY and defaults[k] != v]
    argv = [sys.executable, "-m", "stickslip.app.cli", "continue", "--json", "--progress", "--sweeps", "0",
            "--law", law, "--start", START]  # fmt: skip
    return [*argv, "--v", f"{v_range[0]:g}:{v_range[1]:g}", *(a for s in sets for a in ("--set", s))]


@dataclass(frozen=True)
class Progress:
    """How far the child is: cycles reported, the last one's speed, when it started (monotonic s)."""

    started: float
    cycles: int = 0
    v: float | None = None

    def seen(self, line: str) -> Progress:
        """After one of `stickslip continue --progress`'s lines ("...: v = 1.2480, period ...")."""
        if " v = " not in line:
            return self
        try:
            v = float(line.split(" v = ", 1)[1].split(",", 1)[0])
        except ValueError:
            return self
        return Progress(self.started, self.cycles + 1, v)

    def text(self, d: Display, now: float | None = None) -> str:
        """The tab's line while the diagram is computed."""
        took = (time.monotonic() if now is None else now) - self.started
        if self.cycles == 0:
            return (
                f"compiling its kernels and finding the first cycle at the page's priority ({took:.0f} s so "
                "far; from a cold numba cache this takes minutes)"
            )
        return (
            f"{self.cycles} cycles so far, now at v = {d.speed(self.v or 0.0):.4g} {d.v_unit} (the branch "
            f"runs from the Hopf speed up to the fold and back down to {d.speed(V_RANGE[0]):.3g}), at the "
            f"lowest CPU priority; {took:.0f} s so far"
        )


class DiagramSource(KeyedWorker[Params, str, Diagram]):
    """The diagram for the requested parameters: loaded, or computed by a niced child process."""

    #: Reported on the page: an unreadable file, a bad diagram, a failed child.
    ERRORS = (OSError, ValueError, KeyError, RuntimeError)

    def __init__(self, saved: Path | None = None, cache_dir: Path | None = CACHE_DIR) -> None:
        self.saved, self.cache_dir = saved, cache_dir
        self.computing = False
        self.progress: Progress | None = None  # while a child computes
        self._child: subprocess.Popen[str] | None = None
        super().__init__("bifurcation")
        atexit.register(self.stop)

    def key(self, params: Params) -> str:
        return "saved" if self.saved is not None else diagram_key(params)

    def changed(self) -> None:
        if self._child is not None:  # parameters changed: that diagram is no longer wanted
            self._child.kill()

    def stop(self) -> None:
        with self._lock:
            if self._child is not None and self._child.poll() is None:
                self._child.kill()

    def failed(self, exc: Exception) -> None:
        self.error, self.computing = str(exc), False  # the last diagram stays (for its own key)

    def finished(self, key: str, result: Diagram | None) -> None:
        self.computing = False
        super().finished(key, result)

    def compute(self, key: str, params: Params) -> Diagram | None:
        if self.saved is not None:
            return load_diagram(self.saved)
        cached = self.cache_dir / f"{key}.json" if self.cache_dir is not None else None
        if cached is not None and cached.exists():
            return load_diagram(cached)
        with self._lock:
            self.computing, self.error = True, None
            if key != self._wanted:
                return None
            self._child = subprocess.Popen(
                continue_command(params), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                env={**os.environ, "RERUN_ANALYTICS": "0"},
            )  # fmt: skip
            child = self._child
            self.progress = Progress(time.monotonic())
        out, err = self._follow(child)
        with self._lock:
            self._child, self.progress = None, None
        if child.returncode != 0:
            if child.returncode < 0:  # killed: the parameters changed, or the page is closing
                return None
            lines = [line for line in err if line.strip() and " v = " not in line]
            raise RuntimeError(
                lines[-1].strip() if lines else f"stickslip continue exited with {child.returncode}"
            )
        diagram = parse_diagram(out, "stickslip continue --json")
        if cached is not None:
            cached.parent.mkdir(parents=True, exist_ok=True)
            tmp = cached.with_name(f".{cached.name}.writing")
            tmp.write_text(out)
            os.replace(tmp, cached)
        return diagram

    def _follow(self, child: subprocess.Popen[str]) -> tuple[str, list[str]]:
        """The child's stdout (the JSON, read beside) and its stderr lines, read as they come: each
        cycle moves `progress`; the first lowers the child to `NICE` (its kernels are compiled)."""
        assert child.stdout is not None and child.stderr is not None
        out: list[str] = []
        reader = threading.Thread(target=lambda: out.append(child.stdout.read()), daemon=True)  # type: ignore[union-attr]
        reader.start()
        err: list[str] = []
        for line in child.stderr:
            err = [*err[-50:], line]
            with self._lock:
                if self.progress is None:
                    continue
                before, self.progress = self.progress.cycles, self.progress.seen(line)
                lowered = before == 0 and self.progress.cycles == 1
            if lowered:
                try:
                    os.setpriority(os.PRIO_PROCESS, child.pid, NICE)
                except OSError:  # gone already, or not permitted: it just stays at the page's priority
                    pass
        child.wait()
        reader.join()
        return (out[0] if out else ""), err


def runs_of(b: Branch) -> list[list[int]]:
    """The branch's point indices cut where v turns back (uPlot needs x increasing)."""
    return b.monotone_runs()


def branch_series(d: Diagram) -> tuple[np.ndarray, np.ndarray, list[bool]]:
    """(v, curves, stable): every branch's x1 max and min as columns on the union of their speeds,
    interpolated within each monotone run of a branch and NaN outside it."""
    pieces = []
    for b in d.branches:
        for idx in runs_of(b):
            if len(idx) < 2:
                continue
            v = np.array([b.points[i].v for i in idx])
            order = np.argsort(v)
            for key in ("x1_max", "x1_min"):
                x = np.array([getattr(b.points[i], key) for i in idx])
                pieces.append((v[order], x[order], b.stable))
    if not pieces:
        return np.zeros(0), np.zeros((0, 0)), []
    grid = np.unique(np.concatenate([p[0] for p in pieces]))
    curves = np.full((len(grid), len(pieces)), np.nan)
    for j, (v, x, _) in enumerate(pieces):
        inside = (grid >= v[0]) & (grid <= v[-1])
        curves[inside, j] = np.interp(grid[inside], v, x)
    return grid, curves, [p[2] for p in pieces]


def where_text(d: Diagram, v: float, speed: str) -> str:
    """Where v lies against the Hopf speed and the fold, in an engineer's words."""
    hopf, fold = d.hopf_speed, d.fold_speed
    if hopf is None:
        return "no Hopf speed found in this range"
    if v < hopf:
        return f"below the Hopf speed {speed}: steady sliding is unstable, stick-slip grows"
    if fold is None or v <= fold:
        top = "the top of the range" if fold is None else "the fold"
        return (
            f"in the hysteresis band (Hopf to {top}): steady sliding and stick-slip are both stable; "
            "which one runs depends on the history"
        )
    return "above the fold: no stick-slip cycle exists, the pads settle to steady sliding"


class BifurcationTab:
    """The tab's text and its chart (made inside the tab by app/live/panels/layout.py)."""

    def __init__(self, server: viser.ViserServer, source: DiagramSource | None = None) -> None:
        self.server = server
        self.source = source or DiagramSource()
        self._drawn: tuple | None = None
        self.md = server.gui.add_markdown("*Bifurcation diagram: waiting for the simulation to start ...*")
        self.chart = server.gui.add_uplot(
            (np.zeros(2), np.zeros(2)), (uplot.Series(label="v"), uplot.Series(label="…")), height=330
        )
        self.chart.visible = False  # no empty axes while there is nothing to draw

    def draw(self, snap: Snapshot, d: Display) -> None:
        if getattr(snap, "phase", "running") != "running" or not self.server.get_clients():
            return  # nothing starts before the simulation runs and someone looks at the page
        self.source.request(snap.params)
        diagram = self.source.latest()
        if diagram is None:
            why, progress = self.source.error, self.source.progress
            self.md.content = (
                f"**Bifurcation diagram failed:** {html.escape(why)}"
                if why
                else "*Bifurcation diagram: computing the continuation of the cycles in the background "
                "(`stickslip continue`; cached for the next start)"
                + (f": {html.escape(progress.text(d))}" if progress is not None else "")
                + " ...*"
            )
            return
        v_now = snap["v"]
        key = (id(diagram), round(v_now, 3), d.system)
        if key == self._drawn:
            return
        self._drawn = key
        self._draw(diagram, v_now, d, snap.params)

    def _draw(self, diagram: Diagram, v_now: float, d: Display, params: Params) -> None:
        def sp(v: float | None) -> str:
            return "—" if v is None else f"{d.speed(v):.4g}"

        hopf, graze, fold = diagram.hopf_speed, diagram.grazing_speed, diagram.fold_speed
        self.md.content = (
            f"**now v = {d.speed(v_now):.4g} {d.v_unit}**: {where_text(diagram, v_now, sp(hopf))}. "
            f"Hopf {sp(hopf)}, grazing {sp(graze)}, fold {sp(fold)} ({d.v_unit}). "
            "x1's max and min over a cycle: solid blue stable, dashed orange unstable; "
            "black line: now, red: Hopf, green: grazing, purple: fold. "
            f"{law_text(diagram, params)}"
        )
        v, curves, stable = branch_series(diagram)
        if not len(v):
            self.md.content += " (no branch points)"
            return
        vs, ys = d.speed(v), d.x(curves)
        fin = ys[np.isfinite(ys)]
        span = (float(fin.min()), float(fin.max())) if fin.size else (-1.0, 1.0)
        marks = [float(d.speed(v_now)), sp_or_none(d, hopf), sp_or_none(d, graze), sp_or_none(d, fold)]
        xs, cols = marked_columns(vs, ys, marks, span)
        series = [
            uplot.Series(
                label=("stable" if s else "unstable") + (" max" if j % 2 == 0 else " min"),
                stroke=STABLE_COLOUR if s else UNSTABLE_COLOUR, width=2.0 if s else 1.5,
                dash=() if s else (6.0, 4.0),
            )
            for j, s in enumerate(stable)
        ]  # fmt: skip
        series += [
            uplot.Series(label="now", stroke=NOW_COLOUR, width=2.0),
            uplot.Series(label="Hopf", stroke=HOPF_COLOUR, width=1.5, dash=(3.0, 3.0)),
            uplot.Series(label="grazing", stroke=GRAZING_COLOUR, width=2.0, dash=(2.0, 3.0)),
            uplot.Series(label="fold", stroke=FOLD_COLOUR, width=2.0, dash=(3.0, 3.0)),
        ]
        pad = 0.05 * (span[1] - span[0] or 1.0)
        x_pad = 0.03 * (float(xs[-1] - xs[0]) or 1.0)  # the fold's line sits at the branches' end
        with self.server.atomic():
            self.chart.visible = True
            self.chart.series = (uplot.Series(label="v"), *series)
            self.chart.title = "cycles continued in v: x1 max and min"
            self.chart.axes = (
                uplot.Axis(label=f"v ({d.v_unit})", labelSize=18, size=30),
                uplot.Axis(label=f"x1 max / min ({d.x_label})", labelSize=18, size=60),
            )
            self.chart.legend = uplot.Legend(show=False)
            self.chart.cursor = uplot.Cursor(show=False)
            self.chart.scales = {
                "x": uplot.Scale(time=False, range=(float(xs[0]) - x_pad, float(xs[-1]) + x_pad)),
                "y": uplot.Scale(range=(span[0] - pad, span[1] + pad)),
            }
            self.chart.data = (xs, *cols)


def law_text(diagram: Diagram, params: Params) -> str:
    """Which friction law the cycles were continued with, and whether the page runs another."""
    laws = sorted({b.law for b in diagram.branches})
    if not laws:
        return ""
    width = f" (ε = {params.eps:g})"
    names = " and ".join(f"the {law} law" + (width if law == "tanh" else "") for law in laws)
    other = params.friction not in laws
    return f"Cycles of {names}" + (
        f"; this page runs the {params.friction} law (docs/continuation.md compares them)." if other else "."
    )


def sp_or_none(d: Display, v: float | None) -> float | None:
    return None if v is None else float(d.speed(v))


def marked_columns(
    vs: np.ndarray, ys: np.ndarray, marks: list[float | None], span: tuple[float, float]
) -> tuple[np.ndarray, list[np.ndarray]]:
    """The chart's x and columns: the curves, then one vertical line per mark. The grid is first
    widened (NaN rows) to every mark outside the branches: v now anywhere, and the fold, which
    `refine` puts between the last two points of a branch, up to ~1e-5 beyond the last point
    (a line that `with_markers` would leave out)."""
    outside = sorted({m for m in marks if m is not None and not vs[0] <= m <= vs[-1]})
    if outside:
        vs = np.concatenate([vs, outside])
        ys = np.vstack([ys, np.full((len(outside), ys.shape[1]), np.nan)])
        order = np.argsort(vs, kind="stable")
        vs, ys = vs[order], ys[order]
    return with_markers(vs, ys, marks, span)


__all__ = [
    "CACHE_DIR", "BifurcationTab", "DiagramSource", "Progress", "branch_series", "diagram_key", "law_text",
    "marked_columns", "where_text",
]  # fmt: skip
