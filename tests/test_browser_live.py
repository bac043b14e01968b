"""`stickslip live` in a real headless Chromium: the scene is drawn and reads as a brake (stick and slip
colours, a disc whose W colours change, content filling the canvas), Pause stops time, the slider sets v."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tests.browser import (
    READ_FIELD,
    browser_page,
    browser_pages,
    canvas_box,
    click,
    colour_masks,
    dismiss_toasts,
    require_browser,
    save_screenshot,
    served,
    w_tint_fraction,
    wait_for_scene,
)

BIN = Path(sys.executable).parent
#: The least fraction of the 3D canvas in strong W colours at v = 1 (browser.w_tint_fraction).
W_TINT_MIN = 0.005
ROOT = Path(__file__).resolve().parents[1]


def field(page, label: str) -> float:
    return float(page.evaluate(READ_FIELD, label))


@pytest.fixture
def live_app():
    require_browser()
    with served("live", "--rate", "1") as url:
        yield url


@pytest.mark.slow
def test_live_scene_pause_and_speed_slider(live_app: str) -> None:
    with browser_page(1400, 900) as page:
        page.goto(live_app)
        page.wait_for_selector("canvas", timeout=60_000)
        path, grey, pads = wait_for_scene(page, "live_scene")
        assert grey > 0.02, f"no disc in {path}"
        assert pads >= 2, f"fewer than two pads in {path}"

        # the simulation runs (once its kernels are loaded), and Pause stops its clock
        t1 = field(page, "sim time t")
        deadline = time.time() + 120
        while time.time() < deadline and field(page, "sim time t") <= t1:
            time.sleep(1)
        assert field(page, "sim time t") > t1
        click(page.get_by_role("button", name="Pause"))
        t3 = settled(page, "sim time t")  # a loaded client can lag the server by seconds
        time.sleep(2)
        assert field(page, "sim time t") == t3

        # the speed slider: press End on the v slider (max 2.3) and read the simulation's v
        assert field(page, "disc speed v") == pytest.approx(1.0)
        click(page.get_by_role("button", name="Play"))
        thumb = page.locator('[role="slider"][aria-valuemax="2.3"]')
        deadline = time.time() + 60  # a loaded machine's software-WebGL client lags by seconds
        while time.time() < deadline and field(page, "disc speed v") < 2.29:
            thumb.focus()
            thumb.press("End", no_wait_after=True)  # again if a press was lost under load (then at 2.3)
            time.sleep(5)
        assert field(page, "disc speed v") == pytest.approx(2.3)
        save_screenshot(page, "live_scene_after")


def settled(page, label: str, timeout: float = 90.0) -> float:
    """The field's value once it has stopped changing (the client may lag behind the server; a
    software-WebGL renderer under load can answer an evaluate only after tens of seconds)."""
    deadline, last = time.time() + timeout, None
    while time.time() < deadline:
        now = field(page, label)
        if now == last:
            return now
        last = now
        time.sleep(1.5)
    raise AssertionError(f"{label} kept changing")


@pytest.mark.slow
def test_two_tabs_see_the_same_run(live_app: str) -> None:
    """Two browser windows watch one run; the later one sees the current state; closing one is harmless."""
    with browser_pages(2) as (a, b):
        a.goto(live_app)
        a.wait_for_selector("canvas", timeout=60_000)
        time.sleep(5)
        b.goto(live_app)  # opened later: it starts from the run's current time, not from 0
        b.wait_for_selector("canvas", timeout=60_000)
        time.sleep(2)
        assert field(b, "sim time t") > 3.0
        click(a.get_by_role("button", name="Pause"))  # a's Pause pauses the run that b watches
        ta, tb = settled(a, "sim time t"), settled(b, "sim time t")
        assert ta == tb > 3.0
        click(b.get_by_role("button", name="Play"))
        a.close()  # closing one window changes nothing for the other
        time.sleep(3)
        t_before = field(b, "sim time t")
        time.sleep(3)
        assert field(b, "sim time t") > t_before > tb


def _tint(rgb: np.ndarray) -> np.ndarray:
    """Red minus blue per pixel: > 0 where the disc bends up, < 0 where it bends down."""
    c = rgb.astype(float)
    return c[..., 0] - c[..., 2]


def _tint_change(frames: list[tuple[np.ndarray, np.ndarray]]) -> float:
    """The largest mean |change of tint| over the disc pixels two frames share, over all pairs of
    (tint, disc mask) frames: the disc's W colours change where this is well above 0."""
    return max(
        float(np.abs(ta - tb)[ma & mb].mean()) if (ma & mb).any() else 0.0
        for k, (ta, ma) in enumerate(frames)
        for tb, mb in frames[k + 1 :]
    )


