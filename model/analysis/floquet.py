"""Floquet multipliers of a stick-slip limit cycle: is the cycle itself stable?

The linear analysis (`stickslip.model.analysis.stability`) says where the relative equilibrium
loses stability; this says where the periodic orbit does. As there, the contact
is frozen (sigma = 0) so the system is autonomous, and the sign function is the
regularised one (``tanh``, smooth, so the monodromy matrix exists). The orbit is
found by Newton shooting on (x*, T) with the phase condition dx_u/dt = 0 (the
Poincare section of Fig. 8); the monodromy matrix d phi_T / d x* comes from
central differences, all 28 perturbed runs side by side as ensemble lanes
(`stickslip.model.ensemble.lanes.run_lanes`). One multiplier is 1 (the phase along the orbit);
the cycle is stable when all the others lie inside the unit circle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stickslip.model.analysis.regime import Regime
from stickslip.model.description.params import Params
from stickslip.model.systems.layout import N_AUX
from stickslip.model.systems.reduced import LENGTH, N_STATE, V0, pack
from stickslip.model.systems.system import System

IXD = 7  # x_u' : the section dx_u/dt = 0
#: A cycle's multipliers are declared only when the shooting closes the orbit to this share of its
#: scale (the residual) and the stability margin |1 - max |mu|| exceeds MARGIN_FACTOR times the
#: monodromy's own error (the trivial multiplier's |mu - 1|).
RESIDUAL_MAX = 1e-3
MARGIN_FACTOR = 10.0
#: How long `cycle_multipliers` lets a cycle settle first: the residual is 8.9e-3 of the orbit's
#: scale after 30 time units, 1.4e-3 after 300, 8.5e-4 after 1000 (v = 1, material frame).
T_SETTLE = 1000.0
FROZEN_LENGTH = 1e300  # the kinematics' ring length: sigma / L = 0, the contact stays at sigma = 0


@dataclass(frozen=True)
class Floquet:
    """The multipliers of one limit cycle at speed v."""

    v: float
    period: float
    multipliers: np.ndarray  # all 14, largest modulus first, the trivial one included
    trivial: complex  # the one nearest 1 (its distance from 1 measures the accuracy)
    residual: float  # |phi_T(x*) - x*| at the converged orbit
    orbit_point: np.ndarray  # x* on the section

    @property
    def nontrivial(self) -> np.ndarray:
        k = int(np.argmin(np.abs(self.multipliers - self.trivial)))
        return np.delete(self.multipliers, k)

    @property
    def max_modulus(self) -> float:
        """The largest nontrivial |mu|: below 1, the cycle is stable."""
        return float(np.max(np.abs(self.nontrivial)))

    @property
    def stable(self) -> bool:
        return self.max_modulus < 1.0

    @property
    def converged(self) -> bool:
        """The orbit closes to RESIDUAL_MAX and the margin is beyond the monodromy's error."""
        margin = abs(1.0 - self.max_modulus)
        return self.residual < RESIDUAL_MAX and margin > MARGIN_FACTOR * abs(self.trivial - 1.0)

    @property
    def verdict(self) -> bool | None:
        """`stable` where the shooting has `converged`, else None (not declared)."""
        return self.stable if self.converged else None


def frozen_par(params: Params, v: float) -> np.ndarray:
    """Packed parameters at constant speed v with the contact frozen at sigma = 0."""
    par = pack(params, v0=v, decel=0.0, t_ref=0.0, sigma_ref=0.0)
    par[LENGTH] = FROZEN_LENGTH
    return par


def _flow(states: np.ndarray, par: np.ndarray, period: float, dt_max: float):
    """phi_T of each row of ``states``: n RK4 steps of dt = T / n <= dt_max, side by side."""
    from stickslip.model.ensemble.lanes import BLOCK, run_lanes

    n = max(2, math.ceil(period / dt_max))
    pars = np.repeat(par[None, :], len(states), axis=0)
    run = run_lanes(states, pars, period / n, 0, n, narrow=len(states) < BLOCK)
    return run.final_state, run


