"""Output paths, checked before any work starts.

Every command that writes a file (``run --out``, ``live --record``, ``sweep
--table/--png/--out``, ``reproduce --out``, ``run --wav``) calls
`check_output_path` (or `check_outputs` for a command's output options) first,
so a bad path costs a second, not the whole computation, and ends in one line naming the
path and the reason (exit 2).
An existing file at the path is overwritten: that is the documented behaviour. `whole` is the
atomic writer: a temporary name renamed onto the path once the file is complete.
"""

from __future__ import annotations

import argparse
import errno
import os
from collections.abc import Iterator
from contextlib import contextmanager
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


@contextmanager
def whole(path: Path) -> Iterator[Path]:
    """A temporary name beside ``path``, renamed onto it only once the writer is done.

    An interrupted or failed write leaves no file at ``path`` that looks complete.
    """
    tmp = path.with_name(f".{path.stem}.writing{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def check_outputs(
    args: argparse.Namespace, outputs: tuple[tuple[str, tuple[str, ...]], ...]
) -> dict[str, Path]:
    """The output options ``outputs`` ((option, suffixes), ...) checked (suffix, writable) before any work."""
    out: dict[str, Path] = {}
    for opt, suffixes in outputs:
        path = getattr(args, opt)
        if path is None:
            continue
        if Path(path).suffix not in suffixes:
            raise CliError(f"--{opt} {path}: the file must end in {' or '.join(suffixes)}")
        out[opt] = check_output_path(path, None, f"--{opt}")
    return out
