"""docs/model.md's results tables ("calibrated" and "reproduced") are recomputed here: the doc
and the code cannot drift."""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from pathlib import Path

import pytest

from stickslip.model.analysis import stability
from stickslip.model.analysis.regime import summarize
from stickslip.model.description.params import Params
from tests.conftest import cached_run
from tests.helpers import amplitude_at_speed, stick_slip_phase

DOC = Path(__file__).resolve().parents[1] / "docs" / "model.md"


def _x_mode(v: float) -> complex:
    p = Params()
    return stability.x_mode(p, stability.analyse(p, v).eigenvalues)


def _disc_hz(v: float, **kw: object) -> complex:
    return stability.disc_mode(stability.analyse(Params(kw), v))


def _limit_cycle():
    r = cached_run(1.0)
    return summarize(r["t"], r["x_u"], r["stick_u"])


COMPUTE: dict[str, Callable[[], float]] = {
    "omega_x": lambda: stability.pad_frequencies_hz(Params())["x"],
    "omega_y": lambda: stability.pad_frequencies_hz(Params())["y"],
    "omega_phi": lambda: stability.pad_frequencies_hz(Params())["phi"],
    "eig1_re": lambda: _x_mode(1.0).real,
    "eig1_im": lambda: _x_mode(1.0).imag,
    "eig2_re": lambda: _x_mode(2.0).real,
    "eig2_im": lambda: _x_mode(2.0).imag,
    "v_crit": lambda: stability.critical_speed(Params()),
    "disc_v2": lambda: _disc_hz(2.0).imag / (2 * math.pi),
    "disc_v1": lambda: _disc_hz(1.0).imag / (2 * math.pi),
    "disc_v03": lambda: _disc_hz(0.3).imag / (2 * math.pi),
    "disc_paper_v1": lambda: _disc_hz(1.0, frame="paper").imag / (2 * math.pi),
    "lit_rate_v2": lambda: _disc_hz(2.0, disc="literal").real,
    "lc_hz": lambda: _limit_cycle().dominant_hz,
    "lc_amp": lambda: _limit_cycle().amplitude,
    "lc_stick": lambda: _limit_cycle().stick_fraction,
    "x_eq_v2": lambda: stability.equilibrium_state(Params(), 2.0)[0],
    "onset_fast": lambda: 2.0 - 0.005 * stick_slip_phase(-0.005)[0],
    "onset_slow": lambda: 2.0 - 0.002 * stick_slip_phase(-0.002)[0],
    "dur_fast": lambda: stick_slip_phase(-0.005)[1] - stick_slip_phase(-0.005)[0],
    "dur_slow": lambda: stick_slip_phase(-0.002)[1] - stick_slip_phase(-0.002)[0],
    "amp_fast": lambda: stick_slip_phase(-0.005)[2],
    "amp_slow": lambda: stick_slip_phase(-0.002)[2],
    "amp06_fast": lambda: amplitude_at_speed(-0.005, 0.6),
    "amp06_slow": lambda: amplitude_at_speed(-0.002, 0.6),
}
SLOW = {"onset_fast", "onset_slow", "dur_fast", "dur_slow", "amp_fast", "amp_slow"}
SLOW |= {"amp06_fast", "amp06_slow"}


def doc_rows() -> dict[str, str]:
    rows = {}
    for line in DOC.read_text().splitlines():
        m = re.search(r"<!-- check:(\w+) -->", line)
        if m:
            rows[m.group(1)] = line.split("|")[3].strip()
    return rows


def test_every_checked_row_has_a_computation() -> None:
    assert set(doc_rows()) == set(COMPUTE)


@pytest.mark.parametrize(
    "key", [pytest.param(k, marks=pytest.mark.slow) if k in SLOW else k for k in COMPUTE]
)
def test_doc_value_matches_the_code(key: str) -> None:
    shown = doc_rows()[key]
    decimals = len(shown.split(".")[1]) if "." in shown else 0
    value = COMPUTE[key]()
    assert f"{value:.{decimals}f}" == shown, f"{key}: docs say {shown}, code gives {value}"
