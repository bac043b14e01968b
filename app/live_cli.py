"""`stickslip live` and `stickslip replay`: the viser scene with its controls.

Controls only post commands to the simulation thread (live) or set the
playback clock (replay); the render loop reads snapshots at ~30 Hz.
"""

from __future__ import annotations

import argparse
import threading
from collections.abc import Callable
from pathlib import Path

from model.params import SPECS


def register(sub: argparse._SubParsersAction, add_param_options: Callable) -> None:
    p = sub.add_parser("live", help="the live 3D scene in a browser tab (viser)")
    add_param_options(p)
    _server_options(p)
    p.add_argument("--record", type=Path, metavar="FILE.rrd", help="record the session to this file")
    p.add_argument("--model", choices=SPECS["model"].choices, help="reduced (Eq. 9) or fd (Sec. 2.1)")
    p.add_argument(
        "--rate",
        type=float,
        default=1.0,
        help="simulated time units per wall second (default 1; the GUI changes it)",
    )
    p.add_argument("--paused", action="store_true", help="start paused")
    p.add_argument("--duration", type=float, default=None, help=argparse.SUPPRESS)  # tests/benchmarks
    p.set_defaults(func=cmd_live)

    p = sub.add_parser("replay", help="play a recording back in the live scene")
    p.add_argument("recording", type=Path)
    _server_options(p)
    p.add_argument("--speed", type=float, default=1.0, help="playback speed (time units per second)")
    p.add_argument("--duration", type=float, default=None, help=argparse.SUPPRESS)
    p.set_defaults(func=cmd_replay)


def _server_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default loopback only)")
    p.add_argument("--port", type=int, default=8080, help="port (default 8080; 0 picks a free one)")


# --- live -------------------------------------------------------------------------
def cmd_live(args: argparse.Namespace) -> int:
    from app.cli import CliError, params_from_args
    from app.server import serve_args, wait_for_stop

    params = params_from_args(args, model=args.model)
    if not args.rate > 0:
        raise CliError(f"--rate={args.rate}: must be > 0 (simulated time units per wall second)")
    server = serve_args(args)
    url = f"http://{args.host}:{server.get_port()}"
    print(f"stickslip live: open {url}  (Ctrl-C to stop)", flush=True)

    from app.live import LiveSim, regime_text, verdict_text
    from app.panel import Readouts
    from app.scene import SceneView, render_loop

    sim = LiveSim(params, rate=args.rate, record=args.record, playing=not args.paused)
    view = SceneView(server, params)
    readouts = Readouts(server)
    _live_controls(server, sim, view)
    sim.start()  # compiles (or loads the cached kernels) in its own thread: the page is already up
    stop = threading.Event()
    stats: dict[str, float] = {}

    def frame(plots_due: bool) -> None:
        snap = sim.snapshot()
        if snap.params.p != view.params.p or snap.params.l != view.params.l:
            view.rebuild(snap.params)
        x_nodes = getattr(sim.sim, "x_nodes", None)
        view.update(
            snap.row, snap.w_field, x_nodes, f"v = {snap['v']:.3f}   {regime_text(snap)}   t = {snap.t:.2f}"
        )
        if plots_due:
            sps = snap.steps_per_s
            rate = f"{sps * snap.params.dt:.1f} time units/s ({sps / 1e6:.2f} M steps/s)"
            rate += "" if snap.playing else "  [paused]"
            readouts.update_numbers(
                snap.t,
                snap["v"],
                regime_text(snap),
                snap.stick_fraction,
                snap.dominant_hz,
                rate,
                verdict_text(snap),
                (f"recording to {snap.recording}. " if snap.recording else "") + snap.message,
            )
            readouts.update_plots(snap.history)

    renderer = threading.Thread(
        target=lambda: stats.update(render_loop(server, frame, stop)), name="render", daemon=True
    )
    renderer.start()
    wait_for_stop(stop, args.duration)
    renderer.join(5)
    sim.stop()
    server.stop()
    if args.duration is not None:  # the benchmark reads these
        snap = sim.snapshot()
        print(
            f"stickslip live: t = {snap.t:.3f}, frames = {stats.get('frames', 0):.0f} in "
            f"{stats.get('wall_s', 0):.2f} s",
            flush=True,
        )
    return 0


