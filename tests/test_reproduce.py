"""`stickslip reproduce --quick`: the paper's cases as files, and the table's numbers."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stickslip.app import reproduce
from stickslip.app.recording import rrd
from stickslip.model.analysis import stability
from stickslip.model.analysis.regime import Summary
from stickslip.model.description.params import Params

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[1]


def numbers(**change: object) -> dict:
    """The table's numbers as `reproduce` computes them, at stickslip's values (README, docs/model.md),
    with ``change`` applied: x_eq, f_lc (the v = 1 frequency), fast/slow (braking amplitudes)."""
    p = Params()
    at = {"x1_min": -0.04, "x1_max": 0.06, "stick_phases_per_period": 1.0, "t_start": 50.0, "t_end": 100.0}
    lc = Summary("stick-slip", 0.104, float(change.get("f_lc", 3.09)), 0.0521, period=0.32, **at)
    steady = Summary("steady", 0.0, 0.0, 0.0, period=0.0, **at)
    fast, slow = float(change.get("fast", 0.0484)), float(change.get("slow", 0.0521))

    def braking(amp: float, duration: float) -> dict:
        return {
            "t_first": 10.0,
            "v_first": 1.9,
            "duration": duration,
            "amplitude": amp,
            "amplitude_at_v": 0.05,
        }

    return {
        "freqs": stability.pad_frequencies_hz(p), "v_c": 1.2476, "lc": lc, "steady": steady,
        "eig": {1.0: complex(0.2218, 19.5832), 2.0: complex(-0.27, 19.5832)},
        "x_eq": float(change.get("x_eq", 0.01115)), "disc_v1": 1.25, "disc_v2": 1.25, "params": p,
        "braking": {reproduce.BRAKING[0]: braking(fast, 390.0), reproduce.BRAKING[1]: braking(slow, 990.0)},
    }  # fmt: skip


FIG8 = {
    "critical speed, linear theory": "1.248",
    "critical speed, down sweep (highest stick-slip speed)": "1.300",
    "stick-slip persists up to (up sweep)": "2.000",
    "grid step in v": "0.100",
    "Hopf speed (continuation, tanh law)": "1.248",
    "fold of cycles (stick-slip cannot persist above)": "2.113",
}


def verdicts(n: dict, fig8: dict = FIG8) -> dict[str, str]:
    return {r.result: r.verdict for r in reproduce.table_rows(n, fig8)}


def test_each_rows_kind_follows_from_its_criterion() -> None:
    """The kinds are computed, not defaulted to 'reproduced': the x equilibrium (0.011 against 2.5e-5)
    and the faster braking's larger amplitude (0.0484 against 0.0521) are not reproduced; the bare pad
    x mode (3.117) is not the paper's 3.05 stick-slip; the calibrated rows say so."""
    ours = verdicts(numbers())
    assert ours["x1 at equilibrium, v = 2"] == "not reproduced"
    assert (
        ours["braking −0.005: largest amplitude"]
        == ours["braking −0.002: largest amplitude"]
        == "not reproduced"
    )
    assert ours["common frequency at v = 1 (Hz)"] == "reproduced"
    assert ours["critical speed"] == ours["Fig. 8: critical speed, linear theory"] == "calibrated"
    assert ours["Fig. 8: fold of cycles (stick-slip cannot persist above)"] == "beyond the paper"
    assert ours["Fig. 8: stick-slip persists up to (up sweep)"] == "reproduced"  # the hysteresis
    # the same criteria with the paper's numbers, or a pad mode in place of the stick-slip
    assert verdicts(numbers(x_eq=2.5e-5))["x1 at equilibrium, v = 2"] == "reproduced"
    assert verdicts(numbers(fast=0.06))["braking −0.005: largest amplitude"] == "reproduced"
    assert verdicts(numbers(f_lc=3.117))["common frequency at v = 1 (Hz)"] == "not reproduced"
    no_hysteresis = {**FIG8, "stick-slip persists up to (up sweep)": "1.300"}
    assert (
        verdicts(numbers(), no_hysteresis)["Fig. 8: stick-slip persists up to (up sweep)"] == "not reproduced"
    )


