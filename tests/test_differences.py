"""The one central-difference Jacobian (model/analysis/differences.py): second order in its step,
exact to ~1e-9 at the chosen step, and the same one the linearisation uses."""

from __future__ import annotations

import numpy as np

from stickslip.model.analysis import stability
from stickslip.model.analysis.differences import JACOBIAN_STEP, central_jacobian
from stickslip.model.description.params import Params


def _f(x: np.ndarray) -> np.ndarray:
    return np.array([np.sin(x[0]) * x[1], x[1] ** 3 + np.exp(x[0]), x[0] * x[1] * x[2]])


def _exact(x: np.ndarray) -> np.ndarray:
    return np.array(
        [
            [np.cos(x[0]) * x[1], np.sin(x[0]), 0.0],
            [np.exp(x[0]), 3 * x[1] ** 2, 0.0],
            [x[1] * x[2], x[0] * x[2], x[0] * x[1]],
        ]
    )


def test_central_jacobian_is_second_order_and_accurate_at_its_step() -> None:
    x = np.array([0.7, -1.3, 2.1])
    errs = [np.abs(central_jacobian(_f, x, h) - _exact(x)).max() for h in (1e-2, 5e-3)]
    assert 3.6 < errs[0] / errs[1] < 4.4  # halving h quarters the error: second order
    assert np.abs(central_jacobian(_f, x) - _exact(x)).max() < 1e-8


def test_the_linearisation_is_that_jacobian() -> None:
    """stability.jacobian differentiates the system's field with JACOBIAN_STEP, nothing of its own."""
    params = Params(v=1.0)
    eq = stability.analyse(params, 1.0)
    system = stability.system_of(params)
    par = system.frozen(1.0, 0.0)
    own = central_jacobian(lambda s: system.derivative(0.0, s, par), eq.state, JACOBIAN_STEP)
    assert np.array_equal(eq.jacobian, own)
