"""The live page's recording notices in a real browser (viser + headless Chromium): the 80 % warning
of --record-max, then the cap's notice, while the simulation runs on (issue 21's budget)."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from tests.browser import (
    H,
    W,
    browser_page,
    field,
    open_page,
    require_browser,
    save_screenshot,
    served,
    wait_until,
)


@pytest.mark.slow
def test_the_page_warns_at_80_percent_and_says_where_the_cap_closed_the_file(tmp_path: Path) -> None:
    """`live --record F --record-max 12M` at rate 1 (~0.4 MB per wall second: 80 % to the cap is
    ~6 s): the page's status line says "at NN % of --record-max", then that F reached --record-max
    and the session goes on without recording; the sim time keeps going; the file ends at the cap."""
    require_browser()
    out = tmp_path / "noticed.rrd"
    with served("live", "--record", str(out), "--record-max", "12M") as url, browser_page(W, H) as page:
        open_page(page, url)
        body = lambda: page.inner_text("body", timeout=120_000)  # noqa: E731  (software WebGL: slow)
        wait_until(lambda: "% of --record-max = 12 MB" in body(), 120, "the 80 % warning")
        text = body()
        save_screenshot(page, "panel_record_warning")
        percent = int(text.split("% of --record-max")[0].split()[-1])
        assert 80 <= percent < 100 and str(out) in text, text
        wait_until(lambda: "reached --record-max = 12 MB" in body(), 120, "the cap's notice")
        text = body()
        save_screenshot(page, "panel_record_capped")
        assert f"recording {out} reached --record-max = 12 MB" in text, text
        assert "the session goes on without recording" in text and "% of --record-max" not in text, text
        t_capped = float(field(page, "sim time t"))
        time.sleep(3)
        assert float(field(page, "sim time t")) > t_capped + 1.0  # the run goes on
    assert 0.85 * 12e6 <= out.stat().st_size <= 1.02 * 12e6
