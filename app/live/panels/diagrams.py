"""Where the Bifurcation tab's diagram comes from: a file, the cache, or `stickslip continue` in a child.

`DiagramSource` gets the diagram for the page's parameters without touching the simulation or the
render loop: from a saved diagram JSON (``live --diagram FILE.json``, read by `load_diagram`: bounded
and type-checked, `DiagramError` in one line), from the cache (`CACHE_DIR`/KEY.json, KEY a hash of the
parameters, the law, the start, the speed range and the model's sources: `diagram_key`), or else by
running ``stickslip continue --json --progress`` (`continue_command`) in a child process, started from a
worker thread (`worker.KeyedWorker`) once the simulation runs and a browser is connected (a headless
session or a benchmark computes nothing), and cached for the next start. The child compiles its
kernels and finds the first cycle at the page's priority (a cold numba cache, a fresh install: minutes
at the lowest priority beside the page, 12.5 min under load) and is lowered to the lowest (`NICE`) once
it reports its first cycle; meanwhile `Progress` says how far it is (cycles found, the speed reached,
seconds). The tab that draws it is bifurcation.py's.
"""

from __future__ import annotations

import atexit
import hashlib
import json
import os
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from stickslip.app.live.panels.display import Display
from stickslip.app.live.panels.worker import KeyedWorker
from stickslip.app.paths import input_problem, os_reason
from stickslip.model.cycles.continuation.diagram import Diagram
from stickslip.model.description.params import Params
from stickslip.model.jit import KERNELS

#: Where computed diagrams are kept, the law and the speeds the page continues.
CACHE_DIR = Path("recordings/continuation")
LAW, START, V_RANGE = "tanh", "hopf", (0.5, 3.0)
#: Parameters that do not change the diagram (the speed law, the run's length and start).
NOT_IN_KEY = ("v", "decel", "t_end", "init")
#: The progress line's seconds are counted in steps of this.
PROGRESS_STEP_S = 5.0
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
        # in steps of PROGRESS_STEP_S: the page's text (and the client's re-render) changes that rarely
        took = PROGRESS_STEP_S * (
            ((time.monotonic() if now is None else now) - self.started) // PROGRESS_STEP_S
        )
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


__all__ = [
    "BRANCH_FIELDS", "CACHE_DIR", "LAW", "MAX_DIAGRAM_BYTES", "NICE", "NOT_IN_KEY", "POINT_NUMBERS", "START",
    "V_RANGE", "DiagramError", "DiagramSource", "Progress", "continue_command", "diagram_key", "load_diagram",
    "parse_diagram",
]  # fmt: skip
