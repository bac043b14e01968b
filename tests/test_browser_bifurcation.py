"""The live page's Bifurcation tab in a real headless Chromium at 1600x1000: a saved diagram drawn
with v now marked and described, and the start-up untouched while a diagram is computed.

The saved diagram is the hand-built test data of tests/test_continue.py (a subcritical Hopf shape:
Hopf 1.25, fold 2.2), written as `stickslip continue --json` writes one."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest

from tests.browser import (
    AXIS_LABELS,
    READ_FIELD,
    H,
    W,
    browser_page,
    click,
    colour_fraction,
    open_page,
    require_browser,
    save_screenshot,
    served,
    wait_until,
)
from tests.helpers import hand_built_diagram

STABLE, UNSTABLE = (31, 119, 180), (255, 127, 14)  # bifurcation_panel's colours
GRAZING, FOLD = (44, 160, 44), (148, 103, 189)


@pytest.mark.slow
def test_a_saved_diagram_with_v_now_marked(tmp_path) -> None:
    require_browser()
    saved = tmp_path / "diagram.json"
    # the fold 2e-5 beyond the branches' last point, as `refine` puts it in a real run (2.1131237
    # against 2.1131022 in the default one): its line must still be drawn
    saved.write_text(json.dumps(hand_built_diagram(shift=2e-5).to_json()))
    with served("live", "--rate", "5", "--diagram", str(saved)) as url, browser_page(W, H) as page:
        open_page(page, url)
        click(page.get_by_role("tab", name="Bifurcation"))
        wait_until(lambda: "Hopf 1.25" in page.inner_text("body"), 60, "the diagram is drawn")
        time.sleep(1)
        shot, rgb = save_screenshot(page, "panel_bifurcation")
        body = page.inner_text("body")
        assert "now v = 1 dimensionless: below the Hopf speed 1.25" in body, shot
        assert "grazing 1.4, fold 2.2" in body, shot
        assert "x1 max / min (x = X/L)" in page.evaluate(AXIS_LABELS), shot
        panel = rgb[:, :360]  # the plots panel on the left
        # the solid stable lines and the thinner dashed unstable ones (~600 and ~130 px in a good run)
        assert colour_fraction(panel, STABLE, 30) > 1e-3 and colour_fraction(panel, UNSTABLE, 30) > 2e-4, shot
        for name, colour in (("grazing", GRAZING), ("fold", FOLD)):  # their dashed vertical lines
            assert colour_fraction(panel, colour, 30) > 1e-4, f"no {name} line in {shot}"

        click(page.locator("input[value='dimensionless']").first)  # the units toggle redraws it
        click(page.get_by_role("option", name="physical"))
        wait_until(
            lambda: "x1 max / min (X (mm))" in page.evaluate(AXIS_LABELS), 30, "the diagram in mm, m/s"
        )
        shot, _ = save_screenshot(page, "panel_bifurcation_physical")
        assert "now v = 1444 m/s: below the Hopf speed 1805" in page.inner_text("body"), shot


@pytest.mark.slow
def test_an_unreadable_diagram_is_refused_in_one_line(tmp_path) -> None:
    import subprocess
    import sys
    from pathlib import Path

    bad = tmp_path / "d.json"
    bad.write_text("[1, 2")
    exe = Path(sys.executable).parent / "stickslip"
    out = subprocess.run([str(exe), "live", "--diagram", str(bad), "--port", "0"], capture_output=True,
                         text=True, timeout=60)  # fmt: skip
    assert out.returncode == 2 and out.stderr.startswith(
        f"stickslip live: error: --diagram {bad}: not a diagram"
    )
    assert out.stderr.count("\n") == 1


@pytest.mark.slow
def test_the_diagram_is_computed_in_the_background_and_cached(tmp_path) -> None:
    """An empty cache: the tab says it is computing while the simulation runs on, then draws the
    real continuation (its Hopf speed is eig's critical speed) and leaves it in the cache."""
    from stickslip.app.live.panels.bifurcation import continue_command
    from stickslip.model.analysis import stability
    from stickslip.model.description.params import Params

    require_browser()
    # The child's numba kernels are compiled first by the same command (it writes no diagram
    # cache): the child compiles at the page's priority before it lowers its own (`continue
    # --nice`), but on 2 cores beside Chromium's software renderer that compile still takes minutes,
    # and this test is about the diagram's computation and the start-up, not numba's compile time.
    argv = continue_command(Params())
    argv = argv[argv.index(sys.executable) :]
    warm = subprocess.run(argv, capture_output=True, text=True, timeout=1200)
    assert warm.returncode == 0, warm.stderr[-2000:]
    cache = tmp_path / "cache"
    with served("live", "--rate", "5", "--diagram-cache", str(cache)) as url, browser_page(W, H) as page:
        open_page(page, url)
        click(page.get_by_role("tab", name="Bifurcation"))
        wait_until(
            lambda: "computing the continuation" in page.inner_text("body"), 30, "the computing notice"
        )
        shot, _ = save_screenshot(page, "panel_bifurcation_computing")
        t0 = float(page.evaluate(READ_FIELD, "sim time t"))
        time.sleep(3)
        assert float(page.evaluate(READ_FIELD, "sim time t")) > t0 + 5, shot  # the simulation runs on
        # progress, not a bare "computing": the cycles found so far; the child then runs at nice 19
        body = page.inner_text("body")
        if "Hopf 1.2" not in body:
            wait_until(lambda: "cycles so far" in page.inner_text("body"), 600, "the progress line")
            shot, _ = save_screenshot(page, "panel_bifurcation_progress")
            # None: it has finished meanwhile
            wait_until(lambda: _child_nice(str(cache)) in (None, 19), 30, f"the child at nice 19 ({shot})")
        wait_until(lambda: "Hopf 1.2" in page.inner_text("body"), 600, "the computed diagram")
        shot, _ = save_screenshot(page, "panel_bifurcation_computed")
        v_c = stability.critical_speed(Params())
        assert f"Hopf {v_c:.4g}" in page.inner_text("body"), shot
    assert len(list(cache.glob("*.json"))) == 1


def _child_nice(cache: str) -> int | None:
    """The nice value of the page's `stickslip continue` child (the live process's cmdline names
    ``cache``), or None when there is none now."""
    from pathlib import Path

    for proc in Path("/proc").iterdir():
        try:
            argv = (proc / "cmdline").read_bytes().split(b"\0")
            if b"continue" not in argv or b"--progress" not in argv:
                continue
            stat = (proc / "stat").read_text().rsplit(")", 1)[1].split()
            parent = (Path("/proc") / stat[1] / "cmdline").read_bytes()
        except OSError:
            continue
        if cache.encode() in parent:
            return int(stat[16])  # field 19 of /proc/PID/stat: nice
    return None
