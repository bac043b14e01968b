#!/bin/bash
# Side by side: the figures of merit of two checkouts, alternating on one machine.
#
#   benchmarks/ab_trees.sh NEW_TREE OLD_TREE > ab.txt
#
# Each tree is a `git worktree` (git worktree add /tmp/base <commit>). A tree of the stickslip
# layout is imported through a directory of symlinks on PYTHONPATH (the installed editable package
# points at this checkout); an older tree (bare model/ and app/) through PYTHONPATH=TREE.
# Prints bench_reduced and bench_fd (three rounds each, pinned to one core), bench_recording (two
# rounds) and ab_ensemble (interleaved in one process). Cold start: bench_compile.py --tree TREE.
set -u
PY="$(cd "$(dirname "$0")/.." && pwd)/.venv/bin/python"
NEW=$(realpath "$1"); OLD=$(realpath "$2")
path_of() {  # the PYTHONPATH entry that imports this tree's own package
  if grep -q "stickslip.model" "$1/pyproject.toml"; then
    local shim; shim=$(mktemp -d); mkdir -p "$shim/stickslip"
    ln -s "$1/model" "$shim/stickslip/model"; ln -s "$1/app" "$shim/stickslip/app"; echo "$shim"
  else echo "$1"; fi
}
PN=$(path_of "$NEW"); PO=$(path_of "$OLD")
in_new() { (cd "$NEW" && PYTHONPATH="$PN" "$@"); }
in_old() { (cd "$OLD" && PYTHONPATH="$PO" "$@"); }
echo "== warm-up (compile both trees' kernels)"
for t in in_new in_old; do $t "$PY" benchmarks/bench_fd.py --quick >/dev/null 2>&1; $t "$PY" benchmarks/bench_reduced.py --quick >/dev/null 2>&1; done
for i in 1 2 3; do
  echo "== reduced new $i"; in_new taskset -c 0 "$PY" benchmarks/bench_reduced.py --quick 2>&1 | grep "steps/s" | head -3
  echo "== reduced old $i"; in_old taskset -c 0 "$PY" benchmarks/bench_reduced.py --quick 2>&1 | grep "steps/s" | head -3
done
for i in 1 2 3; do
  echo "== fd new $i"; in_new taskset -c 1 "$PY" benchmarks/bench_fd.py --quick 2>&1 | grep "p =  *50 "
  echo "== fd old $i"; in_old taskset -c 1 "$PY" benchmarks/bench_fd.py --quick 2>&1 | grep "p =  *50 "
done
for i in 1 2; do
  echo "== recording new $i"; in_new "$PY" benchmarks/bench_recording.py --repeats 3 2>&1 | tail -3
  echo "== recording old $i"; in_old "$PY" benchmarks/bench_recording.py --repeats 3 2>&1 | tail -3
done
echo "== ensemble"
if grep -q "stickslip.model" "$OLD/pyproject.toml"; then echo "(ab_ensemble needs an old-layout OLD tree)"; else
  in_new env NUMBA_CACHE_DIR="$(mktemp -d)" "$PY" benchmarks/ab_ensemble.py stickslip.model.ensemble.lanes "$OLD:model.ensemble" --repeats 5
fi
