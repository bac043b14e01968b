"""Hostile but honest input, numerics, servers and signals of the CLI (docs/reliability.md).

Each refusal is one line on stderr naming the option or key, exit code 2, before any work.
The time-step limit is checked against the answer at dt = 1e-4; the blow-up message against
the eigenvalues; the servers only bind on loopback (or fail to bind locally: no traffic).
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from stickslip.app import cli, options
from stickslip.app.live.server import BindError, PortBusy, check_bind, exposure_warning, serve, server_url
from stickslip.model.analysis.limits import step_limit
from stickslip.model.analysis.regime import summarize
from stickslip.model.description.params import Params
from stickslip.model.integration.simulate import simulate

BIN = Path(sys.executable).parent
LONG_LABEL = "a" * 64 + ".invalid"  # refused by the IDNA codec before any lookup: no DNS query is sent


@pytest.fixture(scope="module")
def configs(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("configs")
    files = {
        "binary.toml": b"\x00\x01\xff\xfe",
        "latin1.toml": 'v = "\xe9"\n'.encode("latin-1"),
        "nested.toml": b"[a.b.c]\nbogus = 1\n",
        "nested_bad.toml": b"[a.b]\nv = 99.0\n",
        "dup.toml": b"v = 1.0\n[operating]\nv = 2.0\n",
        "dup_tables.toml": b"[one]\nf_s = 0.6\n[two]\nf_s = 0.7\n",
        # nesting: a header 3000 tables deep (parsed flat), inline tables and arrays 2000 deep (recursive)
        "deep_header.toml": ("[" + ".".join(["a"] * 3000) + "]\nv = 1.0\n").encode(),
        "deep_inline.toml": ("v = " + "{a = " * 2000 + "1" + "}" * 2000 + "\n").encode(),
        "deep_array.toml": ("v = " + "[" * 2000 + "1" + "]" * 2000 + "\n").encode(),
        "huge_int.toml": ("v = " + "9" * 400 + "\n").encode(),  # beyond float64
        "huger_int.toml": ("v = " + "9" * 5000 + "\n").encode(),  # beyond Python's int parsing limit
        "huge_int_p.toml": ("p = " + "9" * 400 + "\n").encode(),  # an integer key
        "nul_key.toml": b'"a\\u0000b" = 1\n',
        "nul_key_dup.toml": b'["x\\u001b[31m"]\nv = 1.0\n[y]\nv = 2.0\n',
    }
    for name, data in files.items():
        (d / name).write_bytes(data)
    out: dict = {name: d / name for name in files}
    fifos = {"fifo": "fifo.rrd", "fifo_csv": "fifo.csv", "fifo_png": "fifo.png"}
    for name in fifos.values():
        os.mkfifo(d / name)  # opened for writing, a FIFO blocks until a reader comes
    out["fifos"] = {key: (d / name).as_posix() for key, name in fifos.items()}
    return out


# --- bad input: one line, exit 2 ---------------------------------------------------------------
REFUSED = [
    # (argv, fragment of the one line; {cfg:NAME} is a file of the configs fixture)
    (["run", "--t-end", "1e305"], "t_end must be at most 1e+12 dt"),
    (["run", "--set", "dt=1e-320"], "dt must be in [1e-07, 0.01]"),
    (["run", "--t-end", "1e-9"], "t_end must be >= dt"),
    (["run", "--set", "dt=5e-3"], "dt=0.005 is above the limit 0.0005"),
    (["run", "--set", "dt=1e-2", "--friction", "tanh"], "tanh"),
    (["run", "--frame-rate", "inf"], "--frame-rate inf"),
    (["run", "--frame-rate", "0"], "--frame-rate 0"),
    (["run", "--exaggeration", "nan"], "--exaggeration nan"),
    (["params", "--config", "{cfg:binary.toml}"], "not UTF-8 text"),
    (["params", "--config", "{cfg:latin1.toml}"], "byte 0xe9"),
    (["params", "--config", "{cfg:nested.toml}"], "key a.b.c.bogus: unknown parameter 'bogus'"),
    (["params", "--config", "{cfg:nested_bad.toml}"], "key a.b.v: v=99.0 is out of range"),
    (["params", "--config", "{cfg:dup.toml}"], "v is given twice, as v and as operating.v"),
    (["params", "--config", "{cfg:dup_tables.toml}"], "f_s is given twice, as one.f_s and as two.f_s"),
    (["params", "--config", "/dev/zero"], "larger than 1 MiB, not a parameter file"),
    (["params", "--config", "."], "cannot read (Is a directory)"),
    (["sweep", "--v", "1:2:3", "--t-transient", "nan"], "--t-transient nan"),
    (["sweep", "--v", "1:2:3", "--t-record", "inf"], "--t-record inf"),
    (["sweep", "--v", "1:2:3", "--t-record", "1e300"], "steps per point"),
    (["sweep", "--v", "1:2:100000000000"], "N must be in [1, 1,000,000]"),
    (
        ["sweep", "--v", "1:2:3", "--executor", "serial", "--scheduler", "tcp://127.0.0.1:1"],
        "needs --executor dask",
    ),
    (["sweep", "--v", "1:2:3", "--executor", "prange", "--workers", "5"], "--workers 5 sizes a local Dask"),
    (["sweep", "--v", "1:2:3", "--workers", "100000"], "--workers 100000: must be in [1,"),
    (["sweep", "--v", "1:2:3", "--set", "dt=5e-3"], "dt=0.005 is above the limit"),
    (["sweep", "--v", "1:2:3", "--table", "t.txt"], "--table t.txt: the file must end in .csv or .parquet"),
    (["sweep", "--v", "1:2:3", "--png", "/proc/no/f.png"], "--png /proc/no/f.png: parent /proc/no"),
    (["live", "--port", "70000"], "--port 70000: must be an integer in [0, 65535]"),
    (["live", "--port", "-1"], "--port -1: must be an integer in [0, 65535]"),
    (["live", "--port", "99999999999999999999"], "--port 99999999999999999999"),
    (["live", "--host", "10.255.255.1", "--port", "0"], "10.255.255.1 is not an address of this machine"),
    (["live", "--host", LONG_LABEL, "--port", "0"], "cannot resolve this name"),
    (["live", "--host", "::ffff:0.0.0.0", "--port", "0", "--duration", "1"], "IPv4-mapped"),
    (["check", "."], "is a directory"),
    # config files that nest too deep or hold numbers beyond float64 (were RecursionError, OverflowError)
    (["params", "--config", "{cfg:deep_header.toml}"], "nests deeper than 32 levels"),
    (["params", "--config", "{cfg:deep_inline.toml}"], "nested deeper than Python's parser recurses"),
    (["params", "--config", "{cfg:deep_array.toml}"], "nested deeper than Python's parser recurses"),
    (["params", "--config", "{cfg:huge_int.toml}"], "key v: v=999999... (400 digits) is out of range"),
    (["params", "--config", "{cfg:huger_int.toml}"], "Exceeds the limit (4300 digits)"),
    (["params", "--config", "{cfg:huge_int_p.toml}"], "key p: p=999999... (400 digits) is out of range"),
    (["params", "--config", "{cfg:nul_key.toml}"], r"unknown parameter 'a\x00b'"),
    (["params", "--config", "{cfg:nul_key_dup.toml}"], r"as 'x\x1b[31m.v' and as y.v"),
    # values inside each key's range whose products leave float64 (were ZeroDivisionError, LinAlgError)
    (["run", "--set", "l=1e-200"], "l=1e-200 is out of range: l must be in [0.001, 1000]"),
    (["run", "--set", "h=1e300"], "h=1e300 is out of range: h must be in [1e-06, 1]"),
    (["run", "--set", "e=1e308", "--set", "i_beam=1e308"], "give eta0 = EI / (rho A L^2 h^2) = inf"),
    (["eig", "--set", "rho=1e-300"], "give eta0 = EI / (rho A L^2 h^2) = inf"),
    (["params", "--set", "e=1e-300"], "give kappa = eta5 p k / L = inf"),
    (["sweep", "--v", "1:2:3", "--set", "area=1e-300", "--set", "rho=1e-10"], "give eta0"),
    # a stiffness no dt in range resolves: no suggestion of a dt the parameter check refuses
    (["run", "--set", "k_x=1e300"], "even the smallest dt, 1e-07, is too coarse"),
    (["run", "--set", "m=1e-300"], "even the smallest dt, 1e-07, is too coarse"),
    # the scheduler's address is checked before any work (was a ValueError traceback)
    (["sweep", "--v", "1:2:3", "--scheduler", "not a url"], "--scheduler 'not a url': must be SCHEME://"),
    (["sweep", "--v", "1:2:3", "--scheduler", "localhost:8786"], "--scheduler 'localhost:8786': must be"),
    (["sweep", "--v", "1:2:3", "--scheduler", "tcp://:8786"], "--scheduler 'tcp://:8786': must be"),
    (["sweep", "--v", "1:2:3", "--scheduler", "tcp://h:0"], "--scheduler 'tcp://h:0': must be"),
    # an input that is not a regular file is named as what it is (check /dev/null said "no such file")
    (["check", "/dev/null"], "/dev/null: is a character device, not a regular file"),
    (["check", "/dev/zero"], "/dev/zero: is a character device, not a regular file"),
    (["check", "{fifo}"], "is a FIFO (named pipe), not a regular file"),
    (["replay", "{fifo}", "--port", "0"], "is a FIFO (named pipe), not a regular file"),
    # an output that is a FIFO would block before any work; a device never fills
    (["run", "--out", "{fifo}"], "is a FIFO (named pipe), not a regular file"),
    (["sweep", "--v", "1:2:3", "--table", "{fifo_csv}"], "is a FIFO (named pipe), not a regular file"),
    (["sweep", "--v", "1:2:3", "--png", "{fifo_png}"], "is a FIFO (named pipe), not a regular file"),
    (["continue", "--png", "{fifo_png}", "--sweeps", "0"], "is a FIFO (named pipe), not a regular file"),
    (["reproduce", "--out", "/dev/null"], "is a character device, not a folder"),
    # misleading messages: a frame rate no sampling feeds (was "no space left, 11233152 MB needed"), a
    # refusal after the outputs were checked leaves none of the folders it made (the folder must stay empty)
    (["run", "--frame-rate", "1e9"], "--frame-rate 1e+09: must be at most the sampling rate"),
    (["run", "--frame-rate", "201", "--out", "new/x.rrd"], "(sample_every * dt) = 200 per time unit"),
    (
        ["continue", "--v", "0.3:0.4", "--png", "new/sub/d.png", "--out", "new/o.rrd", "--sweeps", "0"],
        "no Hopf point of the symmetric cycles near v = 0.35",
    ),
    # a name over 255 bytes (was an OSError traceback), in every command that takes a path
    (["run", "--out", "{long}.rrd"], "file name too long"),
    (["run", "--out", "{long}/x.rrd"], "file name too long"),
    (["check", "{long}.rrd"], "file name too long"),
    (["replay", "{long}.rrd", "--port", "0"], "file name too long"),
    (["sweep", "--v", "1:2:3", "--table", "{long}.csv"], "file name too long"),
    (["reproduce", "--out", "{long}"], "file name too long"),
    (["params", "--config", "{long}.toml"], "cannot read (File name too long)"),
    (["live", "--record", "{long}.rrd", "--port", "0"], "file name too long"),
]


@pytest.mark.parametrize(("argv", "fragment"), REFUSED, ids=[" ".join(a)[:60] for a, _ in REFUSED])
def test_bad_input_is_one_line_and_exit_2(argv, fragment, configs, capsys, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # nothing may be written here
    argv = [configs[a[5:-1]].as_posix() if a.startswith("{cfg:") else a for a in argv]
    argv = [a.format(long="n" * 300, **configs["fifos"]) if "{" in a else a for a in argv]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert fragment in err[0] and err[0].startswith(f"stickslip {argv[0]}: error: ")
    assert list(tmp_path.iterdir()) == []


def test_a_diagram_file_is_read_bounded_and_typed(tmp_path: Path, capsys) -> None:
    """live --diagram: /dev/zero, a FIFO, a huge or deep file and a diagram with a string where a number
    belongs are each one line and exit 2 before the server starts (a string used to pass the start-up
    check and kill the render thread on connect); the real diagram's JSON reads back equal."""
    import json

    from stickslip.app.live.panels.diagrams import MAX_DIAGRAM_BYTES, POINT_NUMBERS, parse_diagram
    from tests.helpers import hand_built_diagram

    good = hand_built_diagram().to_json()
    back = parse_diagram(json.dumps(good), "d.json")
    assert json.dumps(back.to_json()) == json.dumps(good)
    spoilt = []
    for key in POINT_NUMBERS:
        bad = json.loads(json.dumps(good))
        bad["branches"][1]["points"][3][key] = str(bad["branches"][1]["points"][3][key])
        spoilt.append((bad, f"branches[1].points[3].{key} must be a number"))
    for key in ("hopf_speed", "fold_speed"):
        spoilt.append(({**good, key: "1.25"}, f"{key} must be a number or null"))
    bad = json.loads(json.dumps(good))
    bad["branches"][0]["points"][0]["multipliers"] = [["1", 0]]
    spoilt += [(bad, "multipliers must be a list of [re, im] number pairs"), ([1, 2], "no list 'branches'")]
    files: list[tuple[str, str]] = [("/dev/zero", "is a character device"), ("/dev/null", "character device")]
    for i, (data, fragment) in enumerate(spoilt):
        f = tmp_path / f"bad{i}.json"
        f.write_text(json.dumps(data))
        files.append((str(f), fragment))
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    big = tmp_path / "big.json"
    with open(big, "wb") as fh:
        fh.truncate(MAX_DIAGRAM_BYTES + 1)  # sparse: no disk used
    fifo = tmp_path / "fifo.json"
    os.mkfifo(fifo)
    files += [(str(deep), "not JSON"), (str(big), "larger than 64 MiB"), (str(fifo), "FIFO")]
    for path, fragment in files:
        assert cli.main(["live", "--diagram", path, "--port", "0", "--duration", "1"]) == 2, path
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"stickslip live: error: --diagram {path}: "), err
        assert fragment in err[0], (fragment, err[0])


