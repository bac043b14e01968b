"""The physics of stickslip: parameters, friction, the reduced and FD models, integrators,
stability, sweeps. Imports no viewer.

Numba keys a cached kernel on its own source file only, yet the kernels here inline
their neighbours' code (`reduced`'s equations into `integrate`, `ensemble` and `fd`), so an
edit to one file can leave another's cached machine code stale. On import the package
therefore hashes its sources and, when they changed, drops its numba cache files.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

NUMBA_CACHE_SUFFIXES = (".nbi", ".nbc")
STAMP = "sources.sha256"


def drop_stale_kernel_cache(package: Path) -> bool:
    """Delete ``package/__pycache__``'s numba files if the package's ``*.py`` differ from the
    stamped hash, and stamp the new one. Returns whether files were dropped; a read-only
    install is left alone (numba then caches elsewhere)."""
    digest = hashlib.sha256()
    sources = sorted(package.rglob("*.py"))
    for src in sources:
        digest.update(str(src.relative_to(package)).encode() + b"\0" + src.read_bytes())
    cache = package / "__pycache__"
    stamp = cache / STAMP
    try:
        if stamp.read_text() == digest.hexdigest():
            return False
    except OSError:
        pass
    try:
        cache.mkdir(exist_ok=True)
        for folder in {src.parent / "__pycache__" for src in sources}:
            for f in folder.glob("*.nb[ic]"):
                f.unlink(missing_ok=True)
        tmp = cache / f"{STAMP}.{os.getpid()}"
        tmp.write_text(digest.hexdigest())
        os.replace(tmp, stamp)  # atomic: a concurrent import sees the old stamp or the new
    except OSError:
        return False
    return True


drop_stale_kernel_cache(Path(__file__).parent)
