"""Starting the viser server: loopback by default, a busy port is an error (never a silent move)."""

from __future__ import annotations

import argparse
import errno
import logging
import signal
import socket
import threading
import time
from collections.abc import Callable

import viser


class BindError(RuntimeError):
    """The server cannot listen where asked: the message says what failed and what to do."""


class PortBusy(BindError):
    pass


#: Addresses that listen on every interface (the page is then reachable from the network).
WILDCARD = ("0.0.0.0", "::", "")
PORT_MAX = 65535


def _busy(host: str, port: int) -> PortBusy:
    return PortBusy(
        f"port {port} on {host} is busy: choose another with --port N (or --port 0 for any free port)"
    )


def check_bind(host: str, port: int) -> None:
    """Bind host:port locally once (no traffic is sent) and say exactly what fails: BindError.

    A port out of range, a name that does not resolve, an address that is not this
    machine's, a port in use or one that needs privileges: each has its own message.
    """
    if not 0 <= port <= PORT_MAX:
        raise BindError(f"--port {port}: must be an integer in [0, {PORT_MAX}] (0 picks a free port)")
    try:
        family, _, _, _, addr = socket.getaddrinfo(
            host or None, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE
        )[0]
    except (socket.gaierror, UnicodeError) as exc:
        reason = exc.strerror if isinstance(exc, socket.gaierror) else str(exc)
        raise BindError(
            f"--host {host}: cannot resolve this name ({reason}); give an address or a known name"
        ) from None
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(addr)
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise _busy(host, port) from None
            if exc.errno == errno.EADDRNOTAVAIL:
                raise BindError(
                    f"--host {host}: {addr[0]} is not an address of this machine, so nothing can listen "
                    "there; use 127.0.0.1 (this machine only) or one of its own addresses"
                ) from None
            if exc.errno == errno.EACCES:
                raise BindError(
                    f"--port {port}: binding it needs privileges (ports below 1024); use --port 1024 or "
                    "above, or --port 0"
                ) from None
            raise BindError(f"--host {host} --port {port}: cannot listen there ({exc.strerror})") from None


def serve(host: str, port: int) -> viser.ViserServer:
    """A viser server on host:port, checked first by `check_bind`; never silently on another port."""
    check_bind(host, port)
    # a bare TCP probe (a port check, a health check) is no error of ours: websockets would print
    # a multi-line "opening handshake failed" traceback for it
    logging.getLogger("websockets.server").setLevel(logging.CRITICAL)
    server = viser.ViserServer(host=host, port=port, verbose=False)
    if port != 0 and server.get_port() != port:  # viser moved to another port: refuse it
        server.stop()
        raise _busy(host, port)
    return server


def server_url(host: str, port: int) -> str:
    """A URL a browser on this machine can open: loopback for a wildcard host, IPv6 in brackets."""
    if host in WILDCARD:
        host = "127.0.0.1"
    return f"http://[{host}]:{port}" if ":" in host else f"http://{host}:{port}"


def exposure_warning(host: str, port: int) -> str | None:
    """The warning for a host that listens on every interface (None for any other host)."""
    if host not in WILDCARD:
        return None
    return (
        f"--host {host or '(empty)'} serves the page on every network interface with no "
        f"authentication: anyone who can reach this machine can watch and control the run; open "
        f"{server_url(host, port)} here, or http://{socket.gethostname()}:{port} from another "
        "machine (--host 127.0.0.1 keeps it local)"
    )


def serve_args(args: argparse.Namespace) -> viser.ViserServer:
    """`serve` for --host/--port: a BindError becomes a one-line CliError; a wildcard host is warned about."""
    from stickslip.app.options import CliError, warn

    try:
        server = serve(args.host, args.port)
    except BindError as exc:
        raise CliError(str(exc)) from None
    note = exposure_warning(args.host, server.get_port())
    if note:
        warn(args, note)
    return server


EXIT_SIGINT, EXIT_SIGTERM = 130, 143  # 128 + the signal's number, as shells report them


def wait_for_stop(
    stop: threading.Event, duration: float | None, until: Callable[[], bool] | None = None
) -> int:
    """Block until Ctrl-C, SIGTERM, ``duration`` seconds, ``stop`` or ``until()``; sets ``stop``.

    Returns the exit code the command should end with: 130 after Ctrl-C, 143 after SIGTERM,
    else 0 (the caller then closes its recording and stops its server).
    """
    code = 0

    def on_term(*_: object) -> None:
        nonlocal code
        code = EXIT_SIGTERM
        stop.set()

    signal.signal(signal.SIGTERM, on_term)
    try:
        end = None if duration is None else time.monotonic() + duration
        while not stop.is_set() and (end is None or time.monotonic() < end):
            if until is not None and until():
                break
            stop.wait(0.2)
    except KeyboardInterrupt:
        code = EXIT_SIGINT
    stop.set()
    return code
