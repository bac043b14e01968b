"""The saltation-corrected monodromy of the stick law's cycles (issue 14, `continuation.saltation`).

On a stick-slip cycle of the stick law at v = 1 the central difference of the stepped period map has
its trivial multiplier at 1.0255; the segmented construction with the saltation matrices puts it at
1 (to the orbit's closure in the located flow, ~5e-6), the same construction without them does not;
it agrees with the central difference of the event-located flow map itself, maps f(x) onto
f(phi_T(x)); on the tanh law (no events) it is the central difference of the period map.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from stickslip.model.cycles.continuation import cycles, saltation
from stickslip.model.cycles.continuation.symmetry import split
from stickslip.model.description.params import Params


@cache
def _cycle(law: str, v: float = 1.0) -> tuple[cycles.CycleProblem, np.ndarray, float]:
    """A converged symmetric cycle of ``law`` at v (simulated start, shot on Fix(S)): (problem, x, T)."""
    cp = cycles.cycle_problem(Params(), law, 0.5, 3.0)
    orb = cycles.settle_cycle(cp, v)
    return cp, cp.pmap.e_sym @ orb.x, orb.period


def _nearest_one(cp: cycles.CycleProblem, mono: np.ndarray) -> tuple[complex, complex]:
    """The symmetric and the antisymmetric multiplier nearest 1 (blocks in the scaled basis)."""
    d = np.diag(cp.full.scale)
    sym, anti, _ = split(np.linalg.solve(d, mono @ d))
    ms, ma = np.linalg.eigvals(sym), np.linalg.eigvals(anti)
    return complex(ms[np.argmin(np.abs(ms - 1.0))]), complex(ma[np.argmin(np.abs(ma - 1.0))])


def test_saltation_puts_the_trivial_multiplier_at_one() -> None:
    cp, x, period = _cycle("stick")
    stepped = cp.full.linearise(x, period, 1.0, cycles.SETTINGS).monodromy
    old = _nearest_one(cp, stepped)
    salted = saltation.monodromy(cp.pmap, x, period, 1.0, cp.full.scale)
    bare = saltation.monodromy(cp.pmap, x, period, 1.0, cp.full.scale, saltation=False)
    trivial, phase = _nearest_one(cp, salted.monodromy)
    trivial_bare, _ = _nearest_one(cp, bare.monodromy)
    assert abs(old[0] - 1.0) > 0.02  # the stepped map's derivative (1.0255)
    assert abs(trivial - 1.0) < 1e-4 and abs(phase - 1.0) < 1e-4
    assert abs(trivial_bare - 1.0) > 100.0 * abs(trivial - 1.0)  # without S: 1.0248
    kinds = sorted((e.pad, e.kind) for e in salted.events)
    assert kinds == sorted((p, k) for p in (0, 1) for k in ("enter", "clip", "exit"))
    for e in salted.events:  # the entry jumps; the clip and the exit (CLIP_UP into SLIP) do not
        assert (e.jump > 1.0) if e.kind == "enter" else (e.jump < 1e-9)
    # the flow maps f(x) onto f(phi_T(x)) (the orbit need not close in Fix(-S): the leak)
    end = x + salted.closure
    f0, f1 = cp.pmap.field_full(x, 1.0), cp.pmap.field_full(end, 1.0)
    assert np.max(np.abs(salted.monodromy @ f0 - f1)) < 1e-4 * np.max(np.abs(f1))
    assert np.max(np.abs(bare.monodromy @ f0 - f1)) > 1e-2 * np.max(np.abs(f1))


def test_saltated_monodromy_is_the_derivative_of_the_located_flow() -> None:
    """Against central differences of the event-located flow (each state its own event times): the
    multipliers nearest 1 agree to 1e-6, all of both blocks' to 1e-3 (the located map's differences
    carry the root finder's 1e-14 in time: the small-scale columns are noisy, 3e-4 on one pair)."""
    cp, x, period = _cycle("stick")
    salted = saltation.monodromy(cp.pmap, x, period, 1.0, cp.full.scale).monodromy
    eps = saltation.FD_REL * cp.full.scale
    ends = saltation.located_map(cp.pmap, np.vstack([x + np.diag(eps), x - np.diag(eps)]), period, 1.0, x)
    located = (ends[:14] - ends[14:]).T / (2.0 * eps)
    d = np.diag(cp.full.scale)
    for a, b in zip(
        split(np.linalg.solve(d, salted @ d))[:2], split(np.linalg.solve(d, located @ d))[:2], strict=True
    ):
        ma, mb = np.sort_complex(np.linalg.eigvals(a)), np.sort_complex(np.linalg.eigvals(b))
        assert np.max(np.abs(ma - mb)) < 1e-3
    for mu_s, mu_l in zip(_nearest_one(cp, salted), _nearest_one(cp, located), strict=True):
        assert abs(mu_s - mu_l) < 1e-6


def test_without_events_it_is_the_period_maps_central_difference() -> None:
    """The tanh law has no band events: one segment, the same lanes as `Problem.linearise`."""
    cp, x, period = _cycle("tanh")
    salted = saltation.monodromy(cp.pmap, x, period, 1.0, cp.full.scale)
    stepped = cp.full.linearise(x, period, 1.0, cycles.SETTINGS).monodromy
    assert salted.events == () and salted.segments == 1
    assert np.max(np.abs(salted.monodromy - stepped)) < 1e-6 * np.max(np.abs(stepped))


def test_the_saltation_matrix_maps_f_minus_to_f_plus() -> None:
    rng = np.random.default_rng(1)
    f_minus, f_plus = rng.normal(size=14), rng.normal(size=14)
    s = saltation.saltation_matrix(f_minus, f_plus, 1, 0.5)
    assert np.allclose(s @ f_minus, f_plus)
    normal = np.zeros(14)
    normal[8] = 1.0
    w = rng.normal(size=14)
    w -= (w @ normal) * normal  # tangent to the event surface: unchanged
    assert np.allclose(s @ w, w)
