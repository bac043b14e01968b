"""Starting the viser server: loopback by default, a busy port is an error (never a silent move)."""

from __future__ import annotations

import argparse
import signal
import socket
import threading
import time

import viser


class PortBusy(RuntimeError):
    pass


def serve(host: str, port: int) -> viser.ViserServer:
    """A viser server on host:port; refuses a busy port with a message saying how to choose another."""
    if port != 0:
        with socket.socket() as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                s.bind((host, port))
            except OSError:
                raise PortBusy(
                    f"port {port} on {host} is busy: choose another with --port N "
                    "(or --port 0 for any free port)"
                ) from None
    server = viser.ViserServer(host=host, port=port, verbose=False)
    if port != 0 and server.get_port() != port:  # viser moved to another port: refuse it
        server.stop()
        raise PortBusy(
            f"port {port} on {host} is busy: choose another with --port N (or --port 0 for any free port)"
        )
    return server


def serve_args(args: argparse.Namespace):
    from app.cli import CliError

    try:
        return serve(args.host, args.port)
    except PortBusy as exc:
        raise CliError(str(exc)) from None


def wait_for_stop(stop: threading.Event, duration: float | None) -> None:
    """Block until Ctrl-C, SIGTERM or ``duration`` seconds."""
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        end = None if duration is None else time.monotonic() + duration
        while not stop.is_set() and (end is None or time.monotonic() < end):
            stop.wait(0.2)
    except KeyboardInterrupt:
        pass
    stop.set()
