"""The two fitted parameters (k, Delta) sit at their fits' optimum, and each number they were
fitted to rounds to the paper's printed value (docs/model.md, "Calibrated")."""

from __future__ import annotations

import functools
import math

import pytest

from stickslip.model.analysis import calibration as cal
from stickslip.model.analysis import stability
from stickslip.model.description.params import SPECS, Params


@functools.cache
def fits() -> tuple[cal.Fit, cal.Fit]:
    return cal.calibrate(Params())


def digits(key: str) -> int:
    """Significant figures the default of ``key`` is written with in SPECS (1.58e7: 3, 14.59: 4)."""
    mantissa = f"{SPECS[key].default:e}".split("e")[0].rstrip("0").replace(".", "").lstrip("-")
    return len(mantissa)


@pytest.mark.parametrize(("key", "which"), [("k", 0), ("delta", 1)])
def test_defaults_are_the_fits_rounded(key: str, which: int) -> None:
    fit = fits()[which]
    assert cal.round_sig(fit.value, digits(key)) == SPECS[key].default
    assert 3 <= digits(key) <= 4


def test_the_fitted_preload_reproduces_all_three_printed_numbers() -> None:
    """At the defaults: 0.22, -0.27 and v_c = 1.25, each within half its last printed digit."""
    got = cal.printed_numbers(Params())
    for name, printed in cal.PRINTED.items():
        assert abs(got[name] - printed) < cal.PRECISION, (name, got[name])
    assert stability.critical_speed(Params()) == pytest.approx(1.25, abs=0.005)


def test_the_fit_residuals_are_what_docs_say() -> None:
    """The fit's optimum, scaled residuals and objective (docs/model.md writes them down)."""
    _, fd = fits()
    assert fd.value == pytest.approx(14.593, abs=5e-4)
    assert all(abs(r) < 1.0 for r in fd.residuals.values())
    # moving Delta off the optimum by one unit of its last digit makes the objective worse
    for step in (-0.01, 0.01):
        worse = cal.printed_numbers(Params({"delta": fd.value + step}))
        obj = sum(((worse[n] - p) / cal.PRECISION) ** 2 for n, p in cal.PRINTED.items())
        assert obj > fd.objective


@pytest.mark.parametrize("v", [0.3, 1.0, 2.0])
def test_the_disc_mode_is_the_papers_first_order_frequency_at_every_speed(v: float) -> None:
    """Material frame: no -4 pi^2 v^2 term, so the fitted k puts the disc at 1.25 Hz at any v."""
    assert cal.disc_hz(Params(), v) == pytest.approx(cal.DISC_HZ, abs=0.005)
    assert stability.disc_mode(stability.analyse(Params(), v)).real < 0.0


def test_the_paper_frame_counts_the_motion_twice() -> None:
    """frame = paper keeps -4 pi^2 v^2 in Eq. (9): with the fitted k the disc softens with v and
    diverges at v = 2; the old k = 5.7e7 was 1.25 Hz only at v = 2 (2.12 at v = 1)."""
    paper = Params({"frame": "paper"})
    assert cal.disc_hz(paper, 1.0) < 0.8 < cal.DISC_HZ
    assert stability.disc_mode(stability.analyse(paper, 2.0)).real > 0.0  # a real, positive root
    old = Params({"frame": "paper", "k": 5.7e7, "delta": 14.5})
    assert cal.disc_hz(old, 2.0) == pytest.approx(1.256, abs=0.001)
    assert cal.disc_hz(old, 1.0) == pytest.approx(2.12, abs=0.01)
    assert fits()[0].value < 0.3 * 5.7e7


def test_round_sig() -> None:
    assert cal.round_sig(15753931.4, 3) == 1.58e7
    assert cal.round_sig(14.592959, 4) == 14.59
    assert math.isclose(cal.round_sig(0.0012345, 2), 0.0012)
