"""`stickslip continue`, the app side: the options refused at the boundary, the JSON object, the
figure and the recording (written and read back from disk with rerun-sdk).

The drawing, JSON and recording tests take a small diagram built by hand (`hand_built_diagram`:
test data for the outputs, in the shape of a subcritical Hopf bifurcation, not a model result);
the end-to-end test at the bottom runs the real continuation."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from stickslip.app import cli
from stickslip.app.continuation.outputs import json_summary
from stickslip.app.continuation.run import Run, Task
from stickslip.model.cycles.continuation.diagram import Branch, CyclePoint, Diagram
from stickslip.model.description.params import Params
from stickslip.model.integration.tolerances import SHOOTING_RTOL
from stickslip.model.systems.layout import CH, N_CH
from tests.helpers import FOLD, HOPF, cycle_point, hand_built_diagram


def hand_built_run(laws=("tanh",), values=(None,), key=None) -> Run:
    tasks, diagrams = [], []
    for i, val in enumerate(values):
        params = Params() if val is None else Params({key: val})
        for law in laws:
            tasks.append(Task(params, law, val, 0.5, 3.0, "both", 200))
            diagrams.append(hand_built_diagram(law, shift=0.1 * i))
    return Run(Params(), tuple(tasks), tuple(diagrams), key, None)


# --- the boundary ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--v", "3:1"], "--v 3:1: must be LO:HI with 0.05 <= LO < HI <= 50"),
        (["--v", "0.0001:0.0002"], "--v 0.0001:0.0002: must be LO:HI with 0.05 <= LO"),  # was a traceback
        (["--v", "0.049:3"], "--v 0.049:3: must be LO:HI with 0.05 <= LO"),
        (["--v", "fast"], "--v 'fast' is malformed: use LO:HI"),
        (["--max-points", "0"], "--max-points 0: must be in [2, 10,000]"),
        (["--max-points", "1"], "--max-points 1: must be in [2, 10,000]"),  # was refused only later
        (
            ["--executor", "dask", "--scheduler", "not a url"],
            "--scheduler 'not a url': must be",
        ),  # was a traceback
        (["--executor", "dask", "--scheduler", "127.0.0.1:8786"], "--scheduler '127.0.0.1:8786': must be"),
        (["--executor", "dask", "--scheduler", "tcp://127.0.0.1"], "--scheduler 'tcp://127.0.0.1': must be"),
        (
            ["--executor", "dask", "--scheduler", "tcp://127.0.0.1:99999"],
            "--scheduler 'tcp://127.0.0.1:99999': must be",
        ),
        (["--sweeps", "-1"], "--sweeps -1: must be in [0, 10,000]"),
        (["--nice", "20"], "--nice 20: must be in [0, 19]"),
        (["--param", "delta"], "--param 'delta' is malformed: use KEY=START:STOP:N"),
        (["--param", "v=1:2:3"], "--param v: cannot be varied here"),
        (["--param", "delta=-1:2:3"], "delta must be in [0, inf)"),
        (["--param", "delta=10:12:0"], "--param delta '10:12:0': N must be in [1,"),
        (["--png", "d.jpg"], "--png d.jpg: the file must end in .png"),
        (["--out", "d.txt"], "--out d.txt: the file must end in .rrd"),
        (["--executor", "serial", "--workers", "2"], "--workers needs --executor dask"),
        (["--workers", "0", "--param", "delta=10:12:2"], "--workers 0: must be in [1,"),
        (
            ["--integrator", "dop853", "--rtol", "1e-8"],
            "--rtol 1e-08: must be in [1e-14, 1e-12] for continue",
        ),
        (["--integrator", "dopri5", "--atol", "-1"], "--atol -1: must be in (0, 1]"),
        (["--atol", "1e-12"], "--atol: only with --integrator dopri5 or dop853"),
        (["--integrator", "dop853", "--set", "model=fd"], "model=fd: continue shoots on the reduced model"),
        (["--integrator", "rk4", "--set", "model=fd"], "model=fd: continue shoots on the reduced model only"),
        (["--set", "model=fd"], "model=fd: continue shoots on the reduced model only"),  # ran the reduced one
        (["--law", "stick", "--set", "model=fd"], "model=fd: continue shoots on the reduced model only"),
        (["--json", "d.txt"], "--json d.txt: the file must end in .json"),
        (["--json", "/proc/d.json"], "--json /proc/d.json"),
    ],
)
def test_bad_options_end_in_one_line_naming_the_flag(argv, fragment, capsys) -> None:
    assert cli.main(["continue", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("stickslip continue: error: ") and fragment in err, err
    assert err.count("\n") == 1 and "Traceback" not in err


# --- the outputs, on the hand-built diagram --------------------------------------------------------
def test_json_is_the_issues_schema_and_reads_back() -> None:
    run = hand_built_run()
    out = json.loads(json.dumps(json_summary(run), allow_nan=False))
    assert {"hopf_speed", "grazing_speed", "fold_speed", "branches"} <= set(out)
    assert out["hopf_speed"] == HOPF and out["fold_speed"] == FOLD
    assert out["hysteresis_width"] == pytest.approx(FOLD - HOPF)
    assert out["linear_critical_speed"] == pytest.approx(1.2476, abs=1e-3)
    b = out["branches"][0]
    assert b["stable"] is False
    keys = {"v", "period", "x1_min", "x1_max", "stick_fraction", "multipliers", "residual"}
    assert keys <= set(b["points"][0])
    assert len(b["points"][0]["multipliers"]) == 5 and b["points"][0]["multipliers"][0] == [1.0, 0.0]
    back = Diagram.from_json(out)
    assert back.branches[1].points[-1].v == pytest.approx(0.6) and back.branches[1].stable


def test_json_of_a_parameter_study_lists_the_widths() -> None:
    run = hand_built_run(laws=("tanh", "stick"), values=(12.0, 14.0), key="delta")
    out = json_summary(run)
    assert len(out["diagrams"]) == 4
    assert out["param"]["key"] == "delta" and out["param"]["values"] == [12.0, 14.0]
    assert out["param"]["hysteresis_width"]["tanh"] == pytest.approx([FOLD - HOPF, FOLD + 0.1 - HOPF])


def test_a_missing_fold_has_no_width_and_nan_becomes_null() -> None:
    d = hand_built_diagram()
    no_fold = Diagram(d.hopf_speed, None, None, d.branches)
    assert no_fold.hysteresis_width is None
    run = Run(Params(), hand_built_run().tasks, (no_fold,))
    text = json.dumps(json_summary(run), allow_nan=False)  # strict JSON: no NaN anywhere
    assert json.loads(text)["fold_speed"] is None


def test_monotone_runs_cut_a_branch_where_v_turns() -> None:
    pts = tuple(cycle_point(v, 0.01, True) for v in (1.0, 1.2, 1.4, 1.3, 1.1))
    assert Branch(True, pts).monotone_runs() == [[0, 1, 2], [2, 3, 4]]


def test_png_of_one_and_of_a_parameter_study(tmp_path) -> None:
    from matplotlib import image

    from stickslip.app.continuation.outputs import draw_png

    draw_png(hand_built_run(), tmp_path / "one.png")
    draw_png(
        hand_built_run(laws=("tanh", "stick"), values=(12.0, 14.0, 16.0), key="delta"), tmp_path / "p.png"
    )
    one, two = image.imread(tmp_path / "one.png"), image.imread(tmp_path / "p.png")
    assert one.shape[1] < two.shape[1]  # the width panel beside the diagram
    # the branches' colour (tab:blue) is drawn
    blue = np.all(np.abs(one[..., :3] - np.array([31, 119, 180]) / 255) < 0.08, axis=2)
    assert blue.sum() > 500


def _trace(point: CyclePoint, samples: int = 50) -> np.ndarray:
    """Test data: one period of a sine between the point's x1 min and max, in the trace layout."""
    t = np.linspace(0.0, point.period, samples)
    rows = np.zeros((samples, N_CH))
    rows[:, CH["t"]] = 10.0 + t
    mid, amp = 0.5 * (point.x1_max + point.x1_min), 0.5 * (point.x1_max - point.x1_min)
    rows[:, CH["x_u"]] = mid + amp * np.sin(2 * np.pi * t / point.period)
    rows[:, CH["xd_u"]] = amp * 2 * np.pi / point.period * np.cos(2 * np.pi * t / point.period)
    return rows


