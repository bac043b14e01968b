"""What each ensemble lane collects while it records, and the measures made from it.

The kernels of `ensemble.lanes` fill, per lane, the rows of an accumulator array (``acc``,
rows A_*: alive flag, failure step, min/max of x_u over the record window and over each half
of it, stick steps, recorded steps, Fig. 8 samples taken, and x_u, x_u' of the previous step)
and a ring of the last RING Fig. 8 samples (x_u where x_u' = 0, its time and +1 at a
maximum / -1 at a minimum; `fig8_sample` writes one). `summarize_lanes` turns those into the measures of
`analysis.regime.Summary`: amplitude, stick fraction, dominant frequency, growth rate and
regime, with the same thresholds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stickslip.model.analysis.regime import STEADY_AMPLITUDE, Regime, classify, decay_of
from stickslip.model.jit import inline

#: Fig. 8 samples kept per lane (the last ones of the record window).
RING = 128

# --- per-lane accumulators: rows of ``acc`` -------------------------------------
# fmt: off
(
    A_ALIVE, A_FAIL_STEP, A_XMIN, A_XMAX, A_XMIN1, A_XMAX1, A_XMIN2, A_XMAX2,
    A_STICK, A_NREC, A_NSAMP, A_PREV_X, A_PREV_XD,
) = range(13)
# fmt: on
N_ACC = 13


def new_accumulators(n: int) -> np.ndarray:
    """Fresh accumulators for n lanes (alive, no failure, empty min/max)."""
    acc = np.zeros((N_ACC, n))
    acc[A_ALIVE] = 1.0
    acc[A_FAIL_STEP] = -1.0
    acc[[A_XMIN, A_XMIN1, A_XMIN2]] = np.inf
    acc[[A_XMAX, A_XMAX1, A_XMAX2]] = -np.inf
    return acc


@inline
def fig8_sample(ring: np.ndarray, lane: int, n: int, x0: float, xd0: float, x: float, xd: float, t: float,
                dt: float) -> None:  # fmt: skip
    """Sample n of a lane (slot n mod RING): x_u where x_u' crossed zero in the step [t, t + dt]
    from (x0, xd0) to (x, xd), linearly interpolated; kind +1 at a maximum, -1 at a minimum."""
    w = xd0 / (xd0 - xd)
    k = n % ring.shape[2]
    ring[0, lane, k] = x0 + w * (x - x0)
    ring[1, lane, k] = t + w * dt
    ring[2, lane, k] = 1.0 if xd0 > 0.0 else -1.0


@dataclass(frozen=True)
class LaneSummary:
    """What one lane reports over its record window (the measures of `analysis.regime.Summary`)."""

    regime: Regime  # `analysis.regime.classify` of the window
    amplitude: float  # half peak-to-peak of x_u
    stick_fraction: float
    dominant_hz: float  # from the period between successive maxima of x_u above its mid-level
    growth_rate: float  # ln(amplitude of 2nd half / 1st half) / (half window)
    x_min: float
    x_max: float
    fail_time: float  # nan unless the lane blew up


@dataclass
class EnsembleRun:
    """The outcome of `ensemble.lanes.run_lanes`: final states, summaries and Fig. 8 samples per lane."""

    final_state: np.ndarray  # (n, 14)
    summaries: list[LaneSummary]
    fig8: list[np.ndarray]  # x_u at dx_u/dt = 0, time ordered, the last RING of the window
    fig8_t: list[np.ndarray]  # their times
    fig8_kind: list[np.ndarray]  # +1 at a maximum of x_u, -1 at a minimum
    steps: int  # RK4 steps per lane


def regime_of(
    amplitude: float, stick_fraction: float, amp1: float = math.nan, amp2: float = math.nan
) -> Regime:
    """`analysis.regime.classify` of a lane: its amplitude, stick fraction, and the decay from the
    first half of the window (amplitude amp1) to the second (amp2)."""
    return classify(amplitude, stick_fraction, decay_of(amp1, amp2))


def fig8_of(ring: np.ndarray, n_samples: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One lane's ring buffer (3, RING) in time order: (x, t, kind)."""
    cap = ring.shape[1]
    n = min(n_samples, cap)
    order = (np.arange(n_samples - n, n_samples)) % cap
    return ring[0, order], ring[1, order], ring[2, order]


