"""Starting the viser server: loopback by default, a busy port is an error (never a silent move)."""

from __future__ import annotations

import argparse
import errno
import ipaddress
import logging
import socket
import threading
import time
from collections.abc import Callable
from contextlib import nullcontext

import viser

from stickslip.app.options import CliError, warn
from stickslip.app.signals import Interrupts


class BindError(RuntimeError):
    """The server cannot listen where asked: the message says what failed and what to do."""


class PortBusy(BindError):
    pass


PORT_MAX = 65535
#: How long `serve` waits for viser's server thread to listen before calling the address unusable
#: (viser waits forever when every bind of its own fails).
START_TIMEOUT_S = 60.0


def _busy(host: str, port: int) -> PortBusy:
    return PortBusy(
        f"port {port} on {host} is busy: choose another with --port N (or --port 0 for any free port)"
    )


def resolve(host: str, port: int) -> list[tuple[int, tuple]]:
    """The (family, address) pairs a server on host:port listens on, as asyncio resolves them
    (``getaddrinfo`` with AI_PASSIVE; an empty host is every interface): BindError if none."""
    try:
        infos = socket.getaddrinfo(host or None, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except (socket.gaierror, UnicodeError) as exc:
        reason = exc.strerror if isinstance(exc, socket.gaierror) else str(exc)
        raise BindError(
            f"--host {host}: cannot resolve this name ({reason}); give an address or a known name"
        ) from None
    return list(dict.fromkeys((family, addr) for family, _, _, _, addr in infos))


def is_unspecified(address: str) -> bool:
    """Whether a numeric address listens on every interface (0.0.0.0, ::, and an IPv4-mapped 0.0.0.0)."""
    ip = ipaddress.ip_address(address.split("%")[0])
    mapped = getattr(ip, "ipv4_mapped", None)
    return ip.is_unspecified or (mapped is not None and mapped.is_unspecified)


def check_bind(host: str, port: int) -> None:
    """Bind host:port locally once (no traffic is sent), every address it resolves to and with the
    socket options the server's asyncio uses (SO_REUSEADDR; IPV6_V6ONLY on IPv6), and say exactly
    what fails: BindError.

    A port out of range, a name that does not resolve, an address that is not this
    machine's, one an IPv6 socket cannot take (an IPv4-mapped ``::ffff:a.b.c.d``), a port in use
    or one that needs privileges: each has its own message.
    """
    if not 0 <= port <= PORT_MAX:
        raise BindError(f"--port {port}: must be an integer in [0, {PORT_MAX}] (0 picks a free port)")
    for family, addr in resolve(host, port):
        with socket.socket(family, socket.SOCK_STREAM) as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            if family == socket.AF_INET6:
                s.setsockopt(socket.IPPROTO_IPV6, socket.IPV6_V6ONLY, 1)
            try:
                s.bind(addr)
            except OSError as exc:
                raise _bind_error(host, port, addr[0], exc) from None


def _bind_error(host: str, port: int, address: str, exc: OSError) -> BindError:
    if exc.errno == errno.EADDRINUSE:
        return _busy(host, port)
    if exc.errno == errno.EADDRNOTAVAIL:
        return BindError(
            f"--host {host}: {address} is not an address of this machine, so nothing can listen "
            "there; use 127.0.0.1 (this machine only) or one of its own addresses"
        )
    if exc.errno == errno.EACCES:
        return BindError(
            f"--port {port}: binding it needs privileges (ports below 1024); use --port 1024 or "
            "above, or --port 0"
        )
    ip = ipaddress.ip_address(address.split("%")[0])
    mapped = getattr(ip, "ipv4_mapped", None)
    if mapped is not None:
        return BindError(
            f"--host {host}: an IPv4-mapped IPv6 address, which the server's IPv6-only socket cannot "
            f"listen on; give the IPv4 address {mapped} instead"
        )
    return BindError(f"--host {host} --port {port}: cannot listen there ({exc.strerror})")


def serve(host: str, port: int) -> viser.ViserServer:
    """A viser server on host:port, checked first by `check_bind`; never silently on another port."""
    check_bind(host, port)
    # a bare TCP probe (a port check, a health check) is no error of ours: websockets would print
    # a multi-line "opening handshake failed" traceback for it
    logging.getLogger("websockets.server").setLevel(logging.CRITICAL)
    server = _start_viser(host, port)
    if port != 0 and server.get_port() != port:  # viser moved to another port: refuse it
        server.stop()
        raise _busy(host, port)
    return server


def _start_viser(host: str, port: int) -> viser.ViserServer:
    """viser's server, started in a daemon thread so that a bind viser cannot make (it then retries
    1000 ports and waits forever) ends in a BindError after `START_TIMEOUT_S`, not a hang."""
    made: list[viser.ViserServer] = []
    starting = threading.Thread(
        target=lambda: made.append(viser.ViserServer(host=host, port=port, verbose=False)), daemon=True
    )
    starting.start()
    starting.join(START_TIMEOUT_S)
    if not made:
        raise BindError(f"--host {host} --port {port}: the server did not start listening there")
    return made[0]


def listens_everywhere(host: str) -> bool:
    """Whether ``host`` (any spelling: ``0``, ``0.0``, ``::0``, ``::ffff:0.0.0.0``, empty) resolves to an
    address that listens on every interface."""
    try:
        return any(is_unspecified(str(addr[0])) for _, addr in resolve(host, 0))
    except BindError:
        return False


def server_url(host: str, port: int) -> str:
    """A URL a browser on this machine can open: loopback for a wildcard host, IPv6 in brackets."""
    if listens_everywhere(host):
        host = "127.0.0.1"
    return f"http://[{host}]:{port}" if ":" in host else f"http://{host}:{port}"


def exposure_warning(host: str, port: int) -> str | None:
    """The warning for a host that listens on every interface (None for any other host)."""
    if not listens_everywhere(host):
        return None
    return (
        f"--host {host or '(empty)'} serves the page on every network interface with no "
        f"authentication: anyone who can reach this machine can watch and control the run; open "
        f"{server_url(host, port)} here, or http://{socket.gethostname()}:{port} from another "
        "machine (--host 127.0.0.1 keeps it local)"
    )


def serve_args(args: argparse.Namespace) -> viser.ViserServer:
    """`serve` for --host/--port: a BindError becomes a one-line CliError; a wildcard host is warned about."""

    try:
        server = serve(args.host, args.port)
    except BindError as exc:
        raise CliError(str(exc)) from None
    note = exposure_warning(args.host, server.get_port())
    if note:
        warn(args, note)
    return server


def wait_for_stop(
    stop: threading.Event,
    duration: float | None,
    until: Callable[[], bool] | None = None,
    interrupts: Interrupts | None = None,
) -> int:
    """Block until Ctrl-C, SIGTERM, ``duration`` seconds, ``stop`` or ``until()``; sets ``stop``.

    The signals are app/signals.py's: inside ``interrupts`` (the command's, or one of its own)
    SIGTERM arrives as KeyboardInterrupt like Ctrl-C. Returns the exit code the command should end
    with: 130 after Ctrl-C, 143 after SIGTERM, else 0; the caller then closes its recording and
    stops its server, with a later SIGTERM only kept (`Interrupts.settle`), so that it finishes.
    """
    code = 0
    with nullcontext(interrupts) if interrupts is not None else Interrupts() as signals:
        try:
            end = None if duration is None else time.monotonic() + duration
            while not stop.is_set() and (end is None or time.monotonic() < end):
                if until is not None and until():
                    break
                stop.wait(0.2)
        except KeyboardInterrupt:
            code = signals.code
        signals.settle()
    stop.set()
    return code
