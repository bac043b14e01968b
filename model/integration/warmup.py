"""Compiling the numba kernels before the interactive part starts, and saying how long it takes.

The kernels are compiled on first use and cached on disk (`model.jit`: stamped with the package's sources);
a fresh clone or an edited model file pays the compile once. This module answers the three
questions a front end needs to tell the user what is happening:

* `kernels_cached(params)`: are the cache files of every kernel that ``params.model`` needs
  present (then start-up takes about a second)?
* `expected_compile_s(params)`: about how long the compile of the missing kernels takes on
  the project's 2-core machine (`EXPECTED_COMPILE_S[model]` from an empty cache), so a
  message can say "compiling kernels (first start only, about N s)";
* `warm_up(params)`: compile (or load) them now; returns the seconds it took;
* `compile_notice(params)`: the line to show meanwhile (None when cached), the same in
  `stickslip live`'s page and terminal.

Compile time is start-up cost, not simulation speed: front ends time the run after `warm_up`.
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import tempfile
import time

from stickslip.model.analysis.stability import analyse
from stickslip.model.description.params import Params
from stickslip.model.integration.simulate import Simulator
from stickslip.model.systems.build import build

#: (module, function, compile seconds) of the cached kernels each model runs: the RK4 chunk and
#: its trace row, and the reduced right-hand side that the stability analysis (live verdict,
#: Campbell panel) uses. The seconds are each kernel's compile from an empty cache (a separate
#: NUMBA_CACHE_DIR) on the project's 2-core machine with other work beside it (load ~2.5,
#: 2026-12-15; redo with `measure_compile_s`). Loading a cached kernel takes well under 1 s.
KERNELS: dict[str, tuple[tuple[str, str, float], ...]] = {
    "reduced": (
        ("stickslip.model.systems.reduced", "chunk", 21.0),
        ("stickslip.model.systems.reduced", "row", 2.5),
        ("stickslip.model.systems.reduced", "rhs", 4.0),
    ),
    "fd": (
        ("stickslip.model.systems.fd", "chunk", 4.5),
        ("stickslip.model.systems.fd", "row", 5.0),
        ("stickslip.model.systems.reduced", "rhs", 4.0),
    ),
}
#: Seconds `warm_up` takes from an empty cache, per model (the sum of its kernels' seconds).
EXPECTED_COMPILE_S: dict[str, float] = {m: sum(k[2] for k in ks) for m, ks in KERNELS.items()}
LOAD_S = 1.0  # about what loading a fully cached kernel set takes


def _cached(module: str, func: str) -> bool:
    """Whether one kernel has a cache index on disk whose stamp matches the package's sources
    (numba ignores an index with another stamp: `model.jit`)."""
    dispatcher = getattr(importlib.import_module(module), func)
    cache = getattr(dispatcher, "_cache", None)
    index = getattr(cache, "_cache_file", None)
    if index is None:  # NUMBA_DISABLE_JIT: nothing to compile
        return True
    try:
        return bool(index._load_index())
    except OSError:
        return False


def kernels_cached(params: Params) -> bool:
    """True when every kernel that ``params.model`` needs has its numba cache file on disk.

    A present index can still miss an entry for this CPU or signature (then numba compiles
    anyway); an index written before any model source changed does not count.
    """
    return all(_cached(mod, func) for mod, func, _ in KERNELS[params.model])


def expected_compile_s(params: Params) -> float:
    """About how long `warm_up(params)` will take now: the compile seconds of the kernels whose
    cache files are missing, or `LOAD_S` when all are there."""
    missing = sum(s for mod, func, s in KERNELS[params.model] if not _cached(mod, func))
    return missing if missing > 0 else LOAD_S


def compile_notice(params: Params) -> str | None:
    """The line a front end shows while `warm_up(params)` compiles, or None when the kernels
    are cached: "compiling kernels (first start only, about N s)"."""
    if kernels_cached(params):
        return None
    return f"compiling kernels (first start only, about {expected_compile_s(params):.0f} s)"


def warm_up(params: Params, rk4: bool = True) -> float:
    """Compile (or load from the cache) the kernels ``params`` needs; return the seconds taken.

    Writes a trace row, runs a few RK4 steps of the model (not with ``rk4=False``: an adaptive
    run, whose dt RK4 may refuse on a fine FD ring) and one stability analysis; touches no global
    state.
    """

    t0 = time.perf_counter()
    system = build(params)
    system.trace_row(0.0, system.initial_state())
    if rk4:
        Simulator(system, sample_every=1).advance(2)
    analyse(params.with_(model="reduced"), max(params.v, 0.5))
    return time.perf_counter() - t0


def measure_compile_s(model: str) -> float:
    """Time `warm_up` in a fresh interpreter with an empty, throw-away numba cache (for
    refreshing `EXPECTED_COMPILE_S`)."""

    code = (
        "import sys; from stickslip.model.description.params import Params; "
        "from stickslip.model.integration.warmup import warm_up; "
        f"print(warm_up(Params({{'model': {model!r}}})))"
    )
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        cmd = [sys.executable, "-c", code]
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


__all__ = [
    "EXPECTED_COMPILE_S",
    "KERNELS",
    "LOAD_S",
    "compile_notice",
    "expected_compile_s",
    "kernels_cached",
    "measure_compile_s",
    "warm_up",
]
