"""`stickslip live` and `stickslip replay`: the viser scene with its controls.

Controls only post commands to the simulation thread (live) or set the
playback clock (replay); the render loop reads snapshots at ~30 Hz. Every
value is checked before the server starts (one line, exit 2); a failure later
(simulation or recording) shows on the page, prints one line and exits 1;
SIGTERM exits 143 and Ctrl-C 130, the recording closed cleanly either way.
This module owns the commands' options, start-up, the render frames and the
exit codes; the live page's controls are app/live/controls.py's.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from stickslip.app.live.panels.snapshot import LONG_HISTORY_TIME, RATE_RANGE, check_rate, regime_text
from stickslip.app.options import CliError, params_from_args
from stickslip.app.paths import check_output_path
from stickslip.app.signals import Interrupts
from stickslip.model.description.params import SPECS, Params
from stickslip.model.systems.fd import check_step

#: How long a failed session keeps serving its page so that a browser shows the error: this
#: long once a browser is connected, waiting up to FAIL_WAIT_S for one to connect.
FAIL_LINGER_S, FAIL_WAIT_S = 3.0, 10.0


def register(sub: argparse._SubParsersAction, add_param_options: Callable) -> None:
    p = sub.add_parser("live", help="the live 3D scene in a browser tab (viser)")
    add_param_options(p)
    _server_options(p)
    p.add_argument(
        "--record",
        type=Path,
        metavar="FILE.rrd",
        help="record the session to this file (an existing file is overwritten; after a reset the "
        "recording goes on in FILE-2.rrd)",
    )
    p.add_argument(
        "--record-max",
        metavar="SIZE",
        help="close the recording complete at this size and go on unrecorded (like 500M or 2G; at "
        "least 1 MB; default half the free disk); the page and terminal warn at 80 %%",
    )
    p.add_argument("--model", choices=SPECS["model"].choices, help="reduced (Eq. 9) or fd (Sec. 2.1)")
    p.add_argument(
        "--rate",
        type=float,
        default=1.0,
        help=f"simulated time units per wall second, in [{RATE_RANGE[0]:g}, {RATE_RANGE[1]:g}] "
        "(default 1; the GUI changes it)",
    )
    p.add_argument("--paused", action="store_true", help="start paused")
    p.add_argument(
        "--diagram",
        type=Path,
        metavar="FILE.json",
        help="the Bifurcation tab's diagram (stickslip continue --json > FILE.json); default: the cache, "
        "else computed in the background",
    )
    p.add_argument(
        "--diagram-cache",
        type=Path,
        default=None,
        metavar="DIR",
        help="where computed diagrams are kept (default recordings/continuation)",
    )
    p.add_argument("--duration", type=float, default=None, help=argparse.SUPPRESS)  # tests/benchmarks
    p.set_defaults(func=cmd_live)

    p = sub.add_parser("replay", help="play a recording back in the live scene")
    p.add_argument("recording", type=Path)
    _server_options(p)
    p.add_argument(
        "--speed",
        type=float,
        default=1.0,
        help=f"playback speed in time units per wall second, in [{RATE_RANGE[0]:g}, {RATE_RANGE[1]:g}]",
    )
    p.add_argument("--loop", action="store_true", help="start again at the end (default: stop there)")
    p.add_argument("--duration", type=float, default=None, help=argparse.SUPPRESS)
    p.set_defaults(func=cmd_replay)


def _server_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default loopback only)")
    p.add_argument("--port", type=int, default=8080, help="port (default 8080; 0 picks a free one)")


def _check_duration(duration: float | None) -> None:
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise CliError(f"--duration={duration}: must be a finite number of seconds > 0")


def _rate_arg(value: float, flag: str) -> float:
    try:
        return check_rate(value, flag)
    except ValueError as exc:
        raise CliError(str(exc)) from None


def _sigterm_exits(
    cmd: Callable[[argparse.Namespace, Interrupts], int],
) -> Callable[[argparse.Namespace], int]:
    """Run ``cmd`` inside app/signals.py's `Interrupts`: SIGTERM arrives as KeyboardInterrupt, like
    Ctrl-C, from start-up on; the command's ``finally`` blocks close what it opened and it exits
    143 (its wait, `wait_for_stop`, turns either into the exit code). Ctrl-C before the wait is
    main's one line and 130, as before."""

    def run(args: argparse.Namespace) -> int:
        with Interrupts() as interrupts:
            try:
                code = cmd(args, interrupts)
            except KeyboardInterrupt:
                if not interrupts.received:
                    raise
                return interrupts.code
        # a SIGTERM during the cleanup after the wait was only kept (`Interrupts.settle`): still 143
        return interrupts.code if interrupts.received and code == 0 else code

    run.__doc__ = cmd.__doc__
    return run


