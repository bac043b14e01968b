"""Headless Chromium (Debian's package) driven by Playwright, for the browser tests.

Never 'playwright install': the browser is /usr/bin/chromium. Outside CI a
missing browser skips the browser tests; in CI (CI=true) it fails them.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path

import numpy as np
import pytest

from tests.helpers import hand_built_diagram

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
ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "test-artifacts"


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
    # software WebGL on a loaded 2-core machine can take longer than the default 30 s to settle
    png = page.screenshot(path=str(path), timeout=120_000)  # type: ignore[attr-defined]
    rgb = (image.imread(io.BytesIO(png), format="png")[:, :, :3] * 255).astype(np.uint8)
    return path, rgb


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_port(port: int, timeout: float = 30.0) -> None:
    deadline = time.time() + timeout
    while time.time() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise TimeoutError(f"nothing listens on 127.0.0.1:{port}")


@contextmanager
def served(*args: str, timeout: float = 60.0) -> Iterator[str]:
    """Run `stickslip ARGS --port P` in its own process group; yield its URL; stop it after.

    A `live` page that is given no diagram (``--diagram``/``--diagram-cache``) gets the hand-built one
    of tests.helpers: otherwise its Bifurcation tab starts `stickslip continue`, which compiles at the
    page's priority (minutes from a cold numba cache, as in CI) beside the test's page and Chromium
    (a fill then timed out under load). The Bifurcation tests pass their own."""
    port = free_port()
    exe = Path(sys.executable).parent / "stickslip"
    if args and args[0] == "live" and not any(a.startswith("--diagram") for a in args):
        saved = Path(tempfile.mkdtemp(prefix="stickslip-diagram-")) / "diagram.json"
        saved.write_text(json.dumps(hand_built_diagram().to_json()))
        args = (*args, "--diagram", str(saved))
    with tempfile.TemporaryFile("w+") as log:
        proc = subprocess.Popen(
            [str(exe), *args, "--port", str(port)],
            cwd=ROOT,
            stdout=log,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
            env={**os.environ, "RERUN_ANALYTICS": "0"},
        )
        try:
            try:
                wait_port(port, timeout)
            except TimeoutError:
                log.seek(0)
                raise TimeoutError(f"stickslip {args[0]} did not serve: {log.read()[-2000:]}") from None
            yield f"http://127.0.0.1:{port}"
        finally:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=30)


def _hue_masks(rgb: np.ndarray) -> dict[str, np.ndarray]:
    """Pixel masks of the live scene's colours (app/geometry.py's, overlays.py's), robust to lighting."""
    c = rgb.astype(int)
    r, g, b = c[..., 0], c[..., 1], c[..., 2]
    mean, spread = c.mean(axis=2), np.ptp(c, axis=2)
    return {
        # the disc's W colours (Tol BuRd: pale neutral, blue or red tints) and the grey hat; lit, so bright
        "disc": (mean > 150) & ~((g > r + 40) & (g > b + 5)) & ~((r > b + 90) & (g > b + 50)),
        "stick": (r > 150) & (r > b + 90) & (g > b + 50) & (r >= g),  # Okabe-Ito orange, lit or shaded
        "slip": (g > r + 40) & (g > b + 5),  # Okabe-Ito bluish green
        "content": (mean > 150) | (spread > 70),  # anything brighter or more saturated than the background
    }


def _solid(mask: np.ndarray, size: int = 5) -> np.ndarray:
    """The mask without thin structures (grid lines, trails, arrow shafts): a morphological opening."""
    from scipy import ndimage

    return ndimage.binary_opening(mask, structure=np.ones((size, size), dtype=bool))


def w_tint_fraction(rgb: np.ndarray) -> float:
    """Fraction of pixels in the disc's strong W colours (the BuRd map's blue and red halves, lit):
    blue well above red and green, or red well above blue and green with some blue (the stick
    orange has none; the slip green's green exceeds its blue). The pale middle of the map is left
    out: a disc drawn only in it reads as uncoloured (the v = 1 page before issue 24: 4e-4)."""
    c = rgb.astype(int)
    r, g, b = c[..., 0], c[..., 1], c[..., 2]
    blue = (b > r + 50) & (b > g)
    red = (r > b + 50) & (r > g + 50) & (b > 0.5 * g)
    return float((blue | red).mean())


