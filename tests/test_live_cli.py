"""`stickslip live` from the command line: the port, signals and exit codes, the controls'
ranges (within SPECS), what starts and what is refused in one line."""

from __future__ import annotations

import socket
import subprocess

import pytest

from stickslip.app.live.server import PortBusy, serve
from tests.helpers import small_disk, wait_for


# --- the server -----------------------------------------------------------------------
def test_busy_port_is_refused_with_a_way_out() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(PortBusy, match=f"port {port}.*--port"):
            serve("127.0.0.1", port)


def test_server_binds_loopback_and_frees_its_port() -> None:
    server = serve("127.0.0.1", 0)
    port = server.get_port()
    assert server.get_host() == "127.0.0.1"
    server.stop()
    with socket.socket() as s:  # the port is free again
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind(("127.0.0.1", port))


def test_cli_live_on_a_busy_port_exits_2_in_one_line() -> None:
    import subprocess
    import sys
    from pathlib import Path

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        exe = Path(sys.executable).parent / "stickslip"
        r = subprocess.run(
            [str(exe), "live", "--port", str(port)], capture_output=True, text=True, timeout=60
        )
    assert r.returncode == 2
    assert f"port {port}" in r.stderr and "--port" in r.stderr and "Traceback" not in r.stderr


# sizes past the static data (the brake's meshes and the blueprint: ~0.5 MB), so that rows have come
@pytest.mark.parametrize(("sig", "code", "size"), [("SIGTERM", 143, 2_000_000), ("SIGINT", 130, 1_000_000)])
def test_cli_live_records_until_a_signal(tmp_path, sig: str, code: int, size: int) -> None:
    """`stickslip live --record FILE` leaves a complete recording when it is stopped: SIGTERM
    exits 143, Ctrl-C 130 (128 + the signal, as a shell reports a terminated job)."""
    import os
    import signal
    import subprocess
    import sys
    from pathlib import Path

    from stickslip.app.recording import rrd
    from tests.browser import free_port, wait_port

    out = tmp_path / "live.rrd"
    port = free_port()
    exe = Path(sys.executable).parent / "stickslip"
    proc = subprocess.Popen(
        [str(exe), "live", "--port", str(port), "--rate", "20", "--record", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "RERUN_ANALYTICS": "0"},
    )
    wait_port(port, 60)
    wait_for(lambda: out.exists() and out.stat().st_size > size, 60)
    proc.send_signal(getattr(signal, sig))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    rec = rrd.read(out)
    t, _ = rec.series("pads/upper/x")
    assert rec.complete and t[-1] > 1.0


# --- the command line: what starts, what is refused ---------------------------------------
def test_slider_ranges_hold_every_allowed_start_value() -> None:
    from stickslip.app.live.controls import SLIDERS, slider_range

    span = {s.key: s for s in SLIDERS}
    assert slider_range(span["v"], 1.0) == (0.0, 2.3)
    assert slider_range(span["v"], 3.0) == (0.0, 3.0)
    assert slider_range(span["c_x"], 2000.0) == (0.0, 2000.0)
    assert slider_range(span["decel"], -1.0) == (-1.0, 0.0)


def _allowed(key: str, value: float) -> bool:
    from stickslip.model.description.params import ParamError, coerce

    try:
        coerce(key, value)
    except ParamError:
        return False
    return True


def test_every_control_range_lies_within_its_specs_range() -> None:
    """A slider (or the Brake input) offers only values Params takes, whatever the run started
    with: its ends (and so every step between them) are in SPECS[key]'s range."""
    import math

    from stickslip.app.live.controls import BRAKE, SLIDERS, UiSpan, slider_range
    from stickslip.model.description.params import SPECS

    for span in (*SLIDERS, BRAKE):
        spec = SPECS[span.key]
        starts = [float(spec.default), span.lo, span.hi, spec.hi, spec.lo + (1e-9 if spec.lo_open else 0.0)]
        for value in (v for v in starts if math.isfinite(v) and _allowed(span.key, v)):
            lo, hi = slider_range(span, value)
            assert lo <= value <= hi, (span, value)
            assert _allowed(span.key, lo) and _allowed(span.key, hi), (span, value, lo, hi)
            assert lo >= spec.lo and hi <= spec.hi and not (spec.lo_open and lo == spec.lo)
    lo, hi = slider_range(BRAKE, -0.005)
    assert (lo, hi) == (SPECS["decel"].lo, -1e-6)  # every brake the command takes (a-bar < 0), no more
    # an open lower end is never offered: the slider starts one step above it
    assert slider_range(UiSpan("v_s", 0.0, 2.0, 0.01, "v_s"), 0.5) == (0.01, 2.0)
    with pytest.raises(ValueError, match="outside"):
        slider_range(UiSpan("v", 60.0, 70.0, 1.0, "v"), 1.0)