def render_thread(target: Callable[[], object], failure: list[str], name: str = "render") -> threading.Thread:
    """The render loop's thread: an exception there (a panel that cannot draw what it was given)
    is kept in ``failure`` as one line instead of ending the thread silently, so the command stops
    with an error and exit 1 rather than serving a page that no longer moves and exiting 0."""

    def run() -> None:
        try:
            target()
        except Exception as exc:  # reported on the terminal and in the exit code, never swallowed
            first = (str(exc).strip().splitlines() or [""])[0][:200]
            failure.append(f"the page stopped drawing ({type(exc).__name__}: {first})")

    return threading.Thread(target=run, name=name, daemon=True)


# --- live -------------------------------------------------------------------------
@_sigterm_exits
def cmd_live(args: argparse.Namespace, interrupts: Interrupts) -> int:
    """`stickslip live`: checks every value, serves the page, runs until stopped or failed."""
    from stickslip.app.live.server import serve_args

    params = params_from_args(args, model=args.model)
    rate = _rate_arg(args.rate, "--rate")
    _check_duration(args.duration)
    _check_diagram(args.diagram)
    record = None
    if args.record is not None:
        record = check_output_path(args.record, ".rrd", "--record")
    loggers = _loggers(args)
    if params.model == "fd":
        check_step(params)  # ParamError: one line, exit 2

    server = serve_args(args)
    stop = threading.Event()
    holder: dict[str, Any] = {}  # the threads, for the cleanup
    try:
        return _serve_live(args, params, rate, record, server, stop, holder, loggers, interrupts)
    finally:
        stop.set()
        renderer, sim = holder.get("renderer"), holder.get("sim")
        if renderer is not None:
            renderer.join(5)
        if sim is not None:
            sim.stop()  # closes the recording
        server.stop()
        if sim is not None and sim.failed and not holder.get("reported"):
            print(f"stickslip live: error: {sim.error}", file=sys.stderr, flush=True)  # on closing
        for logger in loggers.made:  # last: what was recorded, where, how long, how big, complete
            print(f"stickslip live: {logger.summary()}", flush=True)


def _loggers(args: argparse.Namespace):
    """The recording's logger factory with its --record-max (checked: one line, exit 2)."""
    from stickslip.app.live.budget import LiveLoggers, parse_size

    if args.record_max is None:
        return LiveLoggers()
    try:
        return LiveLoggers(max_bytes=parse_size(args.record_max))
    except ValueError as exc:
        raise CliError(str(exc)) from None


def _check_diagram(path: Path | None) -> None:
    """--diagram: a readable diagram JSON (`stickslip continue --json`), or one line and exit 2."""
    if path is None:
        return
    from stickslip.app.live.panels.diagrams import DiagramError, load_diagram

    try:
        load_diagram(path)  # the page reads it the same way: what passes here draws
    except DiagramError as exc:
        raise CliError(f"--diagram {exc}") from None


def _diagram_source(args: argparse.Namespace):
    """The Bifurcation tab's source: --diagram (checked here: readable JSON), else the cache."""
    from stickslip.app.live.panels.diagrams import CACHE_DIR, DiagramSource

    return DiagramSource(args.diagram, args.diagram_cache or CACHE_DIR)


def _serve_live(
    args, params: Params, rate: float, record, server, stop, holder: dict, loggers, interrupts: Interrupts
) -> int:
    """The live session on a started server; ``holder`` gets the threads for the cleanup."""
    from stickslip.app.live.server import server_url, wait_for_stop

    url = server_url(args.host, server.get_port())
    print(f"stickslip live: open {url}  (Ctrl-C to stop)", flush=True)

    from stickslip.app.live.controls import live_controls
    from stickslip.app.live.panels.layout import Readouts, configure_layout
    from stickslip.app.live.scene.view import SceneView, render_loop
    from stickslip.app.live.session import LiveSim

    sim = holder["sim"] = LiveSim(
        params, rate=rate, record=record, playing=not args.paused, logger_factory=loggers
    )
    if not sim.cached:
        print(f"stickslip live: {sim.snapshot().message}", flush=True)
    configure_layout(server)
    view = SceneView(server, params)
    readouts = Readouts(
        server, params, listen=lambda seconds: _listen(sim, seconds), order=1.0, diagram=_diagram_source(args)
    )
    follow = live_controls(server, sim, view)
    stats: dict[str, float] = {}

    def frame(plots_due: bool) -> None:
        snap = sim.snapshot()  # one snapshot for the label, the numbers and the plots
        notice = loggers.notice()  # the recording budget's warnings (80 %, the cap)
        if notice and notice not in snap.message:
            if loggers.capped():  # closed: the notice says where it is; nothing is being recorded
                snap = dataclasses.replace(snap, message=notice, recording=None)
            else:
                message = f"{notice}; {snap.message}" if snap.message else notice
                snap = dataclasses.replace(snap, message=message)
        if snap.params.p != view.params.p or snap.params.l != view.params.l:
            view.rebuild(snap.params)
        x_nodes = sim.sim.system.x_nodes if sim.sim is not None else None
        d = readouts.display
        label = (
            f"v = {d.speed(snap['v']):.3f} {'m/s' if d.physical else ''}   {regime_text(snap)}   "
            f"t = {d.time(snap.t):.2f}{' ms' if d.physical else ''}"
        )
        view.update(snap.row, snap.w_field, x_nodes, label, history=snap.history)
        readouts.update_fast(snap)
        if plots_due:
            readouts.update_slow(snap, sim.recent)
            follow(snap, readouts.display)

    failure: list[str] = []
    renderer = holder["renderer"] = render_thread(
        lambda: stats.update(render_loop(server, frame, stop)), failure
    )
    sim.start()  # compiles (or loads the cached kernels) in its own thread: the page is already up
    renderer.start()
    code = wait_for_stop(  # frames go on meanwhile
        threading.Event(), args.duration, until=lambda: sim.failed or bool(failure), interrupts=interrupts
    )
    if sim.failed:
        print(f"stickslip live: error: {sim.error}", file=sys.stderr, flush=True)
        holder["reported"] = True
        _linger(server)  # the page shows the error before the server goes
    elif failure:
        print(f"stickslip live: error: {failure[0]}", file=sys.stderr, flush=True)
        code = 1
    stop.set()
    renderer.join(5)
    sim.stop()  # closes the recording (a failure to close it sets sim.error)
    if args.duration is not None:  # the benchmark reads these
        snap = sim.snapshot()
        print(
            f"stickslip live: t = {snap.t:.3f}, frames = {stats.get('frames', 0):.0f} in "
            f"{stats.get('wall_s', 0):.2f} s, compile = {sim.compile_s or 0.0:.2f} s",
            flush=True,
        )
    return 1 if sim.failed or failure or (code == 0 and loggers.failed()) else code  # a recording lost: 1


