"""The outputs of `stickslip sweep`: the table, the figure, the Rerun recording and the summary.

Each takes a finished (or, for the table, a partial) `SweepResult`: `write_table` (csv or parquet,
rows marked ``partial`` after an interrupt), `draw_png` (Fig. 8's style: x1 where dx1/dt = 0 against
v; or the regime map of two parameters), `write_recording` (the diagram as Rerun entities),
`json_summary` and `print_summary` (what stdout shows). Every file is written under a temporary name
and renamed whole (`stickslip.app.paths.whole`), so an interrupted write leaves nothing that looks
complete. Heavy modules (pyarrow, matplotlib, rerun) are imported inside the functions.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from stickslip.app.paths import whole
from stickslip.model.analysis.regime import Regime

COLORS = {"down": (20, 20, 20), "up": (214, 39, 40), "independent": (31, 119, 180)}
#: The regime map's colour of each `Regime` (`analysis.regime.classify`), in this order.
REGIME_COLORS = {
    Regime.STEADY: "#d9ecff",
    Regime.DECAYING: "#a6d4ff",
    Regime.OSCILLATING: "#ffe9a8",
    Regime.STICK_SLIP: "#e34a33",
    Regime.BLOWUP: "#444444",
}
REGIME_CODE = {r: i for i, r in enumerate(REGIME_COLORS)}


def json_default(x: object) -> object:
    """`json.dumps`'s ``default``: non-finite floats as null, numbers as floats, the rest as text."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return float(x) if hasattr(x, "__float__") else str(x)


def _clean(x: object) -> object:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def json_summary(result) -> dict:
    """The --json object: linear critical speed, and per direction the highest stick-slip speed and points."""
    spec = result.spec
    out: dict[str, object] = {"linear_critical_speed": result.linear_critical.get(spec.values[0])}
    directions: dict[str, object] = {}
    for d in spec.directions:
        points = [{k: _clean(v) for k, v in row.items()} for row in result.rows() if row["direction"] == d]
        entry: dict[str, object] = {}
        if spec.param_key is None:
            top = result.max_stick_slip_speed(d)
            entry["max_stick_slip_speed"] = top
            v_c = result.linear_critical.get(None)
            if top is not None and v_c is not None:
                entry["stick_slip_above_linear_critical"] = top - v_c
        else:
            entry["max_stick_slip_speed"] = [result.max_stick_slip_speed(d, val) for val in spec.values]
        entry["points"] = points
        directions[d] = entry
    out["directions"] = directions
    if spec.param_key is not None:
        out["param"] = {
            "key": spec.param_key,
            "values": list(spec.values),
            "linear_critical_speed": [result.linear_critical.get(val) for val in spec.values],
        }
    out["run"] = {
        "integrator": spec.integrator,
        "rtol": spec.rtol if spec.adaptive else None,
        "atol": spec.atol if spec.adaptive else None,
        "dt": None if spec.adaptive else spec.base.dt,
        "executor": result.executor,
        "chunks": result.chunks,
        "wall_s": result.wall_s,
        "run_steps": spec.run_steps,
        "steps_per_point": spec.n_transient + spec.n_record,
    }
    return out


def print_summary(result, summary: dict) -> None:
    spec = result.spec
    v_c = summary["linear_critical_speed"]
    print(f"linear critical speed (eigenvalues): {v_c:.4f}" if v_c else "linear critical speed: none found")
    for d, entry in summary["directions"].items():
        top = entry["max_stick_slip_speed"]
        if spec.param_key is None:
            extra = f" ({entry['stick_slip_above_linear_critical']:+.3f} from linear)" if top and v_c else ""
            print(f"{d:12s} highest speed in stick-slip: {top if top is None else f'{top:.4f}'}{extra}")
        else:
            for val, t, lc in zip(spec.values, top, summary["param"]["linear_critical_speed"], strict=True):
                print(f"{d:12s} {spec.param_key}={val:g}: highest stick-slip speed {t}, linear {lc}")
    r = summary["run"]
    if spec.adaptive:
        print(
            f"{spec.n_points} points x {spec.t_transient + spec.t_record:g} time units "
            f"in {r['wall_s']:.1f} s "
            f"({spec.said()}, each point its own adaptive run; {r['executor']}, {r['chunks']} chunks)"
        )
    else:
        print(
            f"{spec.n_points} points x {r['steps_per_point']} steps in {r['wall_s']:.1f} s "
            f"({r['run_steps'] / r['wall_s'] / 1e6:.1f} M run-steps/s, {spec.said()} vector lanes, "
            f"{r['executor']}, {r['chunks']} chunks)"
        )
    if r.get("integrator_choice"):
        print(f"integrator: {spec.integrator}, {r['integrator_choice']}")