def cycle_maxima(x: np.ndarray, t: np.ndarray, kind: np.ndarray, mid: float) -> list[float]:
    """The times of the extremes (``kind`` +1 max, -1 min) that count cycles: each maximum above
    ``mid`` after a minimum below it (hysteresis), one per cycle."""
    armed, times = False, []
    for xi, ti, ki in zip(x, t, kind, strict=True):
        if ki < 0 and xi < mid:
            armed = True
        elif ki > 0 and xi > mid and armed:
            times.append(ti)
            armed = False
    return times


def cycle_frequency(x: np.ndarray, t: np.ndarray, kind: np.ndarray, mid: float) -> float:
    """Cycles per unit time from the cycles' maxima (`cycle_maxima`)."""
    times = cycle_maxima(x, t, kind, mid)
    if len(times) < 3:
        return 0.0
    return (len(times) - 1) / (times[-1] - times[0])


def summarize_lanes(acc: np.ndarray, ring: np.ndarray, dt: float, t_origin: float = 0.0) -> list[LaneSummary]:
    """The per-lane measures from the kernel's accumulators and Fig. 8 samples."""
    out = []
    for j in range(acc.shape[1]):
        a = acc[:, j]
        n_rec = a[A_NREC]
        if a[A_ALIVE] != 1.0:
            fail = t_origin + a[A_FAIL_STEP] * dt if a[A_FAIL_STEP] >= 0 else math.nan
            nan = math.nan
            out.append(LaneSummary(Regime.BLOWUP, nan, nan, 0.0, nan, nan, nan, fail))
            continue
        amp = 0.5 * (a[A_XMAX] - a[A_XMIN]) if n_rec > 0 else 0.0
        frac = a[A_STICK] / n_rec if n_rec > 0 else 0.0
        amp1, amp2 = 0.5 * (a[A_XMAX1] - a[A_XMIN1]), 0.5 * (a[A_XMAX2] - a[A_XMIN2])
        growth = math.nan
        if np.isfinite(amp1) and np.isfinite(amp2) and amp1 > 0.0 and amp2 > 0.0:
            growth = math.log(amp2 / amp1) / (0.5 * n_rec * dt)
        hz = 0.0
        if amp > STEADY_AMPLITUDE:
            x, t, kind = fig8_of(ring[:, j], int(a[A_NSAMP]))
            hz = cycle_frequency(x, t, kind, 0.5 * (a[A_XMAX] + a[A_XMIN]))
        regime = regime_of(amp, frac, amp1, amp2)
        out.append(LaneSummary(regime, amp, frac, hz, growth, a[A_XMIN], a[A_XMAX], math.nan))
    return out


def ensemble_run(state: np.ndarray, acc: np.ndarray, ring: np.ndarray, n: int, dt: float, t_origin: float,
                 steps: int) -> EnsembleRun:  # fmt: skip
    """The `EnsembleRun` of the first n lanes of the kernels' arrays (state (14, width))."""
    summaries = summarize_lanes(acc[:, :n], ring[:, :n], dt, t_origin)
    samples = [fig8_of(ring[:, j], int(acc[A_NSAMP, j])) for j in range(n)]
    return EnsembleRun(
        final_state=state[:, :n].T.copy(),
        summaries=summaries,
        fig8=[x for x, _, _ in samples],
        fig8_t=[t for _, t, _ in samples],
        fig8_kind=[k for _, _, k in samples],
        steps=steps,
    )


__all__ = [
    "N_ACC",
    "RING",
    "EnsembleRun",
    "LaneSummary",
    "cycle_frequency",
    "cycle_maxima",
    "ensemble_run",
    "fig8_of",
    "fig8_sample",
    "new_accumulators",
    "regime_of",
    "summarize_lanes",
]
