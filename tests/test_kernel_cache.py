"""model.jit's cached kernels: stamped with the package's sources, so an edit to an inlined
neighbour reaches the cached kernel, and unchanged sources load from the cache (on real
numba caches, in fresh interpreters)."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

INIT = ""
KERNEL = textwrap.dedent(
    """
    from pathlib import Path

    from numba import njit

    from pkg.shape import gain
    from stickslip.model.jit import Kernels

    kernel = Kernels(Path(__file__).parent).kernel

    def make(f):
        @kernel("pkg.run")
        def run(x):
            return f(x)
        return run

    run = make(gain)

    @njit(cache=True)
    def plain(x):
        return gain(x)
    """
)
SHAPE = "from numba import njit\n\n@njit(inline='always')\ndef gain(x):\n    return {k} * x\n"


def _package(root: Path, k: float) -> None:
    pkg = root / "pkg"
    pkg.mkdir(exist_ok=True)
    (pkg / "__init__.py").write_text(INIT)
    (pkg / "kernel.py").write_text(KERNEL)
    (pkg / "shape.py").write_text(SHAPE.format(k=k))


def _run(root: Path, fn: str = "run") -> tuple[float, int]:
    """(the kernel's result, its cache hits) in a fresh interpreter."""
    code = f"from pkg.kernel import {fn}; r = {fn}(1.0); print(r, sum({fn}.stats.cache_hits.values()))"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=root,
        # no .pyc: a source rewritten within the same second at the same size would be served
        # from a stale .pyc (Python checks mtime in seconds and size), whatever numba does
        env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin", "PYTHONDONTWRITEBYTECODE": "1"},
    )  # fmt: skip
    value, hits = out.stdout.split()
    return float(value), int(hits)


def test_an_edit_to_an_inlined_neighbour_reaches_the_cached_kernel(tmp_path: Path) -> None:
    _package(tmp_path, 2.0)
    assert _run(tmp_path) == (2.0, 0)
    assert list((tmp_path / "pkg" / "__pycache__").glob("kernel.make.locals.run-*-pkg.run.nbi"))
    assert _run(tmp_path) == (2.0, 1)  # a closure kernel really loads from the cache
    _package(tmp_path, 3.0)  # only shape.py changes; kernel.py keeps its stamp
    assert _run(tmp_path) == (3.0, 0)
    assert _run(tmp_path) == (3.0, 1)


def test_plain_numba_serves_the_stale_kernel(tmp_path: Path) -> None:
    """Why model.jit exists: numba's own cache looks at the kernel's file only."""
    _package(tmp_path, 2.0)
    assert _run(tmp_path, "plain")[0] == 2.0
    _package(tmp_path, 3.0)
    assert _run(tmp_path, "plain") == (2.0, 1)


def test_importing_the_model_deletes_nothing(tmp_path: Path) -> None:
    caches = sorted(Path(__file__).resolve().parents[1].glob("model/**/__pycache__/*.nb*"))
    subprocess.run([sys.executable, "-c", "import stickslip.model.integration.simulate"], check=True)
    assert all(p.exists() for p in caches)