def write_table(result, path: Path) -> None:
    """The per-point table as csv or parquet (pyarrow)."""
    import pyarrow as pa

    rows = result.rows()
    if result.partial:  # a table cut short says so in every row (and in the parquet metadata)
        rows = [{**row, "partial": True} for row in rows]
    table = pa.Table.from_pylist(rows)
    if result.partial and not rows:  # nothing finished: the header alone, still marked
        table = pa.table({"direction": pa.array([], pa.string()), "partial": pa.array([], pa.bool_())})
    if result.partial:
        table = table.replace_schema_metadata({"stickslip.partial": "true"})
    path.parent.mkdir(parents=True, exist_ok=True)
    with whole(path) as tmp:
        if path.suffix == ".parquet":
            import pyarrow.parquet as pq

            pq.write_table(table, tmp)
        else:
            import pyarrow.csv as pcsv

            pcsv.write_csv(table, tmp)


#: A point's Fig. 8 samples (x1 where dx1/dt = 0, in time order) are settled where they recur in its
#: last `SETTLED_LAST` samples (the last cycles: every extremum of a limit cycle, the equilibrium's
#: last wiggles) to `SETTLED_TOL` of their spread; the rest are a transient on its way (a growing or
#: decaying oscillation: a column of points at its v, no attractor). The figures draw those apart.
SETTLED_LAST = 8
SETTLED_TOL = 0.01
TRANSIENT_STYLE: dict[str, Any] = {"color": "0.7", "marker": "|", "s": 6, "linewidths": 0.5}
TRANSIENT_LABEL = "transient (not settled; no attractor)"


def settled_mask(x: np.ndarray) -> np.ndarray:
    """Which of one point's Fig. 8 samples (time order) recur in its last `SETTLED_LAST` ones."""
    x = np.asarray(x, dtype=float)
    if len(x) <= SETTLED_LAST:
        return np.ones(len(x), dtype=bool)
    last = x[-SETTLED_LAST:]
    tol = SETTLED_TOL * max(float(np.ptp(last)), 1e-4)
    return np.abs(x[:, None] - last[None, :]).min(axis=1) <= tol


def _samples(result, direction: str, value=None, settled: bool | None = None):
    """(v, x1 at dx1/dt = 0) of a sweep's points: all samples, or only the settled ones
    (``settled=True``, `settled_mask`) or only the transients' (``settled=False``)."""
    pts = result.for_direction(direction, value)
    keep = [
        np.ones(len(p.fig8), dtype=bool) if settled is None else settled_mask(p.fig8) == settled for p in pts
    ]
    v = (
        np.concatenate([np.full(int(k.sum()), p.v) for p, k in zip(pts, keep, strict=True)])
        if pts
        else np.zeros(0)
    )
    x = (
        np.concatenate([np.asarray(p.fig8)[k] for p, k in zip(pts, keep, strict=True)])
        if pts
        else np.zeros(0)
    )
    return v, x


