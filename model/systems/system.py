"""`System`: the frozen description of one model at one parameter set, built by `build(params)`.

A System carries everything the integrator, the analysis, the recorder and the live scene need,
and nothing they must look up elsewhere: the packed coefficients, the state layout (names, the
pads as an axis), the trace channels, the declared extra fields (the FD disc's W and W' at its
nodes), and the compiled kernels (the RK4 chunk and the row writer of `schemes.rk4`). The
reduced model (Eq. 9, one Galerkin mode) and the finite-difference disc (Sec. 2.1) are two
Systems (`systems.build`); code that takes a System never asks which.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from stickslip.model.description.params import Params
from stickslip.model.systems.layout import CHANNELS, N_CH, PadAxis

Kernel = Callable[..., Any]


@dataclass(frozen=True, eq=False)
class System:
    """One model at one parameter set (see the module docstring)."""

    kind: str  # "reduced" or "fd"
    params: Params
    par: np.ndarray  # the packed coefficients (read-only), speed law from params
    state_names: tuple[str, ...]
    pads: PadAxis
    #: Extra per-row outputs: name -> columns of the fields block (FD: "w", "wd" at the nodes).
    fields: Mapping[str, slice]
    n_fields: int
    chunk: Kernel  # rk4.make_chunk's kernel
    row_kernel: Kernel  # rk4.make_row's kernel
    #: ds/dt = derivative(t, state, par) as a new array (the analysis' right-hand side).
    derivative: Callable[[float, np.ndarray, np.ndarray], np.ndarray]
    #: The state is (q, q') of a second-order system: q = state[positions], q' = state[velocities].
    positions: tuple[int, ...]
    velocities: tuple[int, ...]
    disc: tuple[int, ...]  # the entries of the disc's displacement (M; the FD nodes' W)
    state0: Callable[[Params], np.ndarray]  # the initial state for params (init, perturb)
    convert: Callable[[np.ndarray, System | None], np.ndarray]  # a state of another system (or 14-state)
    repack: Callable[[Params], np.ndarray]  # the packed coefficients of params in this system's variant
    make: Callable[[Params], System]  # the same model and variant at other parameters
    #: Entries of ``par`` holding the speed law v(t) = v0 + a (t - t_ref), sigma(t_ref) = sigma_ref.
    speed_index: tuple[int, int, int, int]
    variant: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    x_nodes: np.ndarray | None = None  # FD: the nodes' positions along the ring
    #: RK4's check of params.dt on this system's grid (the FD disc's fastest mode: ParamError in one
    #: line; `integration.simulate.Simulator` runs it, an adaptive pair needs none). None: no check.
    rk4_check: Callable[[Params], None] | None = None
    channels: tuple[str, ...] = CHANNELS

    @property
    def n_state(self) -> int:
        return len(self.state_names)

    def initial_state(self) -> np.ndarray:
        return self.state0(self.params)

    def with_speed_law(self, v0: float, decel: float, t_ref: float, sigma_ref: float) -> np.ndarray:
        """A writable copy of the coefficients with the speed law anchored at (t_ref, sigma_ref)."""
        par = self.par.copy()
        i_v0, i_decel, i_t, i_sigma = self.speed_index
        par[i_v0], par[i_decel], par[i_t], par[i_sigma] = v0, decel, t_ref, sigma_ref
        return par

    def speed_law(self, par: np.ndarray) -> tuple[float, float, float, float]:
        """(v0, decel, t_ref, sigma_ref) of a packed array of this system."""
        return tuple(float(par[i]) for i in self.speed_index)  # type: ignore[return-value]

    def rebuild(self, params: Params) -> System:
        """The same model (whatever params.model says) and variant at other parameters."""
        return self.make(params if params.model == self.kind else params.with_(model=self.kind))

    def _row(self, t: float, state: np.ndarray, par: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        out, fields = np.empty(N_CH), np.empty(self.n_fields)
        self.row_kernel(
            t, np.ascontiguousarray(state, dtype=float), self.par if par is None else par, out, fields
        )
        return out, fields

    def trace_row(self, t: float, state: np.ndarray, par: np.ndarray | None = None) -> np.ndarray:
        """The trace row (`CHANNELS`) of one state at time t."""
        return self._row(t, state, par)[0]

    def field_values(self, state: np.ndarray, t: float = 0.0) -> dict[str, np.ndarray]:
        """The declared fields of one state (e.g. W and W' at the FD nodes)."""
        fields = self._row(t, state, None)[1]
        return {name: fields[sl].copy() for name, sl in self.fields.items()}

    def frozen(self, v: float, sigma: float = 0.0) -> np.ndarray:
        """The coefficients of steady sliding (Sec. 2.2): constant speed v, the contact frozen at
        sigma (t = 0), the printed sign law (the pads slide)."""
        par = self.repack(self.params.with_(friction="sgn"))
        i_v0, i_decel, i_t, i_sigma = self.speed_index
        par[i_v0], par[i_decel], par[i_t], par[i_sigma] = v, 0.0, 0.0, sigma
        return par


__all__ = ["System"]