def readme_lists() -> tuple[str, str]:
    """The README's sentence of what is reproduced and its list of what is not."""
    text = " ".join((ROOT / "README.md").read_text().split())
    reproduced = text.split("**Reproduced** beyond those:")[1].split("**Not reproduced**")[0]
    return reproduced, text.split("**Not reproduced**:")[1].split("##")[0]


def check_against_readme(rows: list[reproduce.Row]) -> None:
    """Every row with a claim agrees with the README: reproduced rows in its Reproduced sentence (and
    not in the Not reproduced list), the others the other way round."""
    yes, no = readme_lists()
    for r in rows:
        if r.claim and r.verdict in ("reproduced", "not reproduced"):
            here, there = (yes, no) if r.verdict == "reproduced" else (no, yes)
            assert r.claim in here and r.claim not in there, (r.result, r.verdict, r.claim)


def test_the_readme_lists_what_the_table_computes() -> None:
    check_against_readme(reproduce.table_rows(numbers(), FIG8))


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
    kinds = {
        line.split("|")[1].strip(): line.split("|")[4].strip()
        for line in table.splitlines()
        if line.startswith("| ") and not line.startswith("| result")
    }
    assert set(kinds.values()) <= {"reproduced", "not reproduced", "calibrated", "beyond the paper"}
    assert kinds["x1 at equilibrium, v = 2"] == kinds["braking −0.005: largest amplitude"] == "not reproduced"
    claims = {r.result: r for r in reproduce.table_rows(numbers(), FIG8)}  # the claims, not the kinds
    check_against_readme(
        [
            reproduce.Row(k, "", "", "", kinds[k] == "reproduced", claim=claims[k].claim)
            for k in kinds
            if k in claims and kinds[k] in ("reproduced", "not reproduced")
        ]
    )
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


def test_fig8_draws_a_transient_apart_from_the_attractors() -> None:
    """Fig. 8's samples (x1 where dx1/dt = 0) of a run that grows from the equilibrium into stick-slip
    (v = 1.2, as a down sweep jumps there) and of a settled stick-slip cycle: the growth's extrema are
    the transient (issue 24: drawn as a column of points, as if it were an attractor), the settled
    cycle's all recur, and the grown run's last cycle is its settled part."""
    import numpy as np

    from stickslip.app.sweep.outputs import settled_mask
    from tests.conftest import cached_run

    def extrema(run, t_from: float) -> np.ndarray:
        t, x, xd = run["t"], run["x_u"], run["xd_u"]
        turn = np.nonzero((np.sign(xd[1:]) != np.sign(xd[:-1])) & (t[1:] > t_from))[0]
        return x[turn]

    growing = extrema(cached_run(1.2, t_end=20.0, sample_every=10), 0.0)  # from the perturbed start
    mask = settled_mask(growing)
    assert 0 < mask.sum() < 0.5 * len(growing)  # most of the growth is the transient
    assert mask[-8:].all() and not mask[: len(growing) // 4].any()  # the start is not, the end is
    cycle = extrema(cached_run(1.0, t_end=60.0, sample_every=10), 40.0)
    assert settled_mask(cycle).all()


def test_reproduce_integrates_the_paper_cases_with_the_integrator_asked(tmp_path: Path) -> None:
    """`reproduce --integrator dop853`: the paper's runs (`_record`) go through the adaptive pair,
    sampled on the same grid as RK4's, and the recording says which integrator made it. The stick
    law's RK4 is first order (its x1 off by ~1e-4 at dt = 1e-4), so the two agree to 1e-3, not
    bitwise; the dop853 run at rtol 1e-10 is the one to trust."""
    from stickslip.app.options import Integration
    from stickslip.app.reproduce import _record

    p = Params(v=1.0)
    fine = _record(p, tmp_path / "dop853.rrd", 5.0, how=Integration("dop853", 1e-10, 1e-12))
    rk4 = _record(p, tmp_path / "rk4.rrd", 5.0)
    assert len(fine["t"]) == len(rk4["t"]) and np.allclose(fine["t"], rk4["t"], rtol=0.0, atol=1e-12)
    diff = np.max(np.abs(fine["x1"] - rk4["x1"]))
    assert 0.0 < diff < 1e-3, diff
    said = rrd.read(tmp_path / "dop853.rrd").properties["run"]["integrator"]
    assert said.startswith("dop853 (rtol 1e-10"), said
