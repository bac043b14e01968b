"""The Rerun recording of `stickslip continue`: the branches, the special points and cycles on them.

Entity tree (docs/continuation.md; ``TAG`` is the law, with ``/KEY=VALUE`` under ``--param``, and
``B`` a branch's number, start and stability, e.g. ``b0-hopf-unstable``):

* ``diagram/TAG/B/max``, ``diagram/TAG/B/min``: the branch in the (v, 10 x1) plane (static line
  strips; x1 is scaled by `X1_SCALE` for the 2-D view's equal axes); ``diagram/TAG/special``: the
  Hopf, grazing and fold points, labelled; ``diagram/critical``: the linear critical speed;
  ``diagram/sweeps/down``, ``diagram/sweeps/up``: the sweeps' Fig. 8 points (also ×10).
* ``continuation/TAG/B/QUANTITY`` along the timeline ``branch_point`` (the point's index on its
  branch): ``v``, ``x1_max``, ``x1_min``, ``period``, ``max_modulus`` (largest non-trivial |mu|),
  ``stick_fraction``, ``residual``.
* ``cycles/x1/TAG/B/pK`` (x1 against t over one period) and ``cycles/phase/TAG/B/pK`` (x1 against
  (dx1/dt) / omega_x, as a run's phase portrait), static line strips: the orbit at a few points per
  branch (`CYCLES_PER_BRANCH`), from `continuation.cycles.cycle_trace`. Static, so the one timeline
  is ``branch_point`` and every view shows something when the file opens.

Everything is sent as columns or static data; the file is written whole (`stickslip.app.paths.whole`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from stickslip.app.continuation.outputs import json_summary, linear_critical
from stickslip.app.paths import whole
from stickslip.app.sweep.outputs import COLORS, _samples
from stickslip.model.analysis.stability import pad_frequencies_hz
from stickslip.model.cycles.continuation.cycles import cycle_trace
from stickslip.model.systems.layout import CH

if TYPE_CHECKING:
    from stickslip.app.continuation.run import Run, Task
    from stickslip.model.cycles.continuation.diagram import Branch, CyclePoint

APP_ID = "stickslip-continue"
POINT_TIMELINE = "branch_point"
#: The diagram's x1 is drawn ×X1_SCALE: a 2-D view has equal axes, and v spans ~2.5 where x1 spans ~0.2.
X1_SCALE = 10.0
QUANTITIES = ("v", "x1_max", "x1_min", "period", "max_modulus", "stick_fraction", "residual")
#: Cycles recorded per branch (its ends and points spread between them), samples per cycle.
CYCLES_PER_BRANCH, CYCLE_SAMPLES = 3, 400
STABLE_RGB, UNSTABLE_RGB, SPECIAL_RGB = (31, 119, 180), (255, 127, 14), (20, 20, 20)
#: (task index, branch index, point index) -> one period of trace rows (layout.CHANNELS).
Traces = Mapping[tuple[int, int, int], np.ndarray]


def tag(run: Run, task: Task) -> str:
    return task.law if task.value is None else f"{task.law}/{run.param_key}={task.value:g}"


def branch_name(i: int, b: Branch) -> str:
    """``b3-simulation-unstable``: the branch's number, where it started and its stability."""
    return f"b{i}-{b.start}-{'stable' if b.stable else 'unstable'}"


def selected(b: Branch, n: int = CYCLES_PER_BRANCH) -> list[int]:
    """Indices of up to ``n`` converged points spread along the branch, its ends included."""
    ok = [i for i, p in enumerate(b.points) if p.converged]
    if len(ok) <= n:
        return ok
    return sorted({ok[round(k)] for k in np.linspace(0, len(ok) - 1, n)})


def cycle_traces(run: Run) -> dict[tuple[int, int, int], np.ndarray]:
    """The selected points' orbits (`continuation.cycles.cycle_trace`)."""

    out = {}
    for ti, (task, d) in enumerate(zip(run.tasks, run.diagrams, strict=True)):
        for bi, b in enumerate(d.branches):
            for pi in selected(b):
                out[(ti, bi, pi)] = cycle_trace(
                    task.params, b.points[pi], law=task.law, samples=CYCLE_SAMPLES,
                    integrator=task.integrator, rtol=task.rtol, atol=task.atol,
                )  # fmt: skip
    return out


