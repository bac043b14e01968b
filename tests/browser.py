"""Headless Chromium (Debian's package) driven by Playwright, for the browser tests.

Never 'playwright install': the browser is /usr/bin/chromium. Outside CI a
missing browser skips the browser tests; in CI (CI=true) it fails them.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = "/usr/bin/chromium"
FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]
ARTIFACTS = Path(__file__).resolve().parents[1] / "test-artifacts"


def require_browser() -> None:
    if not Path(CHROMIUM).exists():
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is missing: .ci/run installs Debian's chromium")
        pytest.skip(f"{CHROMIUM} is not installed (apt-get install chromium)")
    pytest.importorskip("playwright.sync_api")


@contextmanager
def browser_pages(n: int = 1, width: int = 1280, height: int = 800) -> Iterator[list]:
    """n Playwright pages, each in its own fresh Chromium profile (separate windows)."""
    require_browser()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p, ExitStack() as stack:
        pages = []
        for _ in range(n):
            profile = stack.enter_context(tempfile.TemporaryDirectory())
            ctx = p.chromium.launch_persistent_context(
                profile,
                executable_path=CHROMIUM,
                headless=True,
                args=FLAGS,
                viewport={"width": width, "height": height},
            )
            stack.callback(ctx.close)
            pages.append(ctx.new_page())
        yield pages


@contextmanager
def browser_page(width: int = 1280, height: int = 800) -> Iterator[object]:
    """One Playwright page in a fresh Chromium profile."""
    with browser_pages(1, width, height) as pages:
        yield pages[0]


def save_screenshot(page: object, name: str) -> tuple[Path, np.ndarray]:
    """Screenshot to test-artifacts/NAME.png; returns the path and the RGB pixels."""
    import io

    from matplotlib import image

    ARTIFACTS.mkdir(exist_ok=True)
    path = ARTIFACTS / f"{name}.png"
    png = page.screenshot(path=str(path))  # type: ignore[attr-defined]
    rgb = (image.imread(io.BytesIO(png), format="png")[:, :, :3] * 255).astype(np.uint8)
    return path, rgb


def colour_fraction(rgb: np.ndarray, target: tuple[int, int, int], tol: int = 40) -> float:
    """Fraction of pixels within ``tol`` (per channel) of ``target``."""
    d = np.abs(rgb.astype(int) - np.array(target)[None, None, :]).max(axis=2)
    return float(np.mean(d <= tol))
