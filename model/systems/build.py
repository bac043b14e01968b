"""`build(params)`: the `System` of ``params.model`` (the reduced model or the FD disc).

The one place that knows both models: it packs the coefficients, declares the state layout
and the fields, and hands over the compiled kernels of `systems.reduced` and `systems.fd`.
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Any

import numpy as np

from stickslip.model.description.params import Params
from stickslip.model.systems import fd, reduced
from stickslip.model.systems.layout import IM, N_DOF, N_STATE, STATE_NAMES, PadAxis
from stickslip.model.systems.states import initial_state
from stickslip.model.systems.system import System

SPEED_INDEX = (reduced.V0, reduced.DECEL, reduced.T_REF, reduced.S_REF)  # the same in both packs


def _read_only(par: np.ndarray) -> np.ndarray:
    par.flags.writeable = False
    return par


def _reduced_derivative(t: float, state: np.ndarray, par: np.ndarray) -> np.ndarray:
    return reduced.field(t, state, par)[0]


def _fd_derivative(t: float, state: np.ndarray, par: np.ndarray) -> np.ndarray:
    return fd.rhs_array(t, np.ascontiguousarray(state, dtype=float), par)


def reduced_system(params: Params) -> System:
    """The reduced model (Eqs. 4, 9): a 14-state, no fields."""

    def convert(state: np.ndarray, other: System | None = None) -> np.ndarray:
        state = np.array(state, dtype=float)
        if state.shape != (N_STATE,):
            raise ValueError(f"state has {state.size} entries: the reduced model needs {N_STATE}")
        return state

    return System(
        kind="reduced", params=params, par=_read_only(reduced.pack(params)), state_names=STATE_NAMES,
        pads=PadAxis.of(STATE_NAMES), fields={}, n_fields=0, chunk=reduced.chunk, row_kernel=reduced.row,
        derivative=_reduced_derivative, positions=tuple(range(N_DOF)),
        velocities=tuple(range(N_DOF, N_STATE)), disc=(IM,), state0=initial_state, convert=convert,
        repack=reduced.pack, make=reduced_system, speed_index=SPEED_INDEX,
    )  # fmt: skip


def fd_system(params: Params, coupled: bool = True, load: float = 0.0) -> System:
    """The FD disc (Eqs. 4, 5, 7) in the variant of Eq. (5) that params names (frame,
    fd_stencil, fd_contact); ``coupled=False`` with ``load`` runs Sec. 2.1's moving load alone.
    Fields: W and W' at the p nodes. RK4's dt limit on the grid is the System's ``rk4_check``
    (an adaptive pair is held to none: its dt is only the sample grid)."""
    p = int(params.p)
    x_nodes = np.arange(p) * (params.l / p)
    n_state = fd.N_PAD_STATE + 2 * p

    def repack(prm: Params) -> np.ndarray:
        return fd.fd_pack(prm, coupled=coupled, load=load)

    def state0(prm: Params) -> np.ndarray:
        return fd.from_reduced(initial_state(prm), x_nodes, prm.l)

    def convert(state: np.ndarray, other: System | None = None) -> np.ndarray:
        state = np.array(state, dtype=float)
        if state.size == N_STATE:
            return fd.from_reduced(state, x_nodes, params.l)
        if other is not None and other.kind == "fd" and state.size != n_state:  # p changed: regrid
            q = (state.size - fd.W0) // 2
            w, wd = state[fd.W0 : fd.W0 + q], state[fd.W0 + q :]
            return np.concatenate([state[: fd.W0], fd.resample(w, p), fd.resample(wd, p)])
        if state.size != n_state:
            raise ValueError(f"state has {state.size} entries: the FD model at p={p} needs {n_state}")
        return state

    def make(prm: Params) -> System:
        return fd_system(prm, coupled, load)

    names = fd.state_names(p)
    positions, velocities = fd.position_velocity_indices(p)
    return System(
        kind="fd", params=params, par=_read_only(repack(params)), state_names=names, pads=PadAxis.of(names),
        fields=MappingProxyType({"w": slice(0, p), "wd": slice(p, 2 * p)}), n_fields=2 * p,
        chunk=fd.chunk, row_kernel=fd.row, derivative=_fd_derivative, positions=positions,
        velocities=velocities, disc=tuple(range(fd.W0, fd.W0 + p)),
        state0=state0, convert=convert, repack=repack, make=make,
        speed_index=SPEED_INDEX, variant=MappingProxyType({"coupled": coupled, "load": load}),
        x_nodes=x_nodes, rk4_check=fd.check_step,
    )  # fmt: skip


def build(params: Params, **variant: Any) -> System:
    """The System for ``params.model``; ``variant`` passes the FD disc's ``coupled`` and ``load``."""
    if params.model == "fd":
        return fd_system(params, **variant)
    if variant:
        raise ValueError(f"the reduced model has no variants (got {', '.join(variant)})")
    return reduced_system(params)


__all__ = ["build", "fd_system", "reduced_system"]
