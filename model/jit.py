"""How every numba kernel of the package is compiled, and why its disk cache is never stale.

Three kinds of compiled function:

* `inline` helpers: ``njit(inline="always")``, never cached on their own; they are compiled
  into the kernel that calls them, so the state stays in registers.
* `leaf` helpers: small elementary functions compiled once and called (LLVM inlines them),
  where numba's IR inlining would cost minutes of compile time (`leaf` says why).
* `kernel` entry points: cached on disk. numba keys a cached kernel on its own file's stamp
  only, yet our kernels inline their neighbours' code (the equations of `systems.reduced`
  into the RK4 chunk of `schemes.rk4` and the lanes of `ensemble.lanes`), and the
  builders of `schemes.rk4` make closures, whose cache key numba takes from the pickled
  closure cells (a random id per process: such a kernel never hits its cache). `Kernels`
  therefore gives each kernel an explicit ``key`` and, as its source stamp, the hash of every
  ``*.py`` of the package: an edit anywhere in the package invalidates every kernel's cache
  entry through numba's own stamp check. Nothing is deleted, and importing does no I/O.

Under ``NUMBA_DISABLE_JIT=1`` both decorators hand back the Python function itself.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from functools import cached_property
from pathlib import Path
from typing import Any, TypeVar

from numba import config, njit
from numba.core.caching import FunctionCache, IndexDataCacheFile

F = TypeVar("F", bound=Callable[..., Any])

#: LLVM fast-math flags for the kernels: fused multiply-add, reciprocal and sign-of-zero
#: freedoms only. No 'nnan'/'ninf': the blow-up check needs NaN.
FAST = {"contract", "arcp", "nsz"}
#: Compilation options of every kernel and helper: numpy's error model (no Python
#: division checks) and FAST.
OPTIONS: dict[str, Any] = {"error_model": "numpy", "fastmath": FAST}


def inline(fn: F) -> F:
    """A helper compiled into its callers (``inline="always"``).

    A module-level helper is also cached for the calls Python makes to it directly (such as
    `systems.reduced.disc_motion` from the Simulator), keyed by its module and name; a closure
    (a builder's helper, several per name) is not: it is only ever compiled into a kernel.
    """
    dispatcher = njit(inline="always", **OPTIONS)(fn)
    if not config.DISABLE_JIT and fn.__closure__ is None and fn.__module__.startswith("stickslip.model"):
        dispatcher._cache = _stable_cache(fn, f"{fn.__module__}.{fn.__qualname__}", KERNELS.stamp)
    return dispatcher


def leaf(fn: F) -> F:
    """A small leaf helper compiled once on its own and called, not inlined into numba's IR.

    numba's ``inline="always"`` copies the callee's IR into every call site, level by level, so
    a deep helper inlined at many sites costs compile time at each (the ensemble's general lane
    step spent 86 of its 105 s compiling in that pass, most in the polynomial exp/log/pow/tanh).
    A leaf is compiled once per signature; LLVM inlines it where it is called (the lanes still
    vectorise: same numbers, same speed, tests/test_ensemble.py and benchmarks/ab_ensemble.py).
    """
    return njit(**OPTIONS)(fn)  # type: ignore[no-any-return]


class Kernels:
    """Cached kernels of one package: each is keyed by name and stamped with the package's sources."""

    def __init__(self, root: Path) -> None:
        self.root = root

    @cached_property
    def stamp(self) -> str:
        """sha256 of every ``*.py`` under the package root (path and contents), computed once."""
        digest = hashlib.sha256()
        for src in sorted(self.root.rglob("*.py")):
            digest.update(str(src.relative_to(self.root)).encode() + b"\0" + src.read_bytes())
        return digest.hexdigest()

    def kernel(self, key: str, **options: Any) -> Callable[[F], F]:
        """A cached entry point named ``key`` (unique in the package), compiled with OPTIONS + options."""

        def decorate(fn: F) -> F:
            dispatcher = njit(**{**OPTIONS, **options})(fn)
            if not config.DISABLE_JIT:
                dispatcher._cache = _stable_cache(fn, key, self.stamp)
            return dispatcher

        return decorate


def _stable_cache(py_func: Callable[..., Any], key: str, stamp: str) -> Any:
    """numba's FunctionCache for ``py_func`` with ``key`` in its file names and index keys and the
    package ``stamp`` as its source stamp (numba drops an index whose stamp differs)."""

    class StableCache(FunctionCache):
        def __init__(self, func: Callable[..., Any]) -> None:
            super().__init__(func)
            base = f"{self._impl.filename_base}-{key}"
            self._cache_file = IndexDataCacheFile(self._cache_path, base, stamp)

        def _index_key(self, sig: Any, codegen: Any) -> tuple[Any, ...]:
            return (sig, codegen.magic_tuple(), key)

    return StableCache(py_func)


#: The kernels of `stickslip.model`.
KERNELS = Kernels(Path(__file__).parent)
kernel = KERNELS.kernel

__all__ = ["FAST", "KERNELS", "OPTIONS", "Kernels", "inline", "kernel", "leaf"]