def test_recording_holds_the_branches_special_points_and_cycles(tmp_path) -> None:
    from rerun.chunk import RrdReader

    from stickslip.app.continuation.rrd import selected, write_recording

    run = hand_built_run()
    d = run.diagrams[0]
    traces = {(0, bi, pi): _trace(b.points[pi]) for bi, b in enumerate(d.branches) for pi in selected(b)}
    path = tmp_path / "c.rrd"
    write_recording(run, path, traces)
    chunks = RrdReader(path).stream().to_chunks()
    entities = {c.entity_path for c in chunks}
    expected = (
        "/diagram/tanh/b0-hopf-unstable/max",
        "/diagram/tanh/b1-hopf-stable/min",
        "/diagram/tanh/special",
        "/diagram/critical",
        "/continuation/tanh/b1-hopf-stable/period",
        "/cycles/x1/tanh/b0-hopf-unstable/p0",
        "/cycles/phase/tanh/b1-hopf-stable/p8",
    )
    for e in expected:
        assert e in entities, (e, sorted(entities))
    assert len(selected(d.branches[1])) == 3

    def column(entity: str) -> np.ndarray:
        return _scalars(chunks, entity)

    np.testing.assert_allclose(
        column("/continuation/tanh/b1-hopf-stable/x1_max"), [p.x1_max for p in d.branches[1].points]
    )
    np.testing.assert_allclose(
        column("/continuation/tanh/b0-hopf-unstable/v"), [p.v for p in d.branches[0].points]
    )
    x1 = _strip(chunks, "/cycles/x1/tanh/b1-hopf-stable/p0")[:, 1]
    assert x1.max() == pytest.approx(d.branches[1].points[0].x1_max, rel=1e-3)
    special = _strip(chunks, "/diagram/tanh/b1-hopf-stable/max")
    np.testing.assert_allclose(special[:, 1], [10 * p.x1_max for p in d.branches[1].points])
    assert RrdReader(path).blueprints()


