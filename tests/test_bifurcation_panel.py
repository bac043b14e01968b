"""The live page's Bifurcation tab off the browser: the diagram's key, the child command, loading a
saved or cached diagram on the worker thread, the series drawn and the words about v now.

The diagram is the hand-built test data of tests/test_continue.py (a subcritical Hopf shape)."""

from __future__ import annotations

import json
import sys
import time

import numpy as np
import pytest

from stickslip.app.live.panels.bifurcation import (
    DiagramSource,
    branch_series,
    continue_command,
    diagram_key,
    law_text,
    marked_columns,
    where_text,
)
from stickslip.model.description.params import Params
from tests.helpers import FOLD, HOPF, hand_built_diagram


def wait_for(source: DiagramSource, timeout: float = 10.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if (d := source.latest()) is not None or source.error:
            return d
        time.sleep(0.05)
    raise AssertionError("no diagram")


def test_the_key_follows_what_changes_the_diagram() -> None:
    base = Params()
    assert diagram_key(base) == diagram_key(base.with_(v=1.7, decel=-0.01, t_end=5.0))  # speed law, run
    assert diagram_key(base) != diagram_key(base.with_(delta=12.0))
    assert diagram_key(base) != diagram_key(base, law="stick")


def test_the_child_is_stickslip_continue_with_the_changed_values_reporting_progress() -> None:
    argv = continue_command(Params({"delta": 12.0, "v": 1.7}))
    assert argv[:3] == [sys.executable, "-m", "stickslip.app.cli"]  # started at the page's priority
    assert argv[3:6] == ["continue", "--json", "--progress"]  # a line per cycle: the tab's progress
    assert "--nice" not in argv  # lowered by the page after its first cycle, once every kernel is compiled
    assert "delta=12.0" in argv and not any(a.startswith("v=") for a in argv)


def test_progress_counts_the_childs_cycles_in_the_pages_units() -> None:
    """The lines of `stickslip continue --progress` (as app/continuation/cli.py prints them) move the
    tab's progress; others (warnings) do not."""
    from stickslip.app.live.panels.bifurcation import Progress
    from stickslip.app.live.panels.display import Display
    from stickslip.model.description.units import Units

    p = Progress(started=100.0)
    d = Display(Units.of(Params()))
    assert "compiling its kernels and finding the first cycle" in p.text(d, now=130.0) and "30 s" in p.text(
        d, now=130.0
    )
    for v in (1.2480, 1.2611):
        line = f"stickslip continue: tanh: v = {v:.4f}, period 0.3237, x1 in [-0.05, 0.06], unstable"
        p = p.seen(f"{line}, residual 1.0e-10\n")
    p = p.seen("stickslip continue: warning: something else\n").seen("v = not a number, ...")
    assert (p.cycles, p.v) == (2, 1.2611)
    assert p.text(d, now=160.0).startswith("2 cycles so far, now at v = 1.261 dimensionless")
    phys = p.text(Display(Units.of(Params()), "physical"), now=160.0)
    assert "m/s" in phys and "lowest CPU priority" in phys


@pytest.mark.parametrize(
    ("field", "value"), [("law", 5), ("law", None), ("law", [1]), ("start", 3.0), ("stable", "no")]
)
def test_a_branch_field_of_the_wrong_type_is_refused(tmp_path, field: str, value: object) -> None:
    """``"law": 5`` passed the diagram check and then killed the page's render thread (law_text sorts
    the laws); every branch field is type-checked when the file is read, in one line."""
    from stickslip.app.live.panels.bifurcation import DiagramError, load_diagram

    data = hand_built_diagram().to_json()
    data["branches"][0][field] = value
    bad = tmp_path / "d.json"
    bad.write_text(json.dumps(data))
    with pytest.raises(DiagramError, match=rf"branches\[0\]\.{field} must be") as err:
        load_diagram(bad)
    assert "\n" not in str(err.value)


def test_a_saved_diagram_is_loaded_and_a_cached_one_found_by_its_key(tmp_path) -> None:
    saved = tmp_path / "d.json"
    saved.write_text(json.dumps(hand_built_diagram().to_json()))
    source = DiagramSource(saved)
    source.request(Params())
    d = wait_for(source)
    assert d is not None and d.fold_speed == FOLD
    cache = tmp_path / "cache"
    cache.mkdir()
    (cache / f"{diagram_key(Params())}.json").write_text(saved.read_text())
    cached = DiagramSource(None, cache)
    cached.request(Params({"v": 1.9}))  # another speed, the same diagram
    d = wait_for(cached)
    assert d is not None and d.hopf_speed == HOPF and cached.error is None


def test_an_unreadable_saved_diagram_is_an_error_on_the_page(tmp_path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    source = DiagramSource(bad)
    source.request(Params())
    assert wait_for(source) is None and source.error


def test_series_cover_each_branch_only_where_it_exists() -> None:
    d = hand_built_diagram()
    v, curves, stable = branch_series(d)
    assert stable == [False, False, True, True]  # max and min of each branch
    assert np.all(np.diff(v) > 0)
    unstable_max = curves[:, 0]
    assert (
        np.isnan(unstable_max[v < HOPF]).all() and np.isfinite(unstable_max[(v >= HOPF) & (v <= FOLD)]).all()
    )
    assert np.nanmax(curves[:, 2]) == pytest.approx(max(p.x1_max for p in d.branches[1].points))


def test_where_v_lies_in_words() -> None:
    d = hand_built_diagram()
    assert where_text(d, 1.0, "1.25").startswith("below the Hopf speed 1.25")
    assert where_text(d, 1.8, "1.25").startswith("in the hysteresis band")
    assert where_text(d, 2.5, "1.25").startswith("above the fold")


def test_every_mark_is_drawn_even_the_fold_just_beyond_the_last_point() -> None:
    """`refine` puts the fold between a branch's last two points, up to ~1e-5 beyond the last point
    (the real default run: fold 2.1131237, last point 2.1131022); its line was left out."""
    d = hand_built_diagram(shift=2e-5)
    v, curves, _ = branch_series(d)
    assert d.fold_speed > v[-1]
    marks = [0.4, d.hopf_speed, d.grazing_speed, d.fold_speed]  # v now below every branch too
    xs, cols = marked_columns(v, curves, marks, (-0.1, 0.1))
    assert np.all(np.diff(xs) >= 0)
    lines = cols[curves.shape[1] :]
    for at, line in zip(marks, lines, strict=True):  # a vertical line from span[0] to span[1] at it
        drawn = np.isfinite(line)
        assert drawn.sum() == 2 and np.all(xs[drawn] == at) and set(line[drawn]) == {-0.1, 0.1}
    for j in range(curves.shape[1]):  # the curves keep their values where they were
        assert np.nanmax(cols[j]) == pytest.approx(np.nanmax(curves[:, j]))


def test_the_tab_says_which_law_its_cycles_are_of() -> None:
    tanh = hand_built_diagram("tanh")
    assert law_text(tanh, Params()) == (  # the page's default law is the stick law
        "Cycles of the tanh law (ε = 0.001); this page runs the stick law"
        " (docs/continuation.md compares them)."
    )
    assert law_text(tanh, Params({"friction": "tanh", "eps": 3e-3})) == "Cycles of the tanh law (ε = 0.003)."
    assert law_text(hand_built_diagram("stick"), Params()) == "Cycles of the stick law."