def blueprint() -> Any:
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(
                origin="/diagram",
                name=f"bifurcation diagram: {X1_SCALE:g} x1 (max and min over a cycle) against v",
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="/continuation", name="along the branches (timeline branch_point)"),
                rrb.Spatial2DView(origin="/cycles/x1", name="x1 against t over one period"),
                rrb.Spatial2DView(origin="/cycles/phase", name="phase portraits: x1 vs (dx1/dt) / omega_x"),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def write_recording(run: Run, path: Path, traces: Traces | None = None) -> None:
    """The recording of ``run`` at ``path``; ``traces`` (default: computed) are the cycles drawn."""
    from stickslip.app.recording.sink import close_whole, save_whole  # noqa: I001 (first: it quiets Rerun's log)

    import rerun as rr

    if traces is None:
        traces = cycle_traces(run)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(APP_ID)
    with whole(path) as tmp:
        save_whole(rec, tmp, default_blueprint=blueprint())  # an OSError on a full disk, never a hang
        rec.send_property("params", rr.AnyValues(**run.base.as_dict()))  # type: ignore[arg-type]
        special = {k: v for k, v in json_summary(run).items() if k.endswith("_speed") or k == "param"}
        rec.send_property("continuation", rr.AnyValues(summary=json.dumps(special)))

        omega_x = 2 * np.pi * pad_frequencies_hz(run.base)["x"]  # the phase portrait's scale, as a run's
        for ti, (task, d) in enumerate(zip(run.tasks, run.diagrams, strict=True)):
            t = tag(run, task)
            for bi, b in enumerate(d.branches):
                _log_branch(rec, f"{t}/{branch_name(bi, b)}", b)
                for pi in selected(b):
                    if (ti, bi, pi) in traces:
                        _log_cycle(
                            rec, f"cycles/{t}/{branch_name(bi, b)}/p{pi}", traces[(ti, bi, pi)], omega_x
                        )
            marks = [(n, v) for n, v in (("Hopf", d.hopf_speed), ("grazing", d.grazing_speed),
                                         ("fold", d.fold_speed)) if v is not None]  # fmt: skip
            at = [(n, v, p) for n, v in marks if (p := d.nearest_point(v)) is not None]
            if at:
                xy = [[v, X1_SCALE * _end(p, n)] for n, v, p in at]
                rec.log(f"diagram/{t}/special", rr.Points2D(xy, radii=0.01, colors=[SPECIAL_RGB],
                        labels=[f"{n} v = {v:.3f}" for n, v, _ in at]), static=True)  # fmt: skip
        _log_context(rec, run, linear_critical(run.tasks[0].params))
        close_whole(rec, tmp)


def _end(p: CyclePoint, name: str) -> float:
    """Where a special point's label sits: grazing at x1's min, the others at its max (as the PNG)."""
    return p.x1_min if name == "grazing" else p.x1_max


def _log_branch(rec: Any, name: str, b: Branch) -> None:
    import rerun as rr

    if not b.points:
        return
    rgb = STABLE_RGB if b.stable else UNSTABLE_RGB
    v = np.array([p.v for p in b.points])
    for key in ("max", "min"):
        x = np.array([getattr(p, f"x1_{key}") for p in b.points])
        rec.log(
            f"diagram/{name}/{key}",
            rr.LineStrips2D([np.c_[v, X1_SCALE * x]], colors=[rgb], radii=0.004),
            static=True,
        )
    idx = [rr.TimeColumn(POINT_TIMELINE, sequence=np.arange(len(b.points)))]
    for q in QUANTITIES:
        col = np.array([getattr(p, q) for p in b.points], dtype=float)
        rec.send_columns(f"continuation/{name}/{q}", indexes=idx, columns=rr.Scalars.columns(scalars=col))


def _log_cycle(rec: Any, name: str, rows: np.ndarray, omega_x: float) -> None:
    import rerun as rr

    t = rows[:, CH["t"]] - rows[0, CH["t"]]
    x, xd = rows[:, CH["x_u"]], rows[:, CH["xd_u"]]
    rest = name.removeprefix("cycles/")  # TAG/B/pK: one subtree per view (entity filters end in /**)
    rec.log(f"cycles/x1/{rest}", rr.LineStrips2D([np.c_[t, x]], radii=0.001), static=True)
    rec.log(f"cycles/phase/{rest}", rr.LineStrips2D([np.c_[x, xd / omega_x]], radii=0.001), static=True)


def _log_context(rec: Any, run: Run, v_c: float | None) -> None:
    import rerun as rr

    xs = [x for d in run.diagrams for b in d.branches for p in b.points for x in (p.x1_min, p.x1_max)]
    lo, hi = (min(xs), max(xs)) if xs else (-0.1, 0.1)
    if v_c is not None:
        rec.log("diagram/critical", rr.LineStrips2D([[[v_c, X1_SCALE * lo], [v_c, X1_SCALE * hi]]],
                                                    colors=[(128, 128, 128)]),
                static=True)  # fmt: skip
    if run.sweeps is None:
        return

    for d in ("down", "up"):
        v, x = _sweep_points(run, d, _samples)
        rec.log(f"diagram/sweeps/{d}", rr.Points2D(np.c_[v, X1_SCALE * x], radii=0.008, colors=[COLORS[d]]),
                static=True)  # fmt: skip


def _sweep_points(run: Run, direction: str, samples: Any) -> Sequence[np.ndarray]:
    assert run.sweeps is not None
    parts = [samples(run.sweeps, direction, val) for val in run.sweeps.spec.values]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


__all__ = ["CYCLES_PER_BRANCH", "QUANTITIES", "blueprint", "cycle_traces", "selected", "write_recording"]
