"""Benchmark: cold start, the time a newcomer waits for the first result of `run`, `live` and `sweep`
with an empty numba cache (a fresh NUMBA_CACHE_DIR), and with the cache warm.

Run:  .venv/bin/python benchmarks/bench_compile.py [--tree DIR] [--repeats N] [--only run live sweep sweep16]

``--tree`` points at another checkout to time it the same way (e.g. a `git worktree` of an
older commit, whose package is the bare `model`/`app` of before issue 12: detected from its
pyproject.toml; a checkout of the `stickslip` layout is imported through a directory of
symlinks on PYTHONPATH). `live`'s first result is its kernel warm-up (`warm_up`), which the page waits
for before the first frame; `run` is `stickslip run --t-end 1`; `sweep` is a 4-speed sweep of
1 + 1 time units on the in-process executor (narrow lanes: the single-run kernel; no Dask
start-up in it); `sweep16` is the same with 16 independent speeds, a full vector block (the ensemble
kernel).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def layout(tree: Path) -> tuple[str, str, str]:
    """(cli module, params module, warm-up module) of the checkout at ``tree``."""
    if "stickslip.model" in (tree / "pyproject.toml").read_text():
        return "stickslip.app.cli", "stickslip.model.description.params", "stickslip.model.integration.warmup"
    return "app.cli", "model.params", "model.warmup"


def jobs(tree: Path) -> dict[str, list[str]]:
    cli, params, warm = layout(tree)
    py = sys.executable
    return {
        "run": [py, "-m", cli, "run", "--t-end", "1"],
        "live": [py, "-c", f"from {params} import Params; from {warm} import warm_up; warm_up(Params())"],
        "sweep": [py, "-m", cli, "sweep", "--v", "0.8:1.6:4", "--t-transient", "1", "--t-record", "1",
                  "--executor", "prange"],
        "sweep16": [py, "-m", cli, "sweep", "--v", "0.8:1.6:16", "--direction", "independent",
                    "--t-transient", "1", "--t-record", "1",
                    "--executor", "prange"],
    }  # fmt: skip


def import_root(tree: Path) -> Path:
    """A directory to put on PYTHONPATH so that the tree's own package is imported: the tree
    itself (old layout), or a `stickslip/{model,app}` of symlinks into it (the installed
    editable package points at this checkout, not at ``tree``)."""
    if layout(tree)[0] == "app.cli":
        return tree
    shim = Path(tempfile.gettempdir()) / f"stickslip-shim-{abs(hash(str(tree)))}"
    (shim / "stickslip").mkdir(parents=True, exist_ok=True)
    for sub in ("model", "app"):
        link = shim / "stickslip" / sub
        if not link.is_symlink():
            link.symlink_to(tree / sub)
    return shim


def timed(cmd: list[str], tree: Path, cache: str) -> float:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    if tree != ROOT:
        env["PYTHONPATH"] = str(import_root(tree))
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=tree, env=env, check=True, capture_output=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tree", type=Path, default=ROOT)
    ap.add_argument("--repeats", type=int, default=1)
    jobs_ = ["run", "live", "sweep", "sweep16"]
    ap.add_argument("--only", nargs="*", choices=jobs_, help="time only these jobs")
    args = ap.parse_args()
    tree = args.tree.resolve()
    print(f"tree {tree}")
    for name, cmd in jobs(tree).items():
        if args.only and name not in args.only:
            continue
        cold, warm = [], []
        for _ in range(args.repeats):
            with tempfile.TemporaryDirectory() as cache:
                cold.append(timed(cmd, tree, cache))
                warm.append(timed(cmd, tree, cache))
        print(
            f"{name:6s} cold {min(cold):6.1f} s   warm {min(warm):5.1f} s   (best of {args.repeats})",
            flush=True,
        )


if __name__ == "__main__":
    main()
