"""The integrators by name and the adaptive pairs' tolerances: their defaults and allowed ranges.

A light module (no numba, no scipy): the command line checks ``--integrator``, ``--rtol`` and
``--atol`` against it before anything heavy is imported; `integration.adaptive` takes its defaults
and its check from here (and checks that its pairs are the names below).
"""

from __future__ import annotations

import math

from stickslip.model.description.params import ParamError

#: The adaptive pairs (`schemes.embedded.PAIRS`) and every integrator `simulate` takes (RK4 first:
#: the fixed step dt, the paper's).
ADAPTIVE = ("dopri5", "dop853")
INTEGRATORS = ("rk4", *ADAPTIVE)
#: Defaults of the error test of an adaptive pair.
RTOL, ATOL = 1e-8, 1e-10
#: The allowed ranges: rtol in [RTOL_MIN, RTOL_MAX], atol in (0, ATOL_MAX].
RTOL_MIN, RTOL_MAX, ATOL_MAX = 1e-14, 1e-2, 1.0
#: The shooting of `cycles.continuation` on the event-driven flow: its defaults, and the loosest rtol
#: it takes. Its Jacobians are central differences of the flow map with steps 1e-5 of each entry's
#: scale, each lane its own adaptive run: where two lanes' step sequences differ, the map jumps by its
#: error, ~rtol |x|, and y sits at 1.6e5 of its scale (the static deflection against the motion), so
#: rtol 1e-13 leaves those columns good to ~2e-3 at worst and the multipliers to ~1e-6 (measured,
#: docs/continuation.md); 1e-12 is the loosest that keeps the multipliers' stability verdicts.
SHOOTING_RTOL, SHOOTING_ATOL, SHOOTING_RTOL_MAX = 1e-13, 1e-15, 1e-12


def check_tolerances(rtol: float, atol: float) -> None:
    """ParamError unless RTOL_MIN <= rtol <= RTOL_MAX and 0 < atol <= ATOL_MAX (the error test's range)."""
    if not (math.isfinite(rtol) and RTOL_MIN <= rtol <= RTOL_MAX):
        raise ParamError(f"rtol={rtol:g}: must be in [{RTOL_MIN:g}, {RTOL_MAX:g}]")
    if not (math.isfinite(atol) and 0.0 < atol <= ATOL_MAX):
        raise ParamError(f"atol={atol:g}: must be in (0, {ATOL_MAX:g}]")


def check_integrator(integrator: str) -> None:
    """ParamError unless ``integrator`` is one of INTEGRATORS."""
    if integrator not in INTEGRATORS:
        raise ParamError(f"integrator={integrator!r}: must be one of {', '.join(INTEGRATORS)}")


__all__ = [
    "ADAPTIVE", "ATOL", "ATOL_MAX", "INTEGRATORS", "RTOL", "RTOL_MAX", "RTOL_MIN", "SHOOTING_ATOL",
    "SHOOTING_RTOL", "SHOOTING_RTOL_MAX",
    "check_integrator", "check_tolerances",
]  # fmt: skip
