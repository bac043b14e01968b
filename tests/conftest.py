"""Shared fixtures: default parameters and cached reference runs."""

from __future__ import annotations

import fcntl
import functools
import signal

import pytest

from stickslip.model.description.params import Params
from stickslip.model.integration.simulate import Result, simulate


@functools.cache
def cached_run(v: float, t_end: float = 100.0, sample_every: int = 10, **kw: object) -> Result:
    """A run of the reduced model, shared between tests (runs are deterministic)."""
    return simulate(Params({"v": v, **kw}), t_end=t_end, sample_every=sample_every)


# A suite started in the background without job control (`nohup ... &` in a script) inherits SIGINT
# ignored, and so would every command it starts: the tests that stop `run`/`live`/`replay` with
# Ctrl-C (SIGINT) would then find it ignored. A handled signal is reset to the default in a child
# (exec), so handling it here gives each child Ctrl-C as a user's terminal does.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(scope="session")
def params() -> Params:
    return Params()


@pytest.fixture(scope="session", autouse=True)
def warm_kernels(tmp_path_factory: pytest.TempPathFactory) -> None:
    """Compile the numba kernels once (cache=True writes them to disk), so that the
    subprocesses the tests start (stickslip run/live) load them instead of compiling.

    The suite runs in two pytest-xdist workers (pyproject's addopts): one compiles while the other
    waits on a lock in their shared temporary directory and then loads the kernels from the cache,
    so an empty cache is compiled once, not twice at once."""
    from stickslip.model.analysis.stability import analyse

    shared = tmp_path_factory.getbasetemp().parent  # pytest-N/, the workers' common parent
    with open(shared / "warm_kernels.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            simulate(Params(), t_end=0.01, sample_every=10)
            analyse(Params(), 1.0)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The xdist groups (``--dist loadgroup`` in pyproject's addopts): a test file's tests stay in one
    worker (its module fixtures are computed once), and the five test_browser_* files, each a live
    server and a Chromium, are one group: they run one after another in one worker while the other
    runs the rest (two at once took both cores, and their waits timed out under that load)."""
    for item in items:
        module = item.nodeid.split("::", 1)[0].rsplit("/", 1)[-1].removesuffix(".py")
        item.add_marker(pytest.mark.xdist_group("browser" if module.startswith("test_browser_") else module))
