"""A/B of what recording costs: `bench_recording.py` run in turn for several trees, round by round.

Run:  .venv/bin/python benchmarks/ab_recording.py --rounds 6 . /tmp/base:/tmp/base_shim [...]

Each tree is a checkout (a `git worktree` of another commit); ``DIR:SHIM`` imports it through SHIM,
a directory on PYTHONPATH holding ``stickslip/{model,app}`` symlinks into DIR (as bench_compile.py
does for a stickslip-layout tree). Every round runs ``bench_recording.py --repeats 7`` once per tree,
in the order given, with this interpreter; the table is each round's plain and recorded seconds and
their difference, then per tree the median overhead and ratio over the rounds. This machine's
speed state changes from one hour to the next (the plain run takes 0.20, 0.25 or 0.41 s), so only
trees measured in the same rounds compare.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
from pathlib import Path


def measure(tree: Path, shim: str | None) -> tuple[float, float]:
    """(plain, recorded) seconds of one `bench_recording.py --repeats 7` in ``tree``."""
    env = {**os.environ, **({"PYTHONPATH": shim} if shim else {})}
    cmd = [sys.executable, "benchmarks/bench_recording.py", "--repeats", "7"]
    out = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, check=True).stdout
    plain = re.search(r"without logging\s+([0-9.]+)", out)
    recorded = re.search(r"recorded\s+([0-9.]+)", out)
    if plain is None or recorded is None:
        raise SystemExit(f"bench_recording.py in {tree} said:\n{out}")
    return float(plain.group(1)), float(recorded.group(1))


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("trees", nargs="+", help="DIR or DIR:SHIM")
    ap.add_argument("--rounds", type=int, default=6)
    args = ap.parse_args()
    trees = [(Path(t.split(":")[0]).resolve(), t.split(":")[1] if ":" in t else None) for t in args.trees]
    runs: dict[Path, list[tuple[float, float]]] = {tree: [] for tree, _ in trees}
    for _ in range(args.rounds):
        for tree, shim in trees:
            runs[tree].append(measure(tree, shim))
        last = [(tree.name, *v[-1]) for tree, v in runs.items()]
        print(" | ".join(f"{name} {p:.3f} {r:.3f} ({r - p:+.3f})" for name, p, r in last), flush=True)
    for tree, v in runs.items():
        over = statistics.median(r - p for p, r in v)
        ratio = statistics.median(r / p for p, r in v)
        print(f"{tree}: overhead median {over:.4f} s, ratio median {ratio:.3f} over {len(v)} rounds")


if __name__ == "__main__":
    main()
