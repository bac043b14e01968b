"""The analysis takes a `System` (issue 12): the reduced model and the FD disc through the same
stability code, and the entry points that only the reduced model can serve say so."""

from __future__ import annotations

import numpy as np
import pytest

from stickslip.model.analysis import stability
from stickslip.model.cycles.floquet import floquet
from stickslip.model.description.params import ParamError, Params
from stickslip.model.ensemble.sweep import SweepSpec
from stickslip.model.systems.build import build


@pytest.fixture(scope="module")
def params() -> Params:
    return Params()


def test_reduced_system_and_params_give_the_same_analysis(params: Params) -> None:
    """Params are analysed as the reduced model: a System of it gives the same numbers."""
    system = build(params)
    for v in (1.0, 2.0):
        a, b = stability.analyse(params, v), stability.analyse(system, v)
        np.testing.assert_array_equal(a.jacobian, b.jacobian)
        assert stability.disc_mode(a) == stability.disc_mode(b)
    # an FD Params is still analysed in the reduced model (Section 2.2), as the paper does
    fd_params = params.with_(model="fd")
    same = stability.analyse(fd_params, 1.0).jacobian
    np.testing.assert_array_equal(same, stability.analyse(params, 1.0).jacobian)


def test_fd_system_equilibrium_and_pad_mode(params: Params) -> None:
    """The same stability code on the FD disc: its relative equilibrium solves the FD equations,
    and the pads' x mode and the critical speed agree with the reduced model's (the disc couples
    weakly into the pads' horizontal mode)."""
    fd = build(params.with_(model="fd", p=20))
    v = 1.0
    state = stability.equilibrium(fd, v)
    ds = fd.derivative(0.0, state, fd.frozen(v))
    scale = np.max(np.abs(fd.derivative(0.0, np.zeros_like(state), fd.frozen(v))))
    assert np.max(np.abs(ds)) < 1e-9 * scale
    assert np.all(state[list(fd.velocities)] == 0.0)
    eq_fd, eq_red = stability.analyse(fd, v), stability.analyse(params, v)
    assert eq_fd.jacobian.shape == (fd.n_state, fd.n_state)
    x_fd, x_red = stability.x_mode(params, eq_fd.eigenvalues), stability.x_mode(params, eq_red.eigenvalues)
    assert abs(x_fd - x_red) < 1e-3 * abs(x_red)
    assert x_fd.real > 0.1  # unstable at v = 1, as the paper's 0.22
    # the disc mode is the one most in W: a slow mode, well below the pads' 3.1 Hz
    disc = stability.disc_mode(eq_fd)
    assert 0.0 < disc.imag / (2 * np.pi) < 2.0
    v_fd, v_red = stability.critical_speed(fd, 1.0, 1.5), stability.critical_speed(params, 1.0, 1.5)
    assert v_fd is not None and v_red is not None
    assert abs(v_fd - v_red) < 1e-3


def test_frozen_coefficients_hold_the_speed(params: Params) -> None:
    for system in (build(params), build(params.with_(model="fd", p=20))):
        par = system.frozen(1.7, 0.25)
        assert system.speed_law(par) == (1.7, 0.0, 0.0, 0.25)
        assert system.par.flags.writeable is False and par.flags.writeable


def test_reduced_only_entry_points_take_a_system(params: Params) -> None:
    spec = SweepSpec(base=build(params), speeds=(1.0, 1.2))
    assert spec.base == params
    fd = build(params.with_(model="fd", p=20))
    with pytest.raises(ParamError, match="reduced model"):
        SweepSpec(base=fd, speeds=(1.0,))
    with pytest.raises(ValueError, match="reduced model's ensemble lanes: got a fd System"):
        floquet(fd, 1.0, fd.initial_state())
