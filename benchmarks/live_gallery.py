"""Screenshots of `stickslip live` at 1600x1000 in headless Chromium: docs/figures/live-*.png.

Run:  .venv/bin/python benchmarks/live_gallery.py [--only NAME ...] [--out docs/figures]

Each view starts its own `stickslip live` (tests/browser.served), waits until the
simulation has reached the time where the behaviour is established, closes viser's
notifications and takes `SHOTS` screenshots about half a second apart; it keeps the one
that shows the most (a stuck pad's orange first, then the disc's W colours), as a person
glancing at the screen a few times would remember it:

* live-v1-stick-slip.png  v = 1: stick-slip (Fig. 5's regime), pads turn stick/slip
* live-v2-steady.png      v = 2: steady sliding above the critical speed
* live-braking.png        braking from v = 1.6 with a-bar = -0.01, below the critical speed (1.248)
* live-physical-units.png v = 1 with the page's units toggle set to "physical" (skipped, with a
                          message, while the page has no such toggle)
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
from playwright.sync_api import Error as PlaywrightError  # noqa: E402

from tests.browser import (  # noqa: E402
    READ_FIELD,
    browser_page,
    canvas_box,
    colour_masks,
    dismiss_toasts,
    served,
    w_tint_fraction,
    wait_for_scene,
)

SHOTS = 10

#: name: (stickslip live arguments, simulated time to reach, units toggle value or None)
VIEWS: dict[str, tuple[tuple[str, ...], float, str | None]] = {
    "v1-stick-slip": (("--rate", "1"), 12.0, None),
    "v2-steady": (("--set", "v=2", "--rate", "1"), 12.0, None),
    "braking": (("--set", "v=1.6", "--set", "decel=-0.01", "--rate", "1"), 55.0, None),
    "physical-units": (("--rate", "1"), 12.0, "physical"),
}
UNITS_LABEL = "units"


def sim_time(page) -> float:
    value = page.evaluate(READ_FIELD, "sim time t")
    try:
        return float(str(value).split()[0])
    except (TypeError, ValueError):
        return float("nan")


def set_units(page, value: str) -> bool:
    """Pick ``value`` in the page's units dropdown (a Mantine select labelled `UNITS_LABEL`)."""
    label = page.locator("label", has_text=UNITS_LABEL).first
    if label.count() == 0:
        return False
    box = page.locator(f'xpath=//label[normalize-space()="{UNITS_LABEL}"]/following::input[1]').first
    if box.count() == 0:
        return False
    box.click()
    option = page.get_by_role("option", name=value)
    if option.count() == 0:
        return False
    option.first.click()
    return True


def shoot(name: str, args: tuple[str, ...], t_shot: float, units: str | None, out: Path) -> None:
    with served("live", *args) as url, browser_page(1600, 1000) as page:
        page.goto(url)
        page.wait_for_selector("canvas", timeout=60_000)
        wait_for_scene(page, f"gallery_{name}")
        deadline = time.time() + 180
        while time.time() < deadline and not sim_time(page) >= t_shot:
            time.sleep(0.5)
        t_now = sim_time(page)  # read before a units toggle relabels the field
        if units is not None and not set_units(page, units):
            print(f"{name}: the page has no '{UNITS_LABEL}' toggle with '{units}': skipped")
            return
        dismiss_toasts(page)
        page.mouse.move(1, 1)  # no hover highlight
        time.sleep(1.0)
        x0, y0, x1, y1 = canvas_box(page)
        best: tuple[float, bytes, str] | None = None
        for _ in range(SHOTS):
            try:
                png = page.screenshot(timeout=60_000)
            except PlaywrightError as exc:  # software WebGL under load: skip this frame
                print(f"{name}: a screenshot failed ({str(exc).splitlines()[0]})")
                continue
            rgb = _pixels(png)[y0:y1, x0:x1]
            m = colour_masks(rgb)
            c = rgb.astype(float)
            tint = float(np.abs(c[..., 0] - c[..., 2])[m["disc"]].mean()) if m["disc"].any() else 0.0
            strong = w_tint_fraction(rgb)  # the disc's strong W colours (the pale disc mask misses them)
            score = 1000.0 * float(m["stick"].mean() > 1e-3) + 1e5 * strong + tint
            note = f"stuck pad {m['stick'].mean():.4f}, disc tint {tint:.1f}, strong W colours {strong:.4f}"
            if best is None or score > best[0]:
                best = (score, png, note)
            time.sleep(0.4)
        if best is None:
            raise SystemExit(f"{name}: no screenshot")
        path = (out / f"live-{name}.png").resolve()
        path.write_bytes(best[1])
        print(f"{name}: t = {t_now:.2f} (dimensionless), {best[2]}, wrote {path}")


def _pixels(png: bytes) -> np.ndarray:
    import io

    from matplotlib import image

    return (image.imread(io.BytesIO(png), format="png")[:, :, :3] * 255).astype(np.uint8)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", choices=sorted(VIEWS), help="these views only")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "figures")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    for name in a.only or VIEWS:
        shoot(name, *VIEWS[name], a.out)


if __name__ == "__main__":
    main()
