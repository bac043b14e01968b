"""`stickslip reproduce --quick`: the paper's cases as files, and the table's numbers."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from stickslip.app.recording import rrd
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

    # the extended Fig. 8: the continued cycles, with the Hopf speed of the eigenvalues and a fold
    # above the up sweep's last stick-slip speed (a sweep can lose the cycle before the fold, never after)
    assert (out / "fig8_extended.png").stat().st_size > 10_000
    hopf = float(rows["Fig. 8: Hopf speed (continuation, tanh law)"])
    fold = float(rows["Fig. 8: fold of cycles (stick-slip cannot persist above)"])
    up = float(rows["Fig. 8: stick-slip persists up to (up sweep)"])
    step = float(rows["Fig. 8: grid step in v"])
    assert abs(hopf - v_c) < 1e-3
    assert up <= fold + step and fold > hopf + 0.5
    assert float(rows["Fig. 8: hysteresis width, fold − Hopf"]) == pytest.approx(fold - hopf, abs=2e-3)
    import json

    diagram = json.loads((out / "continuation.json").read_text())
    assert diagram["hopf_speed"] == pytest.approx(hopf, abs=1e-3) and diagram["branches"]
    assert rrd_entities(out / "fig8_extended.rrd") >= {"/diagram/critical", "/diagram/sweeps/up"}


def rrd_entities(path: Path) -> set[str]:
    from rerun.chunk import RrdReader

    return {c.entity_path for c in RrdReader(path).stream().to_chunks()}