@pytest.mark.slow
def test_a_disk_that_fills_while_a_sweep_writes_is_one_line(tmp_path: Path, capsys) -> None:
    """--executor serial on a full tmpfs: the table's check passes (an empty file fits), the write after
    the sweep meets ENOSPC: one line naming --table and the reason, exit 2, nothing left (was an
    OSError traceback and exit 1)."""
    full = tmp_path / "full"
    full.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(full)], capture_output=True)
    if r.returncode != 0:
        pytest.skip(f"mounting is not permitted here ({r.stderr.decode().strip()})")
    try:
        with open(full / "filler", "wb", buffering=0) as fh, pytest.raises(OSError):
            while True:
                fh.write(b"\0" * 4096)
        argv = ["sweep", "--v", "1:1.1:2", "--executor", "serial", "--t-transient", "1", "--t-record", "1"]
        assert cli.main([*argv, "--table", str(full / "t.csv")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"stickslip sweep: error: --table {full / 't.csv'}: "), err
        assert "no space left on the device" in err[0]
        assert sorted(q.name for q in full.iterdir()) == ["filler"]
    finally:
        subprocess.run(["umount", "-l", str(full)], check=False)


def test_long_runs_and_sweeps_announce_their_time(capsys) -> None:
    args = argparse.Namespace(command="run")
    options.announce_run(args, Params({"t_end": 1e6}))  # 1e10 steps
    line = capsys.readouterr().err
    assert "1e+10 RK4 steps" in line and " h;" in line
    options.announce_run(args, Params())  # the default run: a few seconds, not announced
    assert capsys.readouterr().err == ""
    from stickslip.app.options import parse_range
    from stickslip.app.sweep.cli import RATE_PER_CORE, estimate_s
    from stickslip.model.ensemble.sweep import SweepSpec

    chain = SweepSpec(Params(), parse_range("1:2:100000"), "down")  # one chain of 1e5 speeds: one core
    assert estimate_s(chain, "prange", None) == pytest.approx(1e5 * 2.5e6 / RATE_PER_CORE["narrow"])


# --- the time step ----------------------------------------------------------------------------
def _answer(law: str, dt: float):
    r = simulate(
        Params({"v": 1.0, "dt": dt, "friction": law}), t_end=100.0, sample_every=max(1, round(1e-3 / dt))
    )
    assert r.ok
    return summarize(r["t"], r["x_u"], r["stick_u"])


def _agrees(s, ref) -> bool:
    return (
        s.regime == ref.regime
        and abs(s.dominant_hz - ref.dominant_hz) <= 0.01 * ref.dominant_hz
        and abs(s.amplitude - ref.amplitude) <= 0.01 * ref.amplitude
        and abs(s.stick_fraction - ref.stick_fraction) <= 0.1 * ref.stick_fraction
    )


@pytest.mark.parametrize(
    ("law", "accepted", "refused"),
    [
        ("stick", (2.5e-4, 5e-4), (1e-3, 2e-3, 5e-3, 1e-2)),  # limit stick_tau / 4 = 5e-4
        ("tanh", (2.5e-4,), (5e-4, 1e-3, 5e-3)),  # limit RK4 on the stuck mode, ~3.3e-4
    ],
)
def test_a_dt_sweep_agrees_with_dt_1e4_or_is_refused(law: str, accepted: tuple, refused: tuple) -> None:
    """Every dt the limit accepts gives the dt = 1e-4 answer; each dt it refuses gives another one."""
    ref = _answer(law, 1e-4)
    assert ref.regime == "stick-slip"
    for dt in accepted + refused:
        p = Params({"v": 1.0, "dt": dt, "friction": law})
        is_refused = step_limit(p).refusal(dt) is not None
        assert is_refused == (dt in refused), (law, dt, step_limit(p))
        assert _agrees(_answer(law, dt), ref) == (dt in accepted), (law, dt)


def test_the_refusal_names_the_limit_and_force_runs_with_a_warning(capsys) -> None:
    args = argparse.Namespace(command="run", force=False)
    with pytest.raises(options.CliError, match=r"above the limit 0\.0005 .*stick_tau.*--force"):
        options.check_step(args, Params({"dt": 2e-3}))
    options.check_step(argparse.Namespace(command="run", force=True), Params({"dt": 2e-3}))
    assert "warning: dt=0.002 is above the limit" in capsys.readouterr().err
    fast = step_limit(Params({"v": 50.0, "friction": "sgn"}))  # no contact limit: the linear modes rule
    # material frame: the pads' x mode is the fastest
    assert "|lambda| = 19.58" in fast.reason and fast.dt_max == pytest.approx(2.78 / 19.58, rel=1e-3)
    paper = step_limit(Params({**DIVERGING, "v": 50.0, "friction": "sgn"}))  # the paper frame's -4 pi^2 v^2
    assert "|lambda| = 313" in paper.reason and paper.dt_max == pytest.approx(2.78 / 313.8, rel=1e-3)


# --- blow-ups say why -------------------------------------------------------------------------
#: Eq. (9) in the paper frame at the previous calibration: the disc diverges above v ~ 2.36.
DIVERGING = {"v": 3.0, "frame": "paper", "k": 5.7e7, "delta": 14.5}


def test_a_physical_divergence_is_named_as_such() -> None:
    """v = 3 is above the disc's static divergence of the paper frame (its -4 pi^2 v^2 term, at the
    previous calibration k = 5.7e7, Delta = 14.5): a real eigenvalue, and dt does not matter."""
    coarse = simulate(Params(DIVERGING), t_end=5.0)
    fine = simulate(Params({**DIVERGING, "dt": 2.5e-5}), t_end=5.0)
    assert coarse.status == fine.status == "blowup"
    t_c, t_f = (float(r.message.split("t=")[1].split(":")[0]) for r in (coarse, fine))
    assert t_c == pytest.approx(t_f, abs=0.01)  # the same t with dt / 4: physics, not numerics
    msg = coarse.message
    assert "physical" in msg and "real eigenvalue +11.55 (the disc's static divergence" in msg
    assert "v ~ 2.36" in msg and "use dt" not in msg
    pads = simulate(Params({"k_t2": 3e10}), t_end=1.0)  # a stiff tangential contact: the pads diverge
    assert pads.status == "blowup" and "a static divergence, mostly in x_" in pads.message


def test_a_numerical_blowup_names_the_step_limit_and_the_named_dt_works() -> None:
    stiff = {"v": 1.0, "k_en": 3e12}  # the pads' vertical mode at |lambda| ~ 3900
    r = simulate(Params({**stiff, "dt": 1e-3}), t_end=10.0)
    assert r.status == "blowup" and "beyond RK4's stability limit" in r.message
    dt_ok = float(r.message.split("use dt <= ")[1])
    assert simulate(Params({**stiff, "dt": dt_ok}), t_end=10.0, keep_trace=False).ok


def test_a_blowup_at_rest_is_held_to_the_pads_own_modes() -> None:
    """v = 0 has no sliding equilibrium: the pads' natural frequencies bound the step instead."""
    r = simulate(Params({"v": 0.0, "k_en": 3e12, "dt": 1e-3}), t_end=10.0)
    assert r.status == "blowup" and "beyond RK4's stability limit 2.78" in r.message and "v=0" in r.message


def test_the_half_step_rerun_reports_what_it_saw() -> None:
    """The last resort of `diagnose_blowup`: re-run the stretch with dt/2 and say whether it stayed finite."""
    from stickslip.model.analysis.limits import diagnose_blowup
    from stickslip.model.systems.build import build
    from stickslip.model.systems.reduced import IX
    from stickslip.model.systems.states import initial_state

    p = Params({"v": 1.0})  # no real eigenvalue, |lambda| dt far inside RK4's limit: only the re-run is left
    system = build(p)
    par = system.par
    calm = diagnose_blowup(system, par, initial_state(p), 0.0, 0, 1.0)
    assert "dt=5e-05 stays finite" in calm and "use dt <= 5e-05" in calm
    wild = initial_state(p)
    wild[IX] = 5e7  # beyond any motion the model allows: its velocity leaves the finite range at any dt
    assert "dt=5e-05 diverges too: the step size is not the cause" in diagnose_blowup(
        system, par, wild, 0.0, 0, 1.0
    )


def test_the_end_time_is_reported_truthfully() -> None:
    r = simulate(Params(), t_end=0.00021)  # not a whole number of steps: says where it stopped
    assert r.ok and r.steps == 2 and "reached t=0.0002 after 2 steps" in r.message


# --- servers ----------------------------------------------------------------------------------
def test_each_bind_failure_says_what_failed() -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(PortBusy, match=f"port {port} on 127.0.0.1 is busy"):
            check_bind("127.0.0.1", port)
    with pytest.raises(BindError, match="not an address of this machine"):
        check_bind("10.255.255.1", 0)  # bind() fails locally: nothing is sent
    with pytest.raises(BindError, match="cannot resolve this name"):
        check_bind(LONG_LABEL, 0)
    with pytest.raises(BindError, match=r"must be an integer in \[0, 65535\]"):
        check_bind("127.0.0.1", 65536)
    # IPv4-mapped IPv6: a plain bind() takes it, the server's IPv6-only socket does not (viser then
    # tried 1000 ports and waited forever); the check binds as the server does
    for mapped in ("::ffff:0.0.0.0", "::ffff:127.0.0.1", "0:0:0:0:0:ffff:7f00:1"):
        with pytest.raises(BindError, match=r"IPv4-mapped IPv6 address.*give the IPv4 address"):
            check_bind(mapped, 0)


@pytest.mark.skipif(not socket.has_ipv6, reason="no IPv6 on this machine")
def test_ipv6_loopback_serves() -> None:
    server = serve("::1", 0)
    try:
        assert server.get_port() > 0
        assert server_url("::1", server.get_port()) == f"http://[::1]:{server.get_port()}"
    finally:
        server.stop()


#: Spellings of the unspecified address: the resolver, not the string, says it listens everywhere.
WILDCARD_SPELLINGS = (
    "0.0.0.0",
    "",
    "0",
    "0.0",
    "0x0",
    "000.000.000.000",
    "::",
    "::0",
    "0:0::0",
    "::ffff:0.0.0.0",
)


def test_a_wildcard_host_is_warned_about_with_a_usable_url() -> None:
    for host in WILDCARD_SPELLINGS:
        note = exposure_warning(host, 8080)
        assert note is not None, host
        assert "every network interface" in note and "no authentication" in note
        assert "http://127.0.0.1:8080" in note and f"http://{socket.gethostname()}:8080" in note
        assert server_url(host, 8080) == "http://127.0.0.1:8080", host
    for host in ("127.0.0.1", "localhost", "::1", "127.0.0.2"):
        assert exposure_warning(host, 8080) is None, host


# --- signals ----------------------------------------------------------------------------------
def _start(argv: list[str], cwd: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [str(BIN / "stickslip"), *argv], cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def test_run_exits_143_on_sigterm_and_130_on_sigint(tmp_path: Path) -> None:
    for sig, code in ((signal.SIGTERM, 143), (signal.SIGINT, 130)):
        out = tmp_path / f"run{sig}.rrd"
        proc = _start(["run", "--t-end", "1e4", "--out", str(out)], tmp_path)
        deadline = time.monotonic() + 60
        while not out.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        time.sleep(1.0)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == code, err
        assert "Traceback" not in err


def _sweep_killed(
    tmp_path: Path, extra: list[str], after_s: float, span: tuple[str, str, str] = ("2:0.5:16", "400", "200")
) -> tuple[int, str, Path, list]:
    """SIGTERM a sweep ``after_s`` seconds after its first progress line (`--progress`: the work
    has started, so the kill does not depend on how long imports and kernel loading take); ``span``
    is its --v, --t-transient and --t-record."""
    import threading

    import psutil

    table = tmp_path / "partial.csv"
    argv = ["sweep", "--v", span[0], "--t-transient", span[1], "--t-record", span[2], "--table", str(table)]
    proc = _start([*argv, "--png", str(tmp_path / "f.png"), "--progress", *extra], tmp_path)
    lines: list[str] = []
    started = threading.Event()

    def read() -> None:
        for line in proc.stderr:  # type: ignore[union-attr]
            lines.append(line)
            if "run-steps/s" in line:
                started.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    children: list = []
    try:
        assert started.wait(300), "".join(lines)
        time.sleep(after_s)
        assert proc.poll() is None, "the sweep ended before the signal: lengthen it"
        children = psutil.Process(proc.pid).children(recursive=True)
        os.kill(proc.pid, signal.SIGTERM)
        proc.wait(timeout=120)
    finally:  # a failed wait leaves no sweep (or Dask worker) running on
        if proc.poll() is None:
            for p in [*psutil.Process(proc.pid).children(recursive=True), psutil.Process(proc.pid)]:
                p.kill()
            proc.wait(timeout=60)
    reader.join(10)
    return proc.returncode, "".join(lines), table, children


def _assert_partial(code: int, err: str, table: Path, total: int = 16, kept: int = 0) -> None:
    """143, one line saying so, a table of at least ``kept`` and fewer than ``total`` points, all
    marked partial, and no figure."""
    import pyarrow.csv as pcsv

    assert code == 143, err
    assert "Traceback" not in err and "leaked" not in err
    assert "stopped by SIGTERM after" in err.strip().splitlines()[-1]
    rows = pcsv.read_csv(table).to_pylist()
    assert kept <= len(rows) < total and all(r["partial"] is True for r in rows)
    assert "partial" in table.read_text().splitlines()[0]
    assert not (table.parent / "f.png").exists()  # no figure that looks complete


def test_sweep_on_sigterm_keeps_the_finished_points_and_exits_143(tmp_path: Path) -> None:
    code, err, table, _ = _sweep_killed(tmp_path, ["--executor", "prange"], after_s=2.0)
    _assert_partial(code, err, table)


@pytest.mark.slow
def test_sweep_on_a_dask_cluster_stops_its_workers_on_sigterm(tmp_path: Path) -> None:
    code, err, table, workers = _sweep_killed(
        # 4 preloads x 2 directions = 8 chains of 8 speeds on 2 workers: the first progress line
        # comes when a chain is done (~1.2e7 steps), the others are still to run when the signal comes
        tmp_path,
        ["--workers", "2", "--direction", "both", "--param", "delta=12:16:4"],
        after_s=0.5,
        span=("2:0.5:8", "100", "50"),
    )
    _assert_partial(code, err, table, total=2 * 4 * 8, kept=8)  # at least the finished chain
    assert len(workers) >= 2  # the cluster was up when the signal came
    time.sleep(1.0)
    assert not [w.pid for w in workers if w.is_running() and w.status() != "zombie"]


def test_sigterm_while_kernels_compile_is_one_line_and_143(tmp_path: Path) -> None:
    """SIGTERM before a command has taken the signal over (here: `run` compiling its RK4 chunk into
    an empty numba cache, before it opens its recording) ends it with one line and 143, not the
    default death (rc -15). (`eig` compiled too fast on a quiet machine: it ended before 2 s of CPU.)"""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    proc = subprocess.Popen(
        [str(BIN / "stickslip"), "run", "--t-end", "1", "--out", str(tmp_path / "r.rrd")],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    import psutil

    # signal once the process has spent 3 s of CPU (imports take about 1 s; compiling the chunk
    # kernels into the empty cache takes tens of seconds more): mid-compile, whatever the load
    child, deadline = psutil.Process(proc.pid), time.monotonic() + 120
    while child.cpu_times().user < 3.0 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "run ended before the signal"
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    lines = err.strip().splitlines()
    assert lines[-1] == "stickslip run: stopped by SIGTERM" and len(lines) <= 2, err  # the compile notice
    assert all(line.startswith("stickslip run: ") for line in lines) and "Traceback" not in err, err
    assert out == "" and not (tmp_path / "r.rrd").exists()  # nothing run, nothing recorded
