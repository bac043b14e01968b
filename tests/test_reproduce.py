"""`stickslip reproduce --quick`: the paper's cases as files, and the table's numbers."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from stickslip.app import rrd
from stickslip.model.analysis import stability
from stickslip.model.description.params import Params

BIN = Path(sys.executable).parent


@pytest.mark.slow
def test_reproduce_writes_the_figures_recordings_and_table(tmp_path: Path) -> None:
    out = tmp_path / "paper"
    r = subprocess.run(
        [str(BIN / "stickslip"), "reproduce", "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert r.returncode == 0, r.stderr
    for name in ("fig5.png", "fig6.png", "fig8.png", "fig9.png", "fig10.png"):
        assert (out / name).stat().st_size > 10_000, name
    assert rrd.read(out / "fig6_v1.rrd").complete
    assert rrd.read(out / "fig10_a-0.005.rrd").complete
    table = (out / "paper-vs-stickslip.md").read_text()
    rows = {
        line.split("|")[1].strip(): line.split("|")[3].strip()
        for line in table.splitlines()
        if line.startswith("| ") and not line.startswith("| result")
    }
    assert rows["regime at v = 1 (Fig. 6)"] == "stick-slip"
    # --quick: 30 time units from the preload, still decaying at Re = -0.27 (the classifier of issue 13)
    assert rows["regime at v = 2 (Fig. 5)"] in ("steady", "decaying")
    assert abs(float(rows["critical speed"]) - 1.25) < 0.005
    v_c = stability.critical_speed(Params())
    assert abs(float(rows["Fig. 8: critical speed, down sweep (highest stick-slip speed)"]) - v_c) <= 0.1
    fast, slow = (float(rows[f"braking {a}: amplitude at v = 0.6"]) for a in ("−0.005", "−0.002"))
    assert fast == pytest.approx(slow, rel=0.02)  # at equal speed the braking rate does not matter
