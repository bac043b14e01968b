"""Floquet multipliers of a stick-slip limit cycle: is the cycle itself stable?

The linear analysis (`stickslip.model.analysis.stability`) says where the relative equilibrium
loses stability; this says where the periodic orbit does. As there, the contact is frozen
(sigma = 0) so the system is autonomous, and the sign function is the regularised one (``tanh``,
smooth, so the monodromy matrix exists). The cycle is found as the continuation finds it
(`cycles.continuation`, docs/continuation.md): Newton shooting in the pads' symmetric subspace
Fix(S), where the synchronous cycle is isolated, from the maximum of x_u (the Poincare section of
Fig. 8) of a settled run; the monodromy matrix comes from central differences, the perturbed runs
side by side as ensemble lanes (`stickslip.model.ensemble.lanes.run_lanes`). Its symmetric block
holds the trivial multiplier 1 (the phase along the orbit), its antisymmetric block one more at 1
to the monodromy's accuracy: the two pads' relative phase, neutral because at linear order the pads
are coupled only through the tilt terms. The cycle is stable when all the others lie inside the
unit circle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from stickslip.model.analysis.regime import Regime
from stickslip.model.cycles.continuation import cycles
from stickslip.model.cycles.continuation import shooting as sh
from stickslip.model.cycles.continuation.period_map import FROZEN_LENGTH, PeriodMap, frozen_par
from stickslip.model.cycles.continuation.symmetry import from_upper
from stickslip.model.description.params import Params
from stickslip.model.ensemble.lanes import run_lanes
from stickslip.model.ensemble.sweep_result import SweepResult
from stickslip.model.systems.system import System

#: A cycle's multipliers are declared only when the shooting closes the orbit to this share of its
#: scale (the residual) and the stability margin |1 - max |mu|| exceeds MARGIN_FACTOR times the
#: monodromy's own error (the trivial multiplier's |mu - 1|).
RESIDUAL_MAX = 1e-8
MARGIN_FACTOR = 10.0
#: How long `cycle_multipliers` lets a cycle settle first (the shooting converges from any point
#: of a settled stick-slip run: residual ~2e-10 at v = 1 after 30 time units).
T_SETTLE = 30.0


@dataclass(frozen=True)
class Floquet:
    """The multipliers of one limit cycle at speed v."""

    v: float
    period: float
    multipliers: np.ndarray  # all 14, largest modulus first, the trivial one included
    trivial: complex  # the one nearest 1 (its distance from 1 measures the accuracy)
    residual: float  # |phi_T(x*) - x*| / scale at the converged orbit (in Fix(S))
    orbit_point: np.ndarray  # x* on the section
    phase: complex = complex(math.nan)  # the pads' relative phase (antisymmetric, nearest 1)

    @property
    def nontrivial(self) -> np.ndarray:
        """All multipliers but the trivial one and the pads' (neutral) relative phase."""
        mu = self.multipliers
        drop = [int(np.argmin(np.abs(mu - self.trivial)))]
        if not math.isnan(self.phase.real):
            rest = np.abs(mu - self.phase)
            rest[drop] = np.inf
            drop.append(int(np.argmin(rest)))
        return np.delete(mu, drop)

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


def floquet(
    model: System | Params,
    v: float,
    state: np.ndarray,
    t_settle: float = T_SETTLE,
    newton_steps: int = 8,
    tol: float = 1e-9,
    rel_eps: float = 1e-6,
) -> Floquet:
    """The Floquet multipliers of the limit cycle through (or near) ``state`` at speed v.

    ``state`` is any point attracted to the cycle (e.g. a sweep's final state); params are
    switched to the ``tanh`` sign law, and a run that is not in stick-slip after t_settle under it
    (a stick-law state can lie outside the tanh cycle's basin) raises ValueError. The run settles
    for t_settle, one period is traced, its maximum of x_u is carried onto Fix(S) (the upper pad and
    its mirror image, `symmetry.from_upper`: the pads may have drifted apart in phase) and closed
    there by Newton shooting (`continuation`); the residual (relative to the cycle's own range per
    entry) is ~1e-10. The 14 multipliers are
    those of the full monodromy's symmetric (6) and antisymmetric (8) blocks.

    ``model`` is a System of the reduced model (the flow runs as ensemble lanes) or its Params.
    """
    if isinstance(model, System):
        if model.kind != "reduced":
            raise ValueError(f"floquet runs the reduced model's ensemble lanes: got a {model.kind} System")
        model = model.params
    p = model.with_(friction="tanh", v=v, decel=0.0)
    pmap = PeriodMap(p)
    n = max(2, round(t_settle / pmap.dt_max))
    run = run_lanes(np.asarray(state, dtype=float)[None], pmap.par(v)[None], pmap.dt_max, n // 2, n - n // 2,
                    threads=1)  # fmt: skip
    summary = run.summaries[0]
    if summary.regime != Regime.STICK_SLIP or not summary.dominant_hz:  # e.g. the tanh law lost the cycle
        raise ValueError(f"no stick-slip cycle: the run is {summary.regime} at v = {v:g} (tanh law)")
    period = 1.0 / summary.dominant_hz
    tr = pmap.trace(run.final_state[0], 1.2 * period, v, pmap.steps(1.2 * period))
    states = from_upper(tr[:, 1 : 1 + pmap.e_sym.shape[0]]) @ pmap.e_sym  # the pads may drift apart
    x0 = states[int(np.argmax(tr[:, cycles.CH["x_u"]]))]
    cp = cycles.problem_with(pmap, None, cycles.range_scales(pmap, states))
    settings = replace(cycles.SETTINGS, tol=tol, max_newton=newton_steps, fd_rel=rel_eps)
    try:
        orb = sh.shoot(cp.problem, x0, period, v, settings)
    except sh.ShootingError:  # report what Newton reached: the residual says it did not converge
        orb = cp.problem.linearise(x0, period, v, settings)
    x = pmap.e_sym @ orb.x
    _, sym_mu, anti_mu, _, _ = cycles.split_multipliers(cp, x, orb)
    mu = np.concatenate([sym_mu, anti_mu])
    mu = mu[np.argsort(-np.abs(mu))]
    trivial = complex(sym_mu[np.argmin(np.abs(sym_mu - 1.0))])
    phase = complex(anti_mu[np.argmin(np.abs(anti_mu - 1.0))])
    return Floquet(v, float(orb.period), mu, trivial, orb.residual, x, phase)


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


__all__ = ["FROZEN_LENGTH", "Floquet", "add_floquet", "cycle_multipliers", "floquet", "frozen_par"]


def add_floquet(result: SweepResult, t_settle: float | None = None) -> None:
    """Floquet multipliers of every stick-slip point of a sweep: is the cycle itself stable?
    Declared only where the shooting converged (`Floquet.verdict`), into ``result.cycle_mu``;
    t_settle defaults to T_SETTLE."""
    for i, f in cycle_multipliers(result.spec, result.points, t_settle or T_SETTLE).items():
        p = result.points[i]
        entry = (f.max_modulus, f.residual, f.verdict) if f is not None else (math.nan, math.nan, None)
        result.cycle_mu[(p.direction, p.v, p.value)] = entry
