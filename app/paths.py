"""Output paths, checked before any work starts.

Every command that writes a file (``run --out``, ``live --record``, ``sweep
--table/--png/--out``, ``reproduce --out``, ``run --wav``) calls
`check_output_path` first, so a bad path costs a second, not the whole
computation, and ends in one line naming the path and the reason (exit 2).
An existing file at the path is overwritten: that is the documented behaviour.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

from stickslip.app.options import CliError

_REASONS = {
    errno.EISDIR: "is a directory",
    errno.EACCES: "permission denied",
    errno.EPERM: "permission denied",
    errno.EROFS: "read-only file system",
    errno.ENOSPC: "no space left on the device",
    errno.EDQUOT: "disk quota exceeded",
    errno.ENAMETOOLONG: "file name too long",
}


def os_reason(exc: OSError) -> str:
    """A short reason for an OSError (no path, no errno number)."""
    if exc.errno in _REASONS:
        return _REASONS[exc.errno]
    return (exc.strerror or str(exc)).lower()


def check_output_path(path: str | os.PathLike[str], suffix: str | None, flag: str) -> Path:
    """Check that ``path`` can be written, creating its missing parent folders; return it.

    ``suffix`` (".rrd", ".png", ...) is required when given; ``flag`` names the
    option in the message (``--out``). The check opens the file the way the
    writer will (an existing file is opened for appending, so its contents stay
    until the writer overwrites it; a new one is created and removed again).
    Raises `CliError` with one line: ``--out PATH: REASON``.
    """
    p = Path(path).expanduser()
    where = f"{flag} {p}"
    if p.is_dir():
        raise CliError(f"{where}: is a directory")
    if suffix is not None and p.suffix != suffix:
        raise CliError(f"{where}: must end in {suffix}")
    parent = p.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise CliError(f"{where}: parent {parent} is not a directory") from None
    except OSError as exc:
        why = os_reason(exc)
        raise CliError(f"{where}: parent {parent} is missing and cannot be created ({why})") from None
    if not parent.is_dir():
        raise CliError(f"{where}: parent {parent} is not a directory")
    existed = p.exists()
    try:
        with open(p, "ab"):
            pass
    except OSError as exc:
        raise CliError(f"{where}: {os_reason(exc)}") from None
    if not existed:
        try:
            p.unlink()
        except OSError:
            pass
    return p


def check_output_dir(path: str | os.PathLike[str], flag: str) -> Path:
    """Check that files can be written in the folder ``path`` (created if missing); return it."""
    p = Path(path).expanduser()
    where = f"{flag} {p}"
    if p.exists() and not p.is_dir():
        raise CliError(f"{where}: is a file, not a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(f"{where}: missing and cannot be created ({os_reason(exc)})") from None
    probe = p / f".stickslip-write-check-{os.getpid()}"
    try:
        with open(probe, "xb"):
            pass
        probe.unlink()
    except OSError as exc:
        raise CliError(f"{where}: {os_reason(exc)}") from None
    return p


__all__ = ["check_output_dir", "check_output_path", "os_reason"]
