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
from stickslip.model.analysis.regime import summarize
from stickslip.model.description.params import Params
from stickslip.model.integration.limits import step_limit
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
    }
    for name, data in files.items():
        (d / name).write_bytes(data)
    return {name: d / name for name in files}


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
    (["check", "."], "is a directory"),
]


@pytest.mark.parametrize(("argv", "fragment"), REFUSED, ids=[" ".join(a)[:60] for a, _ in REFUSED])
def test_bad_input_is_one_line_and_exit_2(argv, fragment, configs, capsys, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # nothing may be written here
    argv = [configs[a[5:-1]].as_posix() if a.startswith("{cfg:") else a for a in argv]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert fragment in err[0] and err[0].startswith(f"stickslip {argv[0]}: error: ")
    assert list(tmp_path.iterdir()) == []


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
    from stickslip.model.integration.limits import diagnose_blowup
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


@pytest.mark.skipif(not socket.has_ipv6, reason="no IPv6 on this machine")
def test_ipv6_loopback_serves() -> None:
    server = serve("::1", 0)
    try:
        assert server.get_port() > 0
        assert server_url("::1", server.get_port()) == f"http://[::1]:{server.get_port()}"
    finally:
        server.stop()


def test_a_wildcard_host_is_warned_about_with_a_usable_url() -> None:
    note = exposure_warning("0.0.0.0", 8080)
    assert "every network interface" in note and "no authentication" in note
    assert "http://127.0.0.1:8080" in note and f"http://{socket.gethostname()}:8080" in note
    assert exposure_warning("127.0.0.1", 8080) is None
    assert server_url("0.0.0.0", 8080) == "http://127.0.0.1:8080"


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


def _sweep_killed(tmp_path: Path, extra: list[str], after_s: float) -> tuple[int, str, Path, list]:
    """SIGTERM a sweep ``after_s`` seconds after its first progress line (`--progress`: the work
    has started, so the kill does not depend on how long imports and kernel loading take)."""
    import threading

    import psutil

    table = tmp_path / "partial.csv"
    argv = ["sweep", "--v", "2:0.5:16", "--t-transient", "400", "--t-record", "200", "--table", str(table)]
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
    assert started.wait(300), "".join(lines)
    time.sleep(after_s)
    assert proc.poll() is None, "the sweep ended before the signal: lengthen it"
    children = psutil.Process(proc.pid).children(recursive=True)
    os.kill(proc.pid, signal.SIGTERM)
    proc.wait(timeout=120)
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
        # 4 preloads x 2 directions = 8 chains on 2 workers: the first progress line comes when a
        # chain is done, the others are still to run when the signal comes
        tmp_path,
        ["--workers", "2", "--direction", "both", "--param", "delta=12:16:4"],
        after_s=0.5,
    )
    _assert_partial(code, err, table, total=2 * 4 * 16, kept=16)  # at least the finished chain
    assert len(workers) >= 2  # the cluster was up when the signal came
    time.sleep(1.0)
    assert not [w.pid for w in workers if w.is_running() and w.status() != "zombie"]


def test_sigterm_while_kernels_compile_is_one_line_and_143(tmp_path: Path) -> None:
    """SIGTERM before a command has taken the signal over (here: `eig` compiling its kernels into
    an empty numba cache) ends it with one line and 143, not the default death (rc -15)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    proc = subprocess.Popen(
        [str(BIN / "stickslip"), "eig", "--v", "1"],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    import psutil

    # signal once the process has spent 2 s of CPU (imports take about 1 s; compiling eig's
    # kernels into the empty cache takes several more): mid-compile, whatever the machine's load
    child, deadline = psutil.Process(proc.pid), time.monotonic() + 120
    while child.cpu_times().user < 2.0 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "eig ended before the signal"
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert err.strip().splitlines() == ["stickslip eig: stopped by SIGTERM"]
    assert "eigenvalues" not in out
