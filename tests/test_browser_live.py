"""`stickslip live` in a real headless Chromium: the scene is drawn, Pause stops time, the slider sets v."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pytest

from tests.browser import (
    browser_page,
    browser_pages,
    require_browser,
    save_screenshot,
    served,
    wait_for_scene,
)

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[1]

READ_FIELD = """(label) => {
  const l = [...document.querySelectorAll('label')].find(e => e.textContent.trim() === label);
  let n = l;
  for (let i = 0; i < 8 && n; i++) {
    n = n.parentElement;
    const input = n && n.querySelector('input');
    if (input) return input.value;
  }
  return null;
}"""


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
        page.get_by_role("button", name="Pause").click()
        time.sleep(1.5)
        t3 = field(page, "sim time t")
        time.sleep(2)
        assert field(page, "sim time t") == t3

        # the speed slider: press End on the v slider (max 2.3) and read the simulation's v
        assert field(page, "disc speed v") == pytest.approx(1.0)
        page.get_by_role("button", name="Play").click()
        thumb = page.locator('[role="slider"][aria-valuemax="2.3"]')
        thumb.focus()
        thumb.press("End")
        deadline = time.time() + 20
        while time.time() < deadline and field(page, "disc speed v") < 2.29:
            time.sleep(0.5)
        assert field(page, "disc speed v") == pytest.approx(2.3)
        save_screenshot(page, "live_scene_after")


def settled(page, label: str, timeout: float = 30.0) -> float:
    """The field's value once it has stopped changing (the client may lag behind the server)."""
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
        a.get_by_role("button", name="Pause").click()  # a's Pause pauses the run that b watches
        ta, tb = settled(a, "sim time t"), settled(b, "sim time t")
        assert ta == tb > 3.0
        b.get_by_role("button", name="Play").click()
        a.close()  # closing one window changes nothing for the other
        time.sleep(3)
        t_before = field(b, "sim time t")
        time.sleep(3)
        assert field(b, "sim time t") > t_before > tb