def draw_png(result, path: Path) -> None:
    """Fig. 8's style: x1 sampled where dx1/dt = 0 against v; or, for two parameters, the regime map."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    spec = result.spec
    path.parent.mkdir(parents=True, exist_ok=True)
    if spec.param_key is None:
        fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=150)
        transient = False
        for d in spec.directions:
            v, x = _samples(result, d, settled=False)  # below the settled samples, in grey
            if len(v):
                ax.scatter(v, x, zorder=1, label=None if transient else TRANSIENT_LABEL, **TRANSIENT_STYLE)
                transient = True
        for d in spec.directions:
            v, x = _samples(result, d, settled=True)
            c = np.array(COLORS[d]) / 255
            ax.scatter(
                v, x, s=1.5, color=c, zorder=2,
                label=f"{d} (max stick-slip v = {result.max_stick_slip_speed(d)})",
            )  # fmt: skip
        v_c = result.linear_critical.get(None)
        if v_c is not None:
            ax.axvline(v_c, color="0.5", ls="--", lw=1, label=f"linear critical speed {v_c:.3f}")
        ax.set_xlabel("v (dimensionless disc speed)")
        ax.set_ylabel("x1 = X1/L at dx1/dt = 0 (settled)")
        ax.set_title("Bifurcation of the pad's horizontal motion (Fig. 8)")
        ax.legend(fontsize=7, loc="best")
    else:
        n = len(spec.directions)
        fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 4.2), dpi=150, squeeze=False)
        speeds = np.array(sorted(set(spec.speeds)))
        vals = np.array(spec.values)
        for ax, d in zip(axes[0], spec.directions, strict=True):
            grid = np.full((len(vals), len(speeds)), np.nan)
            for p in result.points:
                if p.direction == d:
                    grid[list(vals).index(p.value), int(np.searchsorted(speeds, p.v))] = REGIME_CODE[p.regime]
            cmap = matplotlib.colors.ListedColormap(list(REGIME_COLORS.values()))
            vmax = len(REGIME_COLORS) - 0.5
            ax.pcolormesh(_edges(speeds), _edges(vals), grid, cmap=cmap, vmin=-0.5, vmax=vmax, shading="flat")
            lin = [result.linear_critical.get(val) for val in spec.values]
            ok = [i for i, x in enumerate(lin) if x is not None]
            ax.plot([lin[i] for i in ok], vals[ok], "k-", lw=1.5, label="linear critical speed")
            top = [result.max_stick_slip_speed(d, val) for val in spec.values]
            okt = [i for i, x in enumerate(top) if x is not None]
            ax.plot([top[i] for i in okt], vals[okt], "wo", mec="k", ms=4, label="highest stick-slip speed")
            ax.set_xlabel("v")
            ax.set_ylabel(spec.param_key)
            ax.set_title(
                f"{d}: steady (pale blue), decaying (blue), oscillating (yellow), stick-slip (red)",
                fontsize=8,
            )
            ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    with whole(path) as tmp:
        fig.savefig(tmp)
    plt.close(fig)


def _edges(centres):
    c = np.asarray(centres, dtype=float)
    if len(c) == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])


def write_recording(result, path: Path) -> None:
    """A Rerun recording: Fig. 8 samples as 2-D points, the critical speed, per-speed measures as columns."""
    from stickslip.app.recording.sink import close_whole, save_whole  # noqa: I001 (first: it quiets Rerun's log)

    import rerun as rr

    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream("stickslip-sweep")
    with whole(path) as tmp:
        save_whole(rec, tmp)  # never waits for good on a full disk (an OSError instead)
        _log_diagram(rec, result)
        close_whole(rec, tmp)


def _log_diagram(rec, result) -> None:
    """The diagram's entities into the open recording ``rec``."""
    import rerun as rr

    spec = result.spec
    rec.send_property("sweep", rr.AnyValues(direction=spec.direction, param=spec.param_key or ""))
    for d in spec.directions:
        for value in spec.values:
            tag = d if value is None else f"{d}/{spec.param_key}={value:g}"
            v, x = _samples(result, d, value)
            rec.log(f"fig8/{tag}", rr.Points2D(np.c_[v, x], radii=0.004, colors=[COLORS[d]]), static=True)
            pts = result.for_direction(d, value)
            if not pts:
                continue
            idx = [rr.TimeColumn("speed_step", sequence=np.arange(len(pts)))]
            for name in ("v", "amplitude", "stick_fraction", "dominant_hz"):
                col = np.array([getattr(p, name) for p in pts], dtype=float)
                rec.send_columns(
                    f"measures/{tag}/{name}", indexes=idx, columns=rr.Scalars.columns(scalars=col)
                )
    for value in spec.values:
        v_c = result.linear_critical.get(value)
        if v_c is not None:
            tag = "linear" if value is None else f"linear/{spec.param_key}={value:g}"
            x_lo = min((p.x_min for p in result.points if math.isfinite(p.x_min)), default=-0.1)
            x_hi = max((p.x_max for p in result.points if math.isfinite(p.x_max)), default=0.1)
            rec.log(f"critical/{tag}", rr.LineStrips2D([[[v_c, x_lo], [v_c, x_hi]]]), static=True)