def _settle(state: np.ndarray, par: np.ndarray, dt: float, t_settle: float) -> tuple[np.ndarray, float]:
    """Run onto the cycle; return a point near the section and a first guess of the period."""
    from stickslip.model.ensemble.lanes import run_lanes

    n = round(t_settle / dt)
    run = run_lanes(state[None, :], par[None, :], dt, n // 2, n - n // 2, narrow=True)
    if run.summaries[0].regime in (Regime.STEADY, Regime.DECAYING, Regime.BLOWUP):
        raise ValueError(f"no limit cycle: the run is {run.summaries[0].regime} at v = {par[V0]:g}")
    hz = run.summaries[0].dominant_hz
    return run.final_state[0], 1.0 / hz if hz else math.nan


def _to_section(state: np.ndarray, par: np.ndarray, dt: float, t_max: float) -> tuple[np.ndarray, float]:
    """Integrate to the next maximum of x_u (dx_u/dt from + to -), refined by secant steps."""
    from stickslip.model.ensemble.lanes import run_lanes

    def run(s: np.ndarray, h: float, n: int):
        return run_lanes(s[None, :], par[None, :], h, 0, n, narrow=True)

    scan = run(state, dt, math.ceil(t_max / dt))
    t, kind = scan.fig8_t[0], scan.fig8_kind[0]
    later = np.nonzero((kind > 0) & (t > 10.0 * dt))[0]
    if len(later) == 0:
        raise ValueError("no maximum of x_u found: not a stick-slip cycle")
    k = int(t[later[0]] / dt)
    s = run(state, dt, k).final_state[0] if k > 0 else state.copy()
    for _ in range(3):  # the linear estimate may be a step off
        nxt = run(s, dt, 1).final_state[0]
        if s[IXD] > 0.0 >= nxt[IXD]:
            break
        if s[IXD] <= 0.0:
            k -= 1
            s = run(state, dt, k).final_state[0]
        else:
            k += 1
            s = nxt
    lo, hi, f_lo, f_hi = 0.0, dt, s[IXD], nxt[IXD]
    h = dt
    for _ in range(40):  # secant / regula falsi on the last, fractional step
        h = lo - f_lo * (hi - lo) / (f_hi - f_lo)
        f = run(s, h, 1).final_state[0][IXD]
        if abs(f) < 1e-14 or hi - lo < 1e-16:
            break
        if f > 0.0:
            lo, f_lo = h, f
        else:
            hi, f_hi = h, f
    return run(s, h, 1).final_state[0], k * dt + h


def floquet(
    model: System | Params,
    v: float,
    state: np.ndarray,
    t_settle: float = 30.0,
    newton_steps: int = 8,
    tol: float = 1e-11,
    rel_eps: float = 1e-7,
) -> Floquet:
    """The Floquet multipliers of the limit cycle through (or near) ``state`` at speed v.

    ``state`` is any point attracted to the cycle (e.g. a sweep's final state);
    params are switched to the ``tanh`` sign law. Newton shooting with
    backtracking; ``residual`` says how periodic the orbit found is. It stalls at
    ~1e-2 of the state's scale (t_settle = 30) to ~1e-3 (t_settle >= 300) because the
    orbit is not isolated: the two pads' cycles are coupled only weakly (through the
    disc mode), their relative phase is a nearly neutral direction (|mu| ~ 0.9994) and
    it keeps drifting however long the run settles (at v = 1, x_l' at the section is
    -0.07, -0.13, -0.41, -1.0 after 30, 300, 1000, 3000 time units), so the motion is
    close to a torus of two stick-slip cycles. The multipliers are still well defined
    to ~1e-5 (the trivial one's distance from 1), which is what a sweep uses.

    ``model`` is a System of the reduced model (the flow runs as ensemble lanes) or its Params.
    """
    if isinstance(model, System):
        if model.kind != "reduced":
            raise ValueError(f"floquet runs the reduced model's ensemble lanes: got a {model.kind} System")
        model = model.params
    p = model.with_(friction="tanh", v=v, decel=0.0)
    par = frozen_par(p, v)
    dt = p.dt
    s, period = _settle(np.asarray(state, dtype=float), par, dt, t_settle)
    x, _ = _to_section(s, par, dt, 5.0 * period if math.isfinite(period) else 50.0)
    x2, period = _to_section(x, par, dt, 5.0 * period if math.isfinite(period) else 50.0)
    x = x2
    from stickslip.model.systems.reduced import rhs

    scale = np.maximum(np.abs(x), 1e-2)
    eps = rel_eps * scale

    def misfit(x: np.ndarray, period: float) -> float:
        end, _ = _flow(x[None, :], par, period, dt)
        return float(max(np.max(np.abs(end[0] - x) / scale), abs(x[IXD]) / scale[IXD]))

    residual = math.inf
    for _ in range(newton_steps):
        plus = x[None, :] + np.diag(eps)
        minus = x[None, :] - np.diag(eps)
        ends, _ = _flow(np.vstack([x, plus, minus]), par, period, dt)
        end, mono = ends[0], (ends[1 : 1 + N_STATE] - ends[1 + N_STATE :]).T / (2.0 * eps)
        g = end - x
        residual = float(max(np.max(np.abs(g) / scale), abs(x[IXD]) / scale[IXD]))
        if residual < tol:
            break
        f_end, aux = np.zeros(N_STATE), np.zeros(N_AUX)
        rhs(0.0, end, par, f_end, aux)
        jac = np.zeros((N_STATE + 1, N_STATE + 1))
        jac[:N_STATE, :N_STATE] = mono - np.eye(N_STATE)
        jac[:N_STATE, N_STATE] = f_end
        jac[N_STATE, IXD] = 1.0
        delta = np.linalg.lstsq(jac, -np.concatenate([g, [x[IXD]]]), rcond=None)[0]
        lam = 1.0
        for _ in range(6):  # backtracking: take the step only as far as it lowers the misfit
            if misfit(x + lam * delta[:N_STATE], period + lam * delta[N_STATE]) < residual:
                break
            lam *= 0.5
        x = x + lam * delta[:N_STATE]
        period = period + lam * delta[N_STATE]
    mu = np.linalg.eigvals(mono)
    mu = mu[np.argsort(-np.abs(mu))]
    trivial = complex(mu[np.argmin(np.abs(mu - 1.0))])
    return Floquet(v, float(period), mu, trivial, residual, x.copy())


def cycle_multipliers(spec, points, t_settle: float = T_SETTLE) -> dict[int, Floquet | None]:
    """`floquet` for each stick-slip point of a sweep (`ensemble.sweep`), by index; None where it fails."""
    out: dict[int, Floquet | None] = {}
    for i, p in enumerate(points):
        if p.regime == Regime.STICK_SLIP:
            try:
                out[i] = floquet(spec.point(p.v, p.value), p.v, p.final_state, t_settle=t_settle)
            except ValueError:
                out[i] = None
    return out


__all__ = ["Floquet", "cycle_multipliers", "floquet", "frozen_par"]