def scene_masks(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(disc: its W colours and hat, pads: stick or slip colour) pixel masks, robust to shading."""
    m = _hue_masks(rgb)
    return _solid(m["disc"]), _solid(m["stick"] | m["slip"])


def colour_masks(rgb: np.ndarray, solid: bool = True) -> dict[str, np.ndarray]:
    """Masks "disc", "stick", "slip" and "content"; ``solid`` drops thin lines (use False for trails)."""
    m = _hue_masks(rgb)
    return {k: _solid(v) for k, v in m.items()} if solid else m


def scene_drawn(rgb: np.ndarray, min_pad_pixels: int = 300) -> tuple[float, int]:
    """(fraction of disc-coloured pixels, number of pad-coloured blobs) left of viser's GUI panel."""
    from scipy import ndimage

    grey, pad = scene_masks(rgb[:, : int(rgb.shape[1] * 0.72)])
    labels, n = ndimage.label(pad)
    sizes = np.asarray(ndimage.sum(pad, labels, range(1, n + 1))) if n else np.zeros(0)
    return float(grey.mean()), int(np.sum(sizes > min_pad_pixels))


def click(locator: object) -> None:
    """Click without waiting for 'scheduled navigations': none of viser's controls navigates, and
    under two software-WebGL windows on a loaded machine that check can stall past 30 s after the
    click has landed (CI, session 7: Pause clicked, then the timeout). The tests check the effect."""
    locator.click(no_wait_after=True, timeout=120_000)  # type: ignore[attr-defined]


def canvas_box(page: object) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1) of the largest canvas on the page (the 3D view), in screenshot pixels."""
    boxes = [page.locator("canvas").nth(i).bounding_box() for i in range(page.locator("canvas").count())]  # type: ignore[attr-defined]
    box = max((b for b in boxes if b), key=lambda b: b["width"] * b["height"])
    return int(box["x"]), int(box["y"]), int(box["x"] + box["width"]), int(box["y"] + box["height"])


def dismiss_toasts(page: object) -> None:
    """Close viser's notifications (the 'software WebGL' toast) so that they hide nothing."""
    page.evaluate(  # type: ignore[attr-defined]
        """() => document.querySelectorAll('.mantine-Notification-closeButton, button[aria-label="Close"]')
            .forEach(b => b.click())"""
    )


def wait_for_scene(page: object, name: str, timeout: float = 180.0) -> tuple[Path, float, int]:
    """Screenshots every 3 s until the disc and two pads are drawn (software WebGL is slow; on a
    loaded machine it can take minutes: it returns as soon as they are there)."""
    deadline = time.time() + timeout
    while True:
        time.sleep(3)
        path, rgb = save_screenshot(page, name)
        grey, pads = scene_drawn(rgb)
        if (grey > 0.02 and pads >= 2) or time.time() > deadline:
            return path, grey, pads


def colour_fraction(rgb: np.ndarray, target: tuple[int, int, int], tol: int = 40) -> float:
    """Fraction of pixels within ``tol`` (per channel) of ``target``."""
    d = np.abs(rgb.astype(int) - np.array(target)[None, None, :]).max(axis=2)
    return float(np.mean(d <= tol))


#: JavaScript: the value of the input next to the GUI label ``label`` (viser's text/number fields).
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


# --- the live page's panels (shared by the panel, bifurcation and replay tests) -----------------
W, H = 1600, 1000

AXIS_LABELS = """() => Object.values(window.__viserTestpoints?.uplots ?? {})
  .flatMap(u => u.chart.axes.map(a => a.label))"""

CANVAS_BOXES = """() => [...document.querySelectorAll('.uplot canvas')]
  .map(c => c.getBoundingClientRect())
  .filter(r => r.width > 0 && r.height > 0)
  .map(r => [r.left, r.top, r.right, r.bottom])"""


def field(page, label: str) -> str | None:
    return page.evaluate(READ_FIELD, label)


def wait_until(pred, timeout: float, what: str) -> None:
    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            if pred():
                return
        except (TypeError, ValueError):
            pass
        time.sleep(0.5)
    raise AssertionError(f"not reached in {timeout} s: {what}")


def open_page(page, url: str) -> None:
    page.goto(url)
    page.wait_for_selector("canvas", timeout=60_000)
    wait_until(lambda: float(field(page, "sim time t")) > 1.0, 180, "the simulation runs")
