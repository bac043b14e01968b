"""`import stickslip`: the public names (docs/api.md), keyword Params, channels in the paper's
symbols, and the numbered examples in docs/examples/, each run as a user runs it."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import stickslip as ss

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "docs" / "examples").glob("[0-9][0-9]_*.py"))


def test_import_is_light_and_lists_what_is_public() -> None:
    """`import stickslip` loads no numba and no viewer; dir() is the documented list, each name
    resolves, and an unknown one says what is public."""
    code = "import sys, stickslip; print(sorted(m for m in ('numba', 'rerun', 'viser') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
    assert dir(ss) == sorted(ss.__all__) == sorted(ss._PUBLIC)
    for name in ss.__all__:
        assert getattr(ss, name) is not None
    with pytest.raises(AttributeError, match=r"no attribute .no_such_thing. \(public: .*simulate"):
        _ = ss.no_such_thing
    page = (ROOT / "docs" / "api.md").read_text()
    table = page[page.index("## What is public") : page.index("### Channels")]
    documented = set(re.findall(r"^\| `(\w+)` \|", table, re.M))
    assert documented == set(ss.__all__)


def test_params_by_keyword_and_mapping_agree_and_check_their_ranges() -> None:
    assert ss.Params(v=2, friction="tanh") == ss.Params({"v": 2.0, "friction": "tanh"})
    assert ss.Params({"v": 2.0}, v=0.5).v == 0.5  # keywords win
    with pytest.raises(ss.ParamError, match=r"v must be in \[0, 50\]"):
        ss.Params(v=-1)
    with pytest.raises(ss.ParamError, match="unknown parameter 'vv'"):
        ss.Params(vv=1)


def test_channels_in_the_paper_symbols_are_the_trace() -> None:
    """x1 is the upper pad (side +1), x2 the lower; the pads view reads the same columns."""
    r = ss.simulate(ss.Params(v=1.0), t_end=1.0)
    assert np.array_equal(r["x1"], r["x_u"]) and np.array_equal(r["x2"], r["x_l"])
    assert np.array_equal(r.pads.upper.x, r["x1"]) and np.array_equal(r.pads.lower.phi_dot, r["phid_l"])
    assert np.array_equal(r["W"], r["w"]) and np.array_equal(r["M_dot"], r["Md"])
    assert set(ss.SYMBOLS) >= {"x1", "y2", "phi1", "M", "P1", "F2", "mu1", "vr2", "stick1", "W", "t", "v"}
    # the upper pad presses down (P1 < 0 on side +1) and the lower up: the mirror of Eqs. 4a-f
    assert np.sign(r["P1"][-1]) == -np.sign(r["P2"][-1]) != 0
    with pytest.raises(KeyError, match="no channel 'x3'"):
        r["x3"]


@pytest.mark.parametrize("example", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs_and_draws_its_figure(example: Path, tmp_path: Path) -> None:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    out = subprocess.run([sys.executable, str(example), str(tmp_path)], capture_output=True, text=True,
                         cwd=tmp_path, env=env, timeout=900)  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    pngs = list(tmp_path.glob("*.png"))
    assert len(pngs) == 1 and pngs[0].stat().st_size > 20_000, pngs
    assert (ROOT / "docs" / "figures" / "examples" / pngs[0].name).is_file()  # the figure docs/api.md shows
    text = out.stdout
    number = example.name[:2]
    if number == "01":
        assert "regime: stick-slip" in text and "= 4.46 kHz" in text
    elif number == "02":
        assert "critical speed v_c = 1.2476" in text
        assert re.search(r"v = 1: x mode lambda = \+0\.22\d\d .*\(unstable\)", text)
        assert re.search(r"v = 2: x mode lambda = -0\.26\d\d .*\(stable\)", text)
    elif number == "03":
        assert "Hopf 1.2475" in text and "fold 2.1131" in text
    elif number == "04":
        assert "v1.rrd: ok, complete True, regime stick-slip" in text
        assert re.search(r"v2\.rrd: ok, complete True, regime (decaying|steady)", text)
    elif number == "05":
        v_c = [float(x) for x in re.findall(r"linear critical speed (\d\.\d+)", text)]
        assert len(v_c) == 3 and v_c == sorted(v_c) and v_c[1] == pytest.approx(1.2476, abs=1e-4)
    else:
        pytest.fail(f"{example.name}: no check of what it prints")
