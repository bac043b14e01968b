"""The live page's panels in a real headless Chromium at 1600x1000: the plots on screen without
scrolling, the units toggle, Listen's audio, the Campbell panel, the v slider following a
brake, the compiling notice and a failure shown on the page."""

from __future__ import annotations

import base64
import io
import subprocess
import sys
import time
import wave
from pathlib import Path

import pytest

from tests.browser import (
    AXIS_LABELS,
    CANVAS_BOXES,
    H,
    W,
    browser_page,
    click,
    field,
    open_page,
    require_browser,
    save_screenshot,
    served,
    wait_until,
)
from tests.helpers import small_disk


@pytest.mark.slow
def test_plots_readouts_units_listen_and_campbell_at_1600x1000() -> None:
    require_browser()
    with served("live", "--rate", "5") as url, browser_page(W, H) as page:
        open_page(page, url)
        time.sleep(3)  # a few plot updates
        shot, _ = save_screenshot(page, "panel_signals")

        # x(t), v_r(t), mu(t) and the spectrum: four charts, all inside the viewport, no scrolling
        boxes = page.evaluate(CANVAS_BOXES)
        assert len(boxes) >= 4, f"{len(boxes)} charts in {shot}"
        for left, top, right, bottom in boxes:
            assert left >= 0 and top >= 0 and right <= W and bottom <= H, (boxes, shot)
        body, axes = page.inner_text("body"), page.evaluate(AXIS_LABELS)
        for text in ("x, upper pad", "x, lower pad", "v_r, lower pad", "mu, upper pad"):
            assert text in body, f"{text!r} missing in {shot}"  # the legends tell the pads apart
        for text in ("t − now (dimensionless)", "x = X/L", "v_r", "mu", "dB re peak"):
            assert text in axes, f"axis {text!r} missing in {axes}"

        # units: physical readouts in ms and m/s, through stickslip.model.description.units
        from stickslip.model.description.params import Params
        from stickslip.model.description.units import Units

        click(page.locator("input[value='dimensionless']").first)
        click(page.get_by_role("option", name="physical"))
        wait_until(lambda: field(page, "disc speed v (m/s)") is not None, 10, "physical labels")
        v_phys = float(field(page, "disc speed v (m/s)"))
        assert v_phys == pytest.approx(Units.of(Params()).speed_m_s(1.0), rel=1e-3)
        assert float(field(page, "sim time t (ms)")) > 0
        wait_until(lambda: "t − now (ms)" in page.evaluate(AXIS_LABELS), 10, "plots in ms")
        # physical units say physical things: the sim rate, the stick-time window and the spectrum's
        # window in ms, nothing in "time units/s" or "units" of the paper's time
        wait_until(lambda: "ms of the run per s" in page.inner_text("body"), 10, "the rate in ms")
        body = page.inner_text("body")
        shot, _ = save_screenshot(page, "panel_physical")
        assert "time units/s" not in body and "of the last 5 units" not in body, shot
        assert "% of the last 3.46 ms" in body and "(last 13.8 ms)" in body, shot

        # Listen: an <audio> element with a WAV of about 2 s that the browser loads
        click(page.get_by_role("button", name="Listen (last 2 s)"))
        page.wait_for_selector("audio", timeout=30_000)
        src = page.eval_on_selector("audio", "a => a.src")
        assert src.startswith("data:audio/wav;base64,")
        with wave.open(io.BytesIO(base64.b64decode(src.split(",", 1)[1]))) as w:
            assert w.getnframes() / w.getframerate() == pytest.approx(2.0, abs=0.05)
        wait_until(lambda: page.eval_on_selector("audio", "a => a.readyState") >= 1, 15, "the audio loads")
        assert page.eval_on_selector("audio", "a => a.duration") == pytest.approx(2.0, abs=0.05)
        level = page.inner_text("#stickslip-listen-level")  # its level on run --wav's scale, said
        assert " dBFS RMS, peak " in level and "stickslip run --wav" in level, level
        assert -14.0 < float(level.split(" dBFS")[0]) < -8.0, level  # v = 1's stick-slip: -10.2

        # Campbell: the modes against v, the current speed and v_c marked
        click(page.get_by_role("tab", name="Campbell"))
        wait_until(lambda: "critical speed v_c" in page.inner_text("body"), 60, "the Campbell grid")
        time.sleep(1)
        shot, _ = save_screenshot(page, "panel_campbell")
        body = page.inner_text("body")
        assert "now v = 1444 m/s" in body and "unstable" in body, shot
        assert len(page.evaluate(CANVAS_BOXES)) >= 2, shot


