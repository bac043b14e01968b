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
import stat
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


#: What a path that is not a regular file or a folder is, for the messages.
_KINDS = (
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)
#: Folders that `check_output_path` created in this process, removed again by `remove_created_dirs`
#: (a refused command leaves nothing behind).
_CREATED: list[Path] = []


def os_reason(exc: OSError) -> str:
    """A short reason for an OSError (no path, no errno number)."""
    if exc.errno in _REASONS:
        return _REASONS[exc.errno]
    return (exc.strerror or str(exc)).lower()


def path_kind(path: str | os.PathLike[str]) -> str | None:
    """What is at ``path``: None (nothing), "file", "folder" or a special file ("a FIFO (named pipe)", ...).

    Raises `OSError` only where `os.stat` cannot even look the name up (a name too long, a loop of
    links): the callers turn it into their one line with `os_reason`.
    """
    try:
        mode = os.stat(path).st_mode
    except (FileNotFoundError, NotADirectoryError):
        return None
    if stat.S_ISREG(mode):
        return "file"
    if stat.S_ISDIR(mode):
        return "folder"
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def input_problem(path: str | os.PathLike[str]) -> str | None:
    """Why ``path`` cannot be read as an input file (None if it is a regular file): "no such file",
    "is a directory", "is a character device, not a regular file", "file name too long", ...; a
    FIFO or a device is never opened (it could block or never end)."""
    try:
        kind = path_kind(path)
    except OSError as exc:
        return os_reason(exc)
    if kind is None:
        return "no such file"
    if kind == "folder":
        return "is a directory"
    return None if kind == "file" else f"is {kind}, not a regular file"


def remove_created_dirs() -> None:
    """Remove the (still empty) folders `check_output_path` created, deepest first: a command refused
    after its output paths were checked leaves no trace."""
    while _CREATED:
        try:
            _CREATED.pop().rmdir()
        except OSError:
            pass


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
    try:
        kind = path_kind(p)
    except OSError as exc:  # a name over 255 bytes, a path over 4096, a loop of links
        raise CliError(f"{where}: {os_reason(exc)}") from None
    if kind == "folder":
        raise CliError(f"{where}: is a directory")
    if kind not in (None, "file"):  # opening a FIFO blocks until a reader comes; a device never fills
        raise CliError(f"{where}: is {kind}, not a regular file")
    if suffix is not None and p.suffix != suffix:
        raise CliError(f"{where}: must end in {suffix}")
    parent = p.parent
    missing = [d for d in (parent, *parent.parents) if not d.exists()]
    try:
        parent.mkdir(parents=True, exist_ok=True)
        _CREATED.extend(reversed(missing))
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
    try:
        kind = path_kind(p)
    except OSError as exc:
        raise CliError(f"{where}: {os_reason(exc)}") from None
    if kind not in (None, "folder"):
        raise CliError(f"{where}: is {'a file' if kind == 'file' else kind}, not a folder")
    missing = [d for d in (p, *p.parents) if not d.exists()]
    try:
        p.mkdir(parents=True, exist_ok=True)
        _CREATED.extend(reversed(missing))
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


__all__ = [
    "check_output_dir",
    "check_output_path",
    "input_problem",
    "os_reason",
    "path_kind",
    "remove_created_dirs",
]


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


@contextmanager
def writing(flag: str, path: Path) -> Iterator[None]:
    """Write an output checked before the work (``--table`` ...): an OSError while writing it (a disk
    that filled during the work, a file system gone read-only) becomes one line naming the flag, the
    path and the reason (`CliError`, exit 2); `whole` has left nothing at the path."""
    try:
        yield
    except OSError as exc:
        why = os_reason(exc)
        raise CliError(f"{flag} {path}: cannot be written ({why}); nothing was left there") from None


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