def _stickslip(*args: str) -> subprocess.Popen:
    import os
    import sys
    from pathlib import Path

    exe = Path(sys.executable).parent / "stickslip"
    return subprocess.Popen(
        [str(exe), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "RERUN_ANALYTICS": "0"},
    )


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("--rate", "inf"), "--rate=inf: must be in [0.0001, 100000]"),
        (("--rate", "nan"), "--rate=nan"),
        (("--rate", "0"), "--rate=0.0"),
        (("--rate", "-1"), "--rate=-1.0"),
        (("--rate", "1e6"), "--rate=1000000.0"),
        (("--set", "v=60"), "v must be in [0, 50]"),
        (("--record", "F.txt"), "--record F.txt: must end in .rrd"),
        (("--duration", "nan"), "--duration=nan"),
    ],
)
def test_cli_live_refuses_bad_values_in_one_line(args: tuple[str, ...], needle: str) -> None:
    proc = _stickslip("live", "--port", "0", *args)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2, err
    assert needle in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.slow
def test_cli_live_starts_with_every_value_params_allows() -> None:
    """Values outside the sliders' usual ranges start the scene (they used to crash it)."""
    cases = (
        ("--set", "v=3"),
        ("--set", "c_x=2000"),
        ("--set", "decel=-1"),
        ("--rate", "5000"),
        ("--rate", "0.001"),
        ("--set", "f_s=2", "--set", "delta=40"),
    )
    procs = [_stickslip("live", "--port", "0", "--duration", "4", *case) for case in cases]
    for case, proc in zip(cases, procs, strict=True):
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, (case, err)
        assert "Traceback" not in err, (case, err)
        assert "stickslip live: t = " in out


@pytest.mark.slow
def test_cli_live_recording_failure_is_one_line_and_exit_1(tmp_path) -> None:
    """A recording that cannot be written (a file on a 1 MB disk, the cap far above it) stops with
    one line on the terminal while the session goes on; exit 1 at the end, no traceback. (A device
    such as /dev/full is refused before anything starts: exit 2, one line.)"""
    device = tmp_path / "full.rrd"
    device.symlink_to("/dev/full")
    proc = _stickslip("live", "--port", "0", "--record", str(device), "--duration", "30")
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2 and "is a character device" in err and len(err.strip().splitlines()) == 1, err
    with small_disk(tmp_path) as disk:  # a 1 MB disk, the cap far above it
        full = disk / "live.rrd"
        argv = ["live", "--port", "0", "--record", str(full), "--record-max", "1G", "--duration", "30"]
        proc = _stickslip(*argv)
        _, err = proc.communicate(timeout=180)
    assert proc.returncode == 1, err
    lines = [line for line in err.splitlines() if line.startswith("stickslip live: error:")]
    assert len(lines) == 1, err
    assert lines[0].startswith("stickslip live: error: recording") and str(full) in lines[0]
    assert "the session goes on without recording" in lines[0]
    assert "Traceback" not in err  # the reason is the recorder's (app/recording/recorder.py) wording


def test_a_crash_in_the_render_thread_is_one_line_for_the_exit_code() -> None:
    """A panel that cannot draw what it was given (here the Bifurcation tab's law text on a branch
    whose law is a number, built past the file check) ended the render thread with a traceback while
    `live` went on serving a frozen page and exited 0: `render_thread` keeps one line, which the
    command prints as its error, exiting 1."""
    import json
    import threading

    from stickslip.app.live.cli import render_thread
    from stickslip.app.live.panels.bifurcation import BifurcationTab
    from stickslip.app.live.panels.display import Display
    from stickslip.app.live.server import serve
    from stickslip.model.cycles.continuation.diagram import Diagram
    from stickslip.model.description.params import Params
    from stickslip.model.description.units import Units
    from tests.helpers import hand_built_diagram

    data = hand_built_diagram().to_json()
    data["branches"][0]["law"] = 5
    diagram = Diagram.from_json(json.loads(json.dumps(data)))
    server = serve("127.0.0.1", 0)
    try:
        tab = BifurcationTab(server)
        failure: list[str] = []
        drawn = threading.Event()
        ok = render_thread(drawn.set, failure)
        ok.start()
        ok.join(10)
        assert drawn.is_set() and failure == []
        bad = render_thread(lambda: tab._draw(diagram, 1.0, Display(Units.of(Params())), Params()), failure)
        bad.start()
        bad.join(30)
        assert not bad.is_alive() and len(failure) == 1
        assert failure[0].startswith("the page stopped drawing (TypeError: ") and "\n" not in failure[0]
    finally:
        server.stop()