@pytest.mark.slow
def test_v_slider_follows_the_brake() -> None:
    require_browser()
    with served("live", "--rate", "5") as url, browser_page(W, H) as page:
        open_page(page, url)
        box = page.locator("input[value='-0.005']").first.element_handle()  # brake a-bar (its default)
        box.fill("-0.05")
        box.press("Enter", no_wait_after=True)
        click(page.get_by_role("button", name="Brake"))
        thumb = page.locator('[role="slider"][aria-valuemax="2.3"]')
        value = lambda: float(thumb.get_attribute("aria-valuenow"))  # noqa: E731
        wait_until(lambda: value() < 0.9, 30, "the slider follows the falling speed")
        assert float(field(page, "disc speed v")) > 0.0  # while the disc still turns
        wait_until(lambda: float(field(page, "disc speed v")) == 0.0, 60, "the disc stops")
        wait_until(lambda: value() == 0.0, 5, "the slider ends at the disc's speed, 0")
        save_screenshot(page, "panel_braking")


@pytest.mark.slow
def test_compiling_notice_on_a_fresh_cache(tmp_path, monkeypatch) -> None:
    """With an empty numba cache the page says that it compiles, and for about how long."""
    require_browser()
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    with served("live") as url, browser_page(W, H) as page:
        page.goto(url)
        page.wait_for_selector("#stickslip-compiling", timeout=60_000)
        text = page.inner_text("#stickslip-compiling")
        assert text.startswith("compiling kernels (first start only, ") and " s so far" in text, text
        assert float(field(page, "sim time t")) == 0.0
        save_screenshot(page, "panel_compiling")


@pytest.mark.slow
def test_a_recording_failure_shows_on_the_page(tmp_path) -> None:
    """A disk that fills while live records: the page says why the recording stopped, naming the
    file once, and the run goes on. (/dev/full, the old way to fail every write, is now refused
    before the server starts: a device is never opened as a recording.)"""
    require_browser()
    exe = str(Path(sys.executable).parent / "stickslip")
    argv = [exe, "live", "--record", "/dev/full", "--port", "0", "--duration", "5"]
    refused = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert refused.returncode == 2 and len(refused.stderr.strip().splitlines()) == 1, refused.stderr
    with small_disk(tmp_path) as disk:  # a 1 MB disk and a cap far above it: the writes fail once it is full
        full = disk / "live.rrd"
        with served("live", "--record", str(full), "--record-max", "1G", "--rate", "20") as url, \
                browser_page(W, H) as page:  # fmt: skip
            page.goto(url)
            page.wait_for_selector("#stickslip-recording-error", timeout=180_000)
            text = page.inner_text("#stickslip-recording-error")
            save_screenshot(page, "panel_error")
            assert "recording" in text and text.count(str(full)) == 1, text
            assert "the session goes on without recording" in text, text


Y_TICKS = """() => Object.values(window.__viserTestpoints?.uplots ?? {})
  .map(u => [u.chart.axes[1].label, u.chart.axes[1]._values ?? [], u.chart.root.innerText])"""


@pytest.mark.slow
def test_y_ticks_stay_distinct_when_the_signal_is_flat() -> None:
    """v = 2 (above the critical speed): x, v_r and mu settle to nearly constant values; the
    ticks that uPlot prints stay distinct, and the axes' span floors keep round-off flat: no title
    says "×10⁻⁹" (layout.SPAN_FLOOR; before it, mu read "axis = mu − 0.3 (×10⁻⁹)")."""
    require_browser()
    with served("live", "--rate", "20", "--set", "v=2") as url, browser_page(W, H) as page:
        open_page(page, url)
        time.sleep(20)  # the sliding oscillation decays to micro-units
        charts = {label: (ticks, text) for label, ticks, text in page.evaluate(Y_TICKS)}
        shot, _ = save_screenshot(page, "panel_flat_ticks")
        for label in ("x = X/L", "v_r", "mu"):
            ticks, text = charts[label]
            assert len(ticks) >= 2 and len(set(ticks)) == len(ticks), (label, ticks, shot)
            assert "×10" not in text and "ticks:" not in text, (label, text, shot)
