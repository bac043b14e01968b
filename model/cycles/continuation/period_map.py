"""The period map of the stick-slip problem: the reduced model's RK4 as ensemble lanes, frozen contact.

`frozen_par` packs the parameters at constant speed v with the contact frozen at sigma = 0, so the
system is autonomous (as in `stability`); `PeriodMap` runs phi_T of many states side by side
(`ensemble.lanes.run_lanes`), in the full 14-state or restricted to the pads' symmetric subspace
Fix(S) (`continuation.symmetry`), traces one period (`systems.reduced.chunk`), and simulates in Fix(S)
(`run_symmetric`). `continuation.cycles` shoots on it; `floquet` too.

`EventPeriodMap` is the same map on the event-driven flow (`integration.adaptive`: an embedded pair,
the stick law's switches located on its dense output, each lane with its own event times), so that
its central differences are the derivative of the true, piecewise-smooth flow, saltation included.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from stickslip.model.analysis.limits import MAX_ABS
from stickslip.model.cycles.continuation.symmetry import bases
from stickslip.model.description.friction import LAW_CODES
from stickslip.model.description.params import ParamError, Params
from stickslip.model.ensemble.lanes import run_lanes
from stickslip.model.integration.adaptive import ADVANCE, CODE_L, CODE_U, EVENTS, N_STATS
from stickslip.model.integration.modes import frozen_pack
from stickslip.model.integration.tolerances import (
    SHOOTING_ATOL,
    SHOOTING_RTOL,
    SHOOTING_RTOL_MAX,
    check_integrator,
    check_tolerances,
)
from stickslip.model.schemes.embedded import ERR_FLOOR
from stickslip.model.systems import reduced
from stickslip.model.systems.layout import N_CH
from stickslip.model.systems.reduced import LENGTH, pack

FROZEN_LENGTH = 1e300  # the kinematics' ring length: sigma / L = 0, the contact stays at sigma = 0
SYMMETRIC_CHUNK = 1.0  # `run_symmetric` projects onto Fix(S) after every this many time units


def frozen_par(params: Params, v: float) -> np.ndarray:
    """Packed parameters at constant speed v with the contact frozen at sigma = 0."""
    par = pack(params, v0=v, decel=0.0, t_ref=0.0, sigma_ref=0.0)
    par[LENGTH] = FROZEN_LENGTH
    return par


class PeriodMap:
    """phi_T of the frozen-contact reduced model at speed v (one per lane), RK4 with dt = T / n <= dt_max
    as ensemble lanes; called on coordinates u of Fix(S) it is u -> E^T phi_T(E u)."""

    def __init__(self, params: Params) -> None:
        self.params = params
        self.dt_max = params.dt
        self.e_sym, self.e_anti = bases()

    def steps(self, period: float) -> int:
        """n = ceil(T / dt_max): the map is smooth in T between multiples of dt_max (a Newton solve
        moves T by ~1e-9, and the map of a point is the same whoever runs it)."""
        return math.ceil(period / self.dt_max)

    def par(self, v: float) -> np.ndarray:
        return frozen_par(self.params, v)

    def full(self, states: np.ndarray, period: float, vs: np.ndarray) -> np.ndarray:
        """phi_T of full 14-states (n, 14), lane i at speed vs[i]."""
        n = self.steps(period)
        pars = np.stack([self.par(float(v)) for v in vs])
        return run_lanes(states, pars, period / n, 0, n, narrow=False, threads=1).final_state

    def __call__(self, u: np.ndarray, period: float, vs: np.ndarray) -> np.ndarray:
        return self.full(u @ self.e_sym.T, period, vs) @ self.e_sym

    def field_full(self, x: np.ndarray, v: float) -> np.ndarray:
        return reduced.field(0.0, x, self.par(v))[0]

    def field(self, u: np.ndarray, v: float) -> np.ndarray:
        return self.field_full(self.e_sym @ u, v) @ self.e_sym

    def run_symmetric(self, x: np.ndarray, v: float, t_run: float, t_record: float) -> tuple[np.ndarray, Any]:
        """Simulation in Fix(S): the same RK4 lanes, the state projected onto Fix(S) after every
        SYMMETRIC_CHUNK time units for t_run, then t_record more recorded (`run_lanes`' summary of
        the window). Returns (final state, summary): brute force on the map the shooting closes."""
        project = self.e_sym @ self.e_sym.T
        n = math.ceil(SYMMETRIC_CHUNK / self.dt_max)
        par = self.par(v)[None]
        state = project @ np.asarray(x, dtype=float)
        for _ in range(math.ceil(t_run / SYMMETRIC_CHUNK)):
            state = project @ run_lanes(state[None], par, self.dt_max, 0, n, threads=1).final_state[0]
        run = run_lanes(state[None], par, self.dt_max, 0, math.ceil(t_record / self.dt_max), threads=1)
        return run.final_state[0], run.summaries[0]

    def trace(self, x: np.ndarray, period: float, v: float, samples: int) -> np.ndarray:
        """Trace rows (`layout.CHANNELS`) of one period from x: samples + 1 rows, t from 0 to T."""
        k = max(1, math.ceil(period / (samples * self.dt_max)))
        n = samples * k
        out = np.empty((samples, N_CH))
        state = np.array(x, dtype=float)
        first = np.empty((1, N_CH))
        reduced.row(0.0, state, self.par(v), first[0], np.empty(0))
        reduced.chunk(state, 0.0, 0, period / n, n, k, self.par(v), out, np.empty((samples, 0)), MAX_ABS)
        return np.vstack([first, out])


class EventPeriodMap(PeriodMap):
    """phi_T of the frozen-contact reduced model by the event-driven flow (`integration.adaptive`):
    each lane is one run of the pair ``integrator`` at (rtol, atol), from t = 0 with its modes taken
    from its own state, its switches located to `adaptive.ROOT_TOL` on the dense output. The map is
    smooth in x, T and v between switches and differentiable across them (each lane's event times
    move with it), up to the error test's ~rtol: central differences of it hold the saltation."""

    def __init__(self, params: Params, integrator: str = "dop853", rtol: float = SHOOTING_RTOL,
                 atol: float = SHOOTING_ATOL) -> None:  # fmt: skip
        super().__init__(params)
        if integrator not in ADVANCE:
            raise ParamError(
                f"integrator={integrator!r}: the event-driven map runs one of {', '.join(ADVANCE)}"
            )
        if params.friction not in ("tanh", "stick"):
            raise ParamError(f"friction={params.friction}: the event-driven map runs the tanh or stick law")
        check_tolerances(rtol, atol)
        self.integrator, self.rtol, self.atol = integrator, float(rtol), float(atol)
        self.law = LAW_CODES[params.friction]
        self.counts = np.zeros(N_STATS, dtype=np.int64)  # every lane's, summed (`stats`)

    def _run(
        self, x: np.ndarray, period: float, v: float, sample_t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """One lane: (the state after ``period``, the trace rows at ``sample_t``)."""
        y, rows, _, _ = self._advance(x, period, v, sample_t)
        return y, rows

    def _advance(
        self, x: np.ndarray, t_end: float, v: float, sample_t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, int, tuple[int, int]]:
        """One lane from t = 0 to t_end: (state, trace rows at ``sample_t``, switches located on the
        way, the pads' region codes at t_end: `modes.region`)."""
        y = np.array(x, dtype=float)
        ctl = np.array([0.0, self.dt_max, ERR_FLOOR, -1.0, -1.0])
        counts = np.zeros(N_STATS, dtype=np.int64)
        out = np.empty((sample_t.size, N_CH))
        rows, status = ADVANCE[self.integrator](
            y, ctl, frozen_pack(self.par(v), self.law), t_end, sample_t, out, np.empty((sample_t.size, 0)),
            counts, MAX_ABS, self.rtol, self.atol,
        )  # fmt: skip
        self.counts += counts
        if status:
            raise FloatingPointError(f"the event-driven flow failed at v={v:g} (status {int(status)})")
        return y, out[:rows], int(counts[EVENTS]), (int(ctl[CODE_U]), int(ctl[CODE_L]))

    def switches_until(
        self, x: np.ndarray, t_end: float, v: float
    ) -> tuple[np.ndarray, int, tuple[int, int]]:
        """The state at t_end from x, how many switches the flow located before it (each pad's region
        change counts one) and the pads' region codes there (`modes.region`)."""
        y, _, n, codes = self._advance(x, t_end, v, np.empty(0))
        return y, n, codes

    def full(self, states: np.ndarray, period: float, vs: np.ndarray) -> np.ndarray:
        """phi_T of full 14-states (n, 14), lane i at speed vs[i], each its own event-driven run."""
        none = np.empty(0)
        return np.array(
            [self._run(x, period, float(v), none)[0] for x, v in zip(np.atleast_2d(states), vs, strict=True)]
        )

    def trace(self, x: np.ndarray, period: float, v: float, samples: int) -> np.ndarray:
        """Trace rows of one period from x by the event-driven flow: samples + 1 rows, t from 0 to T."""
        first = np.empty((1, N_CH))
        reduced.row(0.0, np.array(x, dtype=float), self.par(v), first[0], np.empty(0))
        ts = np.linspace(0.0, period, samples + 1)[1:]
        ts[-1] = period
        return np.vstack([first, self._run(x, period, v, ts)[1]])

    def events(self) -> int:
        """The switches located so far, over every lane run."""
        return int(self.counts[EVENTS])


def make_period_map(params: Params, integrator: str = "rk4", rtol: float = SHOOTING_RTOL,
               atol: float = SHOOTING_ATOL) -> PeriodMap:  # fmt: skip
    """The period map the shooting closes: RK4 lanes (``rk4``, dt = T / n) or the event-driven flow
    of an adaptive pair (`EventPeriodMap`; rtol at most SHOOTING_RTOL_MAX, its Jacobians being
    central differences of the map)."""
    check_integrator(integrator)
    if integrator == "rk4":
        return PeriodMap(params)
    check_tolerances(rtol, atol)
    if rtol > SHOOTING_RTOL_MAX:
        raise ParamError(
            f"rtol={rtol:g}: the shooting needs rtol <= {SHOOTING_RTOL_MAX:g} (its Jacobians are central "
            "differences of the flow map, each lane its own adaptive run)"
        )
    return EventPeriodMap(params, integrator, rtol, atol)


__all__ = ["FROZEN_LENGTH", "SYMMETRIC_CHUNK", "EventPeriodMap", "PeriodMap", "frozen_par", "make_period_map"]
