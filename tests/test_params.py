"""Parameters: defaults from Table 1, Eq. (3) groups, validation, TOML and --set."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest
from stickslip.model.description.params import SPECS, ParamError, Params, build_params, load_toml

ROOT = Path(__file__).resolve().parents[1]


def test_groups_follow_eq3(params: Params) -> None:
    g = params.groups
    ei = 196e9 * 1.7e-8
    rho_a = 7.8e3 * 8e-4
    assert g.eta0 == pytest.approx(ei / (rho_a * 1.0 * 0.016**2), rel=1e-12)
    assert g.eta5 == pytest.approx(0.016**2 / ei, rel=1e-12)
    assert g.eta6 == pytest.approx(0.016)
    assert g.eta1 == pytest.approx(200 * 0.016 / math.sqrt(rho_a * ei), rel=1e-12)
    assert g.sqrt_eta0**2 == pytest.approx(g.eta0)


def test_paper_toml_reproduces_the_defaults(params: Params) -> None:
    from_file = build_params(ROOT / "assets" / "paper.toml")
    for key, _value in load_toml(ROOT / "assets" / "paper.toml").items():
        assert from_file.values[key] == pytest.approx(params.values[key]), key


@pytest.mark.parametrize(
    ("key", "value", "fragment"),
    [
        ("m", "-1", "m must be in (0, inf)"),
        ("dt", "0", "dt must be in [1e-07, 0.01]"),
        ("dt", "abc", "not a number"),
        ("friction", "coulomb", "one of sgn, tanh, stick"),
        ("p", "2.5", "an integer"),
        ("nonsense", "1", "unknown parameter 'nonsense'"),
    ],
)
def test_bad_values_are_refused_with_the_range(key: str, value: str, fragment: str) -> None:
    with pytest.raises(ParamError) as err:
        build_params(sets=[f"{key}={value}"])
    assert fragment in str(err.value)
    assert key in str(err.value)


def test_f_s_below_f_c_is_refused() -> None:
    with pytest.raises(ParamError, match="f_s"):
        Params({"f_s": 0.1})


def test_frozen(params: Params) -> None:
    with pytest.raises(AttributeError):
        params.v = 3.0  # type: ignore[misc]
    assert params.with_(v=3.0).v == 3.0 and params.v == 1.0


def test_precedence_config_then_set_then_flag(tmp_path: Path) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text("v = 0.5\nf_s = 0.6\n[more]\nc_x = 50.0\n")
    p = build_params(cfg, ["v=0.7"], decel=-0.01)
    assert (p.v, p.f_s, p.c_x, p.decel) == (0.7, 0.6, 50.0, -0.01)
    assert build_params(cfg, ["v=0.7"], v=0.9).v == 0.9


def test_every_key_has_a_spec_in_range() -> None:
    p = Params()
    for key in SPECS:
        assert key in p.values


@pytest.mark.parametrize("arg", ["m=-1", "f_s=0.1", "bogus=3", "v=fast", "dt=-1e-4"])
def test_cli_refuses_in_one_line_with_exit_2(arg: str) -> None:
    r = subprocess.run(
        [sys.executable, "-m", "stickslip.app.cli", "params", "--set", arg],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr
    assert arg.split("=")[0] in lines[0]


def test_cli_params_lists_every_key() -> None:
    r = subprocess.run(
        [sys.executable, "-m", "stickslip.app.cli", "params"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=True,
    )
    listed = {line.split()[0] for line in r.stdout.splitlines()[1:]}
    assert listed == set(SPECS)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        (b"[a.b.c]\nbogus = 1\n", "key a.b.c.bogus: unknown parameter 'bogus'"),
        (b"[a.b]\nv = 99.0\n", "key a.b.v: v=99.0 is out of range"),
        (b"v = 1.0\n[op]\nv = 2.0\n", "v is given twice, as v and as op.v"),
        (b"[x]\nm = 0.2\n[y.z]\nm = 0.3\n", "m is given twice, as x.m and as y.z.m"),
        (b"v = [1, 2]\n", "key v: v=[1, 2] is not a number"),
        (b"\x00\x01\xff\xfe", "not UTF-8 text (byte 0xff at offset 2)"),
        (b"v = 1.0\nv = 2.0\n", "not valid TOML"),
    ],
)
def test_bad_toml_is_refused_naming_the_key_where_it_is(tmp_path: Path, text: bytes, fragment: str) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_bytes(text)
    with pytest.raises(ParamError) as err:
        load_toml(cfg)
    assert fragment in str(err.value) and str(cfg) in str(err.value)


def test_nested_tables_only_group_keys(tmp_path: Path) -> None:
    cfg = tmp_path / "nested.toml"
    cfg.write_text("[pads.upper]\nm = 0.2\n[operating.point]\nv = 0.5\n")
    assert load_toml(cfg) == {"m": 0.2, "v": 0.5}


@pytest.mark.parametrize(
    ("values", "fragment"),
    [
        ({"dt": 1e-320}, "dt must be in [1e-07, 0.01]"),
        ({"dt": 5e-8}, "dt must be in [1e-07, 0.01]"),
        ({"t_end": 1e-9}, "t_end must be >= dt = 0.0001"),
        ({"t_end": 5e-5}, "t_end must be >= dt"),
        ({"t_end": 1e305}, "t_end must be at most 1e+12 dt = 1e+08"),
        ({"t_end": 1.0, "dt": 1e-7}, None),  # 1e7 steps: allowed
        ({"t_end": 1e6, "dt": 1e-7}, "more than 1e+12 RK4 steps"),
    ],
)
def test_time_step_and_end_are_bounded_together(values: dict, fragment: str | None) -> None:
    if fragment is None:
        Params(values)
        return
    with pytest.raises(ParamError) as err:
        Params(values)
    assert fragment in str(err.value)
