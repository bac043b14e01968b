"""Shared fixtures: default parameters and cached reference runs."""

from __future__ import annotations

import functools

import pytest

from stickslip.model.description.params import Params
from stickslip.model.integration.simulate import Result, simulate


@functools.cache
def cached_run(v: float, t_end: float = 100.0, sample_every: int = 10, **kw: object) -> Result:
    """A run of the reduced model, shared between tests (runs are deterministic)."""
    return simulate(Params({"v": v, **kw}), t_end=t_end, sample_every=sample_every)


@pytest.fixture(scope="session")
def params() -> Params:
    return Params()


@pytest.fixture(scope="session", autouse=True)
def warm_kernels() -> None:
    """Compile the numba kernels once (cache=True writes them to disk), so that the
    subprocesses the tests start (stickslip run/live) load them instead of compiling."""
    simulate(Params(), t_end=0.01, sample_every=10)
    from stickslip.model.analysis.stability import analyse

    analyse(Params(), 1.0)
