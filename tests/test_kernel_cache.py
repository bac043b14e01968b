"""The package's guard against stale numba caches (model/__init__.py), on a real cached kernel."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

INIT = "from pathlib import Path\nfrom model import drop_stale_kernel_cache\n{call}\n"
KERNEL = textwrap.dedent(
    """
    from numba import njit
    from pkg.shape import gain

    @njit(cache=True)
    def run(x):
        return gain(x)
    """
)
SHAPE = "from numba import njit\n\n@njit(inline='always')\ndef gain(x):\n    return {k} * x\n"


def _package(root: Path, k: float, guarded: bool) -> None:
    pkg = root / "pkg"
    pkg.mkdir(exist_ok=True)
    call = "drop_stale_kernel_cache(Path(__file__).parent)" if guarded else ""
    (pkg / "__init__.py").write_text(INIT.format(call=call))
    (pkg / "kernel.py").write_text(KERNEL)
    (pkg / "shape.py").write_text(SHAPE.format(k=k))


def _run(root: Path) -> float:
    code = "from pkg.kernel import run; print(run(1.0))"
    env_path = f"{root}:{REPO}"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True,
        # no .pyc: a source rewritten within the same second at the same size would be served
        # from a stale .pyc (Python checks mtime in seconds and size), whatever numba does
        env={"PYTHONPATH": env_path, "PATH": "/usr/bin:/bin", "PYTHONDONTWRITEBYTECODE": "1"},
    )  # fmt: skip
    return float(out.stdout)


def test_an_edit_to_an_inlined_neighbour_reaches_the_cached_kernel(tmp_path: Path) -> None:
    _package(tmp_path, 2.0, guarded=True)
    assert _run(tmp_path) == 2.0
    assert list((tmp_path / "pkg" / "__pycache__").glob("kernel.run-*.nbi"))  # really cached
    _package(tmp_path, 3.0, guarded=True)  # only shape.py changes; kernel.py keeps its stamp
    assert _run(tmp_path) == 3.0


def test_without_the_guard_numba_serves_the_stale_kernel(tmp_path: Path) -> None:
    """Why the guard exists: numba's cache looks at the kernel's own file only."""
    _package(tmp_path, 2.0, guarded=False)
    assert _run(tmp_path) == 2.0
    _package(tmp_path, 3.0, guarded=False)
    assert _run(tmp_path) == 2.0


def test_unchanged_sources_keep_the_cache(tmp_path: Path) -> None:
    _package(tmp_path, 2.0, guarded=True)
    _run(tmp_path)
    files = sorted(p.name for p in (tmp_path / "pkg" / "__pycache__").glob("*.nb*"))
    _run(tmp_path)
    assert sorted(p.name for p in (tmp_path / "pkg" / "__pycache__").glob("*.nb*")) == files != []