def _live_controls(server, sim, view) -> None:
    """Buttons and sliders: each callback posts one command."""
    gui = server.gui
    p = sim.params
    with gui.add_folder("Run", order=0):
        gui.add_button("Play").on_click(lambda _: sim.post("play"))
        gui.add_button("Pause").on_click(lambda _: sim.post("pause"))
        gui.add_button("Step").on_click(lambda _: sim.post("step"))
        gui.add_button("Reset").on_click(lambda _: sim.post("reset"))
        rate = gui.add_slider(
            "rate log10 (time units/s)", min=-2.0, max=3.0, step=0.1, initial_value=_log10(sim.rate)
        )
        rate.on_update(lambda _: sim.post("rate", 10.0**rate.value))
    with gui.add_folder("Physics", order=2):
        for key, lo, hi, step, label in (
            ("v", 0.0, 2.3, 0.01, "v (disc speed)"),
            ("decel", -0.05, 0.0, 0.001, "a-bar (deceleration)"),
            ("delta", 0.0, 30.0, 0.1, "preload delta"),
            ("f_s", 0.0, 1.0, 0.01, "f_s (static)"),
            ("f_c", 0.0, 1.0, 0.01, "f_c (Coulomb)"),
            ("v_s", 0.05, 2.0, 0.01, "v_s (Stribeck)"),
            ("c_x", 0.0, 1000.0, 5.0, "c_x (pad damping)"),
        ):
            slider = gui.add_slider(label, min=lo, max=hi, step=step, initial_value=float(p.values[key]))
            slider.on_update(_poster(sim, key, slider))
        law = gui.add_dropdown("friction law", SPECS["friction"].choices, initial_value=p.friction)
        law.on_update(lambda _: sim.post("set", {"friction": law.value}))
        brake = gui.add_number("brake a-bar", -0.005, min=-1.0, max=-1e-6, step=0.001)
        gui.add_button("Brake").on_click(lambda _: sim.post("brake", brake.value))
    with gui.add_folder("View", order=3):
        ex = gui.add_slider("exaggeration", min=0.0, max=10000.0, step=100.0, initial_value=view.exaggeration)

        def set_ex(_: object) -> None:
            view.exaggeration = ex.value  # a view setting: drawing only, not simulation state

        ex.on_update(set_ex)
    with gui.add_folder("Record", order=4):
        gui.add_button("Start recording").on_click(lambda _: sim.post("record_start"))
        gui.add_button("Stop recording").on_click(lambda _: sim.post("record_stop"))


def _poster(sim, key: str, handle) -> Callable[[object], None]:
    return lambda _: sim.post("set", {key: handle.value})


def _log10(x: float) -> float:
    import math

    return round(math.log10(x), 1)


# --- replay -----------------------------------------------------------------------
def cmd_replay(args: argparse.Namespace) -> int:
    from app.cli import CliError
    from app.replay import Player
    from app.rrd import RecordingError
    from app.server import serve_args, wait_for_stop

    try:
        player = Player.load(args.recording, speed=args.speed)
    except RecordingError as exc:
        raise CliError(str(exc)) from None
    server = serve_args(args)
    print(f"stickslip replay: {args.recording} at http://{args.host}:{server.get_port()}", flush=True)
    from app.scene import SceneView, render_loop

    view = SceneView(server, player.params)
    player.controls(server, view)
    stop = threading.Event()

    def frame(plots_due: bool) -> None:
        row = player.row_now()
        view.update(row, None, None, f"replay  t = {row[0]:.2f}  v = {row[player.v_col]:.3f}")
        if plots_due:
            player.sync_gui()

    renderer = threading.Thread(target=lambda: render_loop(server, frame, stop), daemon=True)
    renderer.start()
    wait_for_stop(stop, args.duration)
    renderer.join(5)
    server.stop()
    return 0


__all__ = ["register"]