def _linger(server) -> None:
    """Keep serving a failed session's page for a moment, so that a browser shows the error."""
    deadline = time.monotonic() + FAIL_WAIT_S
    while not server.get_clients() and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(FAIL_LINGER_S)


def _clip(source, seconds: float, params: Params | None = None) -> bytes:
    """The Listen clip's WAV bytes (see `_listen`)."""
    return _listen(source, seconds, params)[0]


def _listen(source, seconds: float, params: Params | None = None) -> tuple[bytes, str]:
    """The Listen clip and its level line: stickslip.app.sound.listen_clip over the longest history
    ``source`` keeps (the live simulation, or a replay's rows up to its clock), at most ``seconds``
    of physical time."""
    from stickslip.app.sound import listen_clip
    from stickslip.model.description.units import Units

    params = source.snapshot().params if params is None else params
    rows = source.recent(min(LONG_HISTORY_TIME, seconds * Units.of(params).sqrt_eta0))
    if len(rows) < 64:
        raise ValueError("not enough of the run yet: play it for a moment first")
    return listen_clip(rows, params, seconds=seconds)


# --- replay -----------------------------------------------------------------------
@_sigterm_exits
def cmd_replay(args: argparse.Namespace, interrupts: Interrupts) -> int:
    """`stickslip replay`: the recording on the live page, its clock started by the first viewer."""
    from stickslip.app.live.replay import Player
    from stickslip.app.live.server import serve_args
    from stickslip.app.recording.rrd import RecordingError

    speed = _rate_arg(args.speed, "--speed")
    _check_duration(args.duration)
    try:
        player = Player.open(  # the rest of the file is read while the page is served
            args.recording,
            speed=speed,
            loop=args.loop,
            on_read=lambda line: print(f"stickslip replay: {line}", flush=True),
        )
    except RecordingError as exc:
        raise CliError(str(exc)) from None
    server = serve_args(args)
    try:
        return _serve_replay(args, player, server, interrupts)
    finally:
        server.stop()


def _serve_replay(args, player, server, interrupts: Interrupts) -> int:
    from stickslip.app.live.server import server_url, wait_for_stop

    print(f"stickslip replay: {args.recording} at {server_url(args.host, server.get_port())}", flush=True)
    from stickslip.app.live.panels.layout import Readouts, configure_layout
    from stickslip.app.live.scene.view import SceneView, render_loop

    configure_layout(server)
    view = SceneView(server, player.params)
    readouts = Readouts(server, player.params, listen=lambda s: _listen(player, s, player.params), order=1.0)
    player.controls(server, view)
    server.on_client_connect(lambda _client: player.start_clock())  # the clock starts with a viewer
    stop = threading.Event()

    def frame(plots_due: bool) -> None:
        snap = player.snapshot(readouts)
        d = readouts.display
        label = (
            f"replay   v = {d.speed(snap['v']):.3f}   {regime_text(snap)}   "
            f"t = {d.time(snap.t):.2f}{' ms' if d.physical else ''}"
        )
        view.update(snap.row, None, None, label, history=snap.history)
        readouts.update_fast(snap)
        if plots_due:
            readouts.update_slow(snap, player.recent)
            player.sync_gui()

    failure: list[str] = []
    renderer = render_thread(lambda: render_loop(server, frame, stop), failure)
    renderer.start()
    try:
        code = wait_for_stop(stop, args.duration, until=lambda: bool(failure), interrupts=interrupts)
    finally:
        stop.set()
        renderer.join(5)
    if failure:
        print(f"stickslip replay: error: {failure[0]}", file=sys.stderr, flush=True)
        return 1
    return code


__all__ = ["register"]
