"""Parameters: defaults from Table 1, Eq. (3) groups, validation, TOML and --set."""

from __future__ import annotations

import copy
import functools
import math
import pickle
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
        params.v = 3.0  # type: ignore[assignment]
    assert params.with_(v=3.0).v == 3.0 and params.v == 1.0


def test_values_cannot_be_changed_after_validation(params: Params) -> None:
    with pytest.raises(TypeError):
        params.values["v"] = -5.0  # type: ignore[index]
    with pytest.raises(TypeError):
        del params.values["v"]  # type: ignore[attr-defined]
    with pytest.raises(AttributeError):
        params.values = {"v": -5.0}  # type: ignore[misc]
    with pytest.raises(AttributeError):
        params.groups = None  # type: ignore[assignment]
    with pytest.raises(AttributeError):
        params.y_static = 0.0  # type: ignore[misc]
    with pytest.raises(AttributeError):
        params.not_a_key = 1.0  # type: ignore[attr-defined]
    assert params.v == 1.0 and params.values["v"] == 1.0
    # the caller's mapping is copied, not kept: changing it later changes nothing
    raw = {"v": 2.0}
    p = Params(raw)
    raw["v"] = -5.0
    assert p.v == 2.0
    # as_dict is a plain copy to edit freely
    d = params.as_dict()
    d["v"] = -5.0
    assert params.v == 1.0


def test_equal_and_hashable_by_value(params: Params) -> None:
    same = Params({"v": 1, "p": "50", "friction": " stick "})  # coerced to the defaults' values
    assert same == params and hash(same) == hash(params)
    other = params.with_(v=2.0)
    assert other != params and other != params.as_dict()
    assert {params: "a", same: "b", other: "c"} == {params: "b", other: "c"}
    calls: list[Params] = []

    @functools.lru_cache
    def derived(p: Params) -> float:
        calls.append(p)
        return p.v * 2.0

    assert (derived(params), derived(same), derived(other)) == (2.0, 2.0, 4.0)
    assert calls == [params, other]  # `same` hit the cache


def test_survives_pickle_and_copy(params: Params) -> None:
    p = params.with_(v=2.5, friction="tanh")
    for back in (pickle.loads(pickle.dumps(p)), copy.copy(p), copy.deepcopy(p)):
        assert back == p and hash(back) == hash(p)
        with pytest.raises(TypeError):
            back.values["v"] = -5.0  # type: ignore[index]


def test_with_returns_a_new_validated_object(params: Params) -> None:
    other = params.with_(v=2.0, p=60)
    assert other is not params and (other.v, other.p) == (2.0, 60)
    assert params.v == 1.0 and params.p == 50
    with pytest.raises(ParamError, match="v must be in"):
        params.with_(v=-5.0)
    with pytest.raises(ParamError, match="f_s"):
        params.with_(f_s=0.1)
    with pytest.raises(ParamError, match="unknown parameter 'bogus'"):
        params.with_(bogus=1.0)
    assert Params.from_mapping(other.as_dict()) == other
    assert eval(repr(other), {"Params": Params}) == other  # repr shows the changed keys only
    assert repr(params) == "Params({})"


def test_groups_are_computed_once(params: Params) -> None:
    assert params.groups is params.groups
    assert params.with_(v=2.0).groups == params.groups  # v is not in the constant groups
    assert params.with_(h=0.02).groups.eta6 == pytest.approx(0.02)


def test_typed_attributes_for_every_key() -> None:
    p = Params({"v": 2, "p": "60", "dt": "1e-4", "friction": "tanh"})  # ints and strings in
    for key, spec in SPECS.items():
        value = getattr(p, key)
        assert type(value) is spec.kind, key
        assert value == p.values[key], key
        assert Params.__dict__[key].kind is spec.kind, key  # the declared (static) type agrees
    assert (type(p.v), type(p.p), type(p.friction)) == (float, int, str)
    assert (p.v, p.p, p.friction) == (2.0, 60, "tanh")
    with pytest.raises(AttributeError):
        p.bogus  # type: ignore[attr-defined]  # noqa: B018


def test_y_static_balances_eq4b_under_the_preload(params: Params) -> None:
    y = params.y_static
    # at rest (x = phi = 0, no friction), Eq. (4b): K_y (Delta - y) = K_en y
    assert params.k_y * (params.delta - y) == pytest.approx(params.k_en * y, rel=1e-14)
    assert y == pytest.approx(0.5 * params.delta)  # Table 1: K_y = K_en, so half the preload Delta
    assert params.with_(k_en=1e12).y_static == pytest.approx(0.0, abs=1e-3)  # rigid contact: no travel
    assert params.with_(k_en=1e-3).y_static == pytest.approx(params.delta)  # no contact: all of Delta
    assert params.with_(delta=0.0).y_static == 0.0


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


def test_a_typed_attribute_must_match_its_spec() -> None:
    from stickslip.model.description.params import _Key

    # Python 3.11 wraps an error in __set_name__ in a RuntimeError; 3.12 raises it as it is
    with pytest.raises((TypeError, RuntimeError)) as err:

        class Wrong:
            v = _Key(int)

    cause = err.value if isinstance(err.value, TypeError) else err.value.__cause__
    assert "Wrong.v is declared int but SPECS has a float" in str(cause)
    with pytest.raises((TypeError, RuntimeError)):

        class Unknown:
            bogus = _Key(float)


def test_the_old_fd_frame_key_is_read_as_frame(tmp_path: Path) -> None:
    """Recordings and configs written before the models shared a frame say fd_frame."""
    assert Params({"fd_frame": "paper"}).frame == "paper"
    assert Params({"fd_frame": "paper", "frame": "paper"}).frame == "paper"
    assert Params().frame == "material" and not hasattr(Params(), "fd_frame")
    with pytest.raises(ParamError, match="fd_frame is the old name of frame"):
        Params({"fd_frame": "paper", "frame": "material"})
    cfg = tmp_path / "old.toml"
    cfg.write_text('fd_frame = "paper"\n')
    assert build_params(cfg).frame == "paper"
    assert build_params(cfg, sets=["frame=material"]).frame == "material"  # --set wins over the file
    assert build_params(sets=["fd_frame=material"]).frame == "material"
    with pytest.raises(ParamError, match="frame must be one of material, paper"):
        Params({"fd_frame": "lab"})