# --- end to end, the real continuation ---------------------------------------------------------------
def _strip(chunks, entity: str) -> np.ndarray:
    """The (n, 2) points of a static LineStrips2D entity."""
    import pyarrow as pa

    for c in chunks:
        if c.entity_path == entity:
            batch = c.to_record_batch()
            name = next(n for n in batch.schema.names if n.endswith("LineStrips2D:strips"))
            return np.array(pa.array(batch.column(name)).to_pylist()[0][0], dtype=float)
    raise KeyError(entity)


def _scalars(chunks, entity: str) -> np.ndarray:
    import pyarrow as pa

    for c in chunks:
        if c.entity_path == entity:
            batch = c.to_record_batch()
            name = next(n for n in batch.schema.names if n.endswith("Scalars:scalars"))
            return np.concatenate(pa.array(batch.column(name)).to_pylist()).astype(float)
    raise KeyError(entity)


@pytest.mark.slow
def test_continue_end_to_end_json_png_and_recording(tmp_path, capsys) -> None:
    """The command on the real model: the issue's JSON with converged points, the Hopf speed of
    `stickslip eig`, the overlaid up sweep ending below the fold, and a recording whose cycles are
    the points' own orbits (their x1 max and min), read back from disk."""
    from matplotlib import image
    from rerun.chunk import RrdReader

    from stickslip.app.continuation.rrd import selected
    from stickslip.model.analysis import stability

    png, rrd = tmp_path / "d.png", tmp_path / "d.rrd"
    argv = ["continue", "--start", "hopf", "--max-points", "60", "--sweeps", "11", "--json",
            "--png", str(png), "--out", str(rrd)]  # fmt: skip
    assert cli.main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    v_c = stability.critical_speed(Params())
    assert out["hopf_speed"] == pytest.approx(v_c, abs=1e-3)
    assert out["linear_critical_speed"] == pytest.approx(v_c)
    assert out["fold_speed"] > out["hopf_speed"] and out["hysteresis_width"] > 0.3
    points = [p for b in out["branches"] for p in b["points"]]
    assert points and all(p["residual"] < 1e-8 for p in points if p["converged"])
    assert {b["stable"] for b in out["branches"]} == {True, False}
    up = out["sweeps"]["up"]  # 11 speeds over 0.5..3: a grid step of 0.25
    assert out["hopf_speed"] < up <= out["fold_speed"] + 0.25
    assert image.imread(png).shape[0] > 500

    chunks = RrdReader(rrd).stream().to_chunks()
    d = Diagram.from_json(out)
    from stickslip.app.continuation.rrd import branch_name

    for bi, b in enumerate(d.branches):
        for pi in selected(b):
            x1 = _strip(chunks, f"/cycles/x1/tanh/{branch_name(bi, b)}/p{pi}")[:, 1]
            span = b.points[pi].x1_max - b.points[pi].x1_min
            assert x1.max() == pytest.approx(b.points[pi].x1_max, abs=0.02 * span)
            assert x1.min() == pytest.approx(b.points[pi].x1_min, abs=0.02 * span)
        v = _scalars(chunks, f"/continuation/tanh/{branch_name(bi, b)}/v")
        np.testing.assert_allclose(v, [p.v for p in b.points])