@pytest.mark.slow
def test_v1_scene_reads_as_a_brake(live_app: str) -> None:
    """v = 1 (stick-slip): stick and slip colours show, the disc's W colours change, it fills the view."""
    with browser_page(1600, 1000) as page:
        page.goto(live_app)
        page.wait_for_selector("canvas", timeout=60_000)
        path, grey, pads = wait_for_scene(page, "live_brake")
        assert grey > 0.02 and pads >= 2, f"no disc or pads in {path}"
        deadline = time.time() + 120  # stick-slip sets in at t ~ 5
        while time.time() < deadline and field(page, "sim time t") < 7.0:
            time.sleep(1)
        dismiss_toasts(page)
        x0, y0, x1, y1 = canvas_box(page)
        stick = slip = 0.0
        tints: list[tuple[np.ndarray, np.ndarray]] = []
        covers, spans, coloured = [], [], []
        for k in range(8):
            path, rgb = save_screenshot(page, f"live_brake_{k}")
            view = rgb[y0:y1, x0:x1]
            solid, thin = colour_masks(view), colour_masks(view, solid=False)
            stick, slip = max(stick, thin["stick"].mean()), max(slip, solid["slip"].mean())
            tints.append((_tint(view), solid["disc"]))
            coloured.append(w_tint_fraction(view))
            content = solid["content"] | solid["slip"] | solid["stick"]
            covers.append(content.mean())
            rows, cols = np.nonzero(content)
            spans.append(
                ((cols.max() - cols.min()) / view.shape[1], (rows.max() - rows.min()) / view.shape[0])
            )
            time.sleep(0.4)
        # stick colour: the pads while stuck, and the stuck parts of their trails; slip: the pads
        assert stick > 2e-4, f"no stick colour in {path}"
        assert slip > 0.01, f"no slipping pad in {path}"
        # the disc bends with the stick-slip (M oscillates): its blue/red tint changes from frame to
        # frame. Per pixel, not the disc's mean tint: the mode's up and down halves cancel in the mean,
        # whose ptp over 8 frames was 4.0 here but 1.8 in a loaded clean-clone CI run (it failed the
        # old threshold 2.0); the largest pairwise mean |change| in those runs: 10.6 and 5.0, its
        # smallest pair 2.0 and 0.65 (frames at nearly the same phase, so a still disc gives < 0.65)
        change = _tint_change(tints)
        assert change > 2.0, f"disc colours do not change: {change:.2f} ({path})"
        # the mode's W is visible (issue 24): strong blue and red on the disc (0.02-0.07 of the canvas,
        # where the old page left 2.6e-4: its scale floored above the v = 1 mode's peak, its colours
        # drawn as if linear: pale). Not in every frame: M is not a sine, and near its small values
        # the disc is pale (3e-4). A loaded machine takes a screenshot every ~6 time units, so the
        # frames are independent draws: at the page's scale (`brake.SCALE_SHARE`) ~3/4 of them are
        # strong, and fewer than 3 of 8 with a chance of ~0.5 %
        strong = sum(c > W_TINT_MIN for c in coloured)
        assert strong >= 3, f"W colours {coloured}: {strong} of 8 frames above {W_TINT_MIN} ({path})"
        assert "largest |W| of the last" in page.inner_text("body")
        # the brake fills the 3D view: it spans most of its width and half its height; lit pixels
        # (disc, hat, pads, arrows) are >= 10 % of it in the three-column page (canvas ~770 x 1000)
        assert min(covers) > 0.1, f"scene covers {min(covers):.2f} of the canvas ({path})"
        assert min(s[0] for s in spans) > 0.6 and min(s[1] for s in spans) > 0.4, f"{spans} ({path})"