@pytest.mark.slow
def test_param_study_on_dask_equals_serial(tmp_path, capsys) -> None:
    """--param: one continuation per value as Dask tasks on a real local cluster, the same numbers as
    in this process, and a width for every value."""
    common = ["continue", "--param", "delta=13:16:2", "--start", "hopf", "--max-points", "40",
              "--sweeps", "0", "--json"]  # fmt: skip
    assert cli.main([*common, "--workers", "2", "--png", str(tmp_path / "p.png")]) == 0
    on_dask = json.loads(capsys.readouterr().out)
    assert cli.main([*common, "--executor", "serial"]) == 0
    serial = json.loads(capsys.readouterr().out)
    assert on_dask["param"]["values"] == [13.0, 16.0]
    widths = on_dask["param"]["hysteresis_width"]["tanh"]
    assert widths == serial["param"]["hysteresis_width"]["tanh"] and all(
        w is not None and w > 0 for w in widths
    )
    for a, b in zip(on_dask["diagrams"], serial["diagrams"], strict=True):
        assert a["hopf_speed"] == b["hopf_speed"] and a["fold_speed"] == b["fold_speed"]
    v_c = [d["linear_critical_speed"] for d in on_dask["diagrams"]]
    assert v_c[0] < v_c[1]  # more preload, higher critical speed (docs/sweeps.md's 2-D map)
    assert (tmp_path / "p.png").stat().st_size > 10_000


@pytest.mark.slow
def test_sigterm_mid_continuation_writes_nothing_and_exits_143(tmp_path) -> None:
    """SIGTERM once the first point is reported: one line, exit 143, no figure and no recording
    (half a diagram would look complete)."""
    import os
    import signal
    import subprocess
    import sys
    from pathlib import Path

    exe = Path(sys.executable).parent / "stickslip"
    png, rrd = tmp_path / "d.png", tmp_path / "d.rrd"
    proc = subprocess.Popen(
        [str(exe), "continue", "--progress", "--png", str(png), "--out", str(rrd)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ, "RERUN_ANALYTICS": "0"},
    )  # fmt: skip
    assert proc.stderr is not None
    first = proc.stderr.readline()  # the first point: the command has taken SIGTERM over
    assert first.startswith("stickslip continue: tanh: v = "), first
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert (
        err.strip().splitlines()[-1]
        == "stickslip continue: stopped by SIGTERM; outputs not yet written are absent"
    )
    assert "Traceback" not in err
    assert not png.exists() and not rrd.exists() and not list(tmp_path.glob(".*writing*"))


def _descendants(pid: int) -> set[int]:
    """Every process below ``pid`` (from /proc's children lists)."""
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        for task in Path(f"/proc/{p}/task").glob("*"):
            try:
                kids = {int(c) for c in (task / "children").read_text().split()}
            except OSError:
                continue
            todo += list(kids - out)
            out |= kids
    return out


@pytest.mark.slow
def test_sigterm_mid_dask_continuation_is_one_line(tmp_path) -> None:
    """SIGTERM while a local cluster runs the --param continuations: the one line and 143, and none of
    Dask's "Task exception was never retrieved" tracebacks (Client.gather interrupted printed one per
    task: 4 with delta=13:16:4)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    exe = Path(sys.executable).parent / "stickslip"
    argv = [str(exe), "continue", "--param", "delta=13:16:4", "--workers", "2", "--sweeps", "0",
            "--start", "hopf", "--max-points", "200", "--png", str(tmp_path / "d.png")]  # fmt: skip
    proc = subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "RERUN_ANALYTICS": "0"},
    )  # fmt: skip
    deadline = time.monotonic() + 300
    while len(_descendants(proc.pid)) < 2 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)  # the two workers are up: the tasks are handed out next
    time.sleep(5.0)
    assert proc.poll() is None, "finished before the signal: make the work longer"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert err.strip() == "stickslip continue: stopped by SIGTERM; outputs not yet written are absent", err
    assert not (tmp_path / "d.png").exists()


def test_json_file_and_the_event_driven_flow(tmp_path, capsys) -> None:
    """``continue --json FILE`` writes the diagram there (stdout keeps the text summary, naming the
    file), and ``--integrator dop853`` shoots on the event-driven flow: the tanh law's Hopf, grazing
    and fold agree with the RK4 map's (docs/continuation.md: 1.2475, 2.0951, 2.1131) to RK4's error,
    every point closes to < 1e-8, and the meta says which flow was shot."""
    path = tmp_path / "d.json"
    argv = ["continue", "--start", "hopf", "--sweeps", "0", "--max-points", "60", "--integrator", "dop853",
            "--json", str(path)]  # fmt: skip
    assert cli.main(argv) == 0
    out = capsys.readouterr().out
    assert f"--json: {path}" in out and not out.lstrip().startswith("{")
    d = json.loads(path.read_text())
    assert d["meta"]["integrator"] == "dop853" and d["meta"]["rtol"] == SHOOTING_RTOL
    assert d["hopf_speed"] == pytest.approx(1.2475, abs=5e-5)
    assert d["grazing_speed"] == pytest.approx(2.0951, abs=5e-5)
    assert d["fold_speed"] == pytest.approx(2.1131, abs=5e-5)
    points = [p for b in d["branches"] for p in b["points"]]
    assert len(points) > 20 and all(p["residual"] < 1e-8 and p["monodromy"] == "located" for p in points)
