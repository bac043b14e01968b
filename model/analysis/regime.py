"""Analysis of traces: spectra, stick-slip detection, limit-cycle measures, Fig. 8 samples.

Everything takes plain arrays (a uniformly sampled time axis and the channels),
so it serves in-memory traces and recordings read back from disk alike.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from enum import StrEnum

import numpy as np

#: Below this half peak-to-peak amplitude of x (dimensionless) the pad counts as at rest.
STEADY_AMPLITUDE = 1e-5
#: A run sticks when at least this fraction of the window is spent stuck.
STICK_FRACTION_MIN = 1e-3
#: An oscillation decays when its second half's amplitude is below this share of its first half's.
DECAY_RATIO = 0.9


class Regime(StrEnum):
    """What a window of x_u(t) shows: the one classification of single runs, the ensemble's lanes,
    recordings (`stickslip check`) and the live page (`classify`)."""

    STEADY = "steady"  # at rest: x_u's half peak-to-peak at most STEADY_AMPLITUDE
    DECAYING = "decaying"  # slipping, oscillating, the amplitude falling (towards the equilibrium)
    OSCILLATING = "oscillating"  # slipping, a sustained (or growing) oscillation
    STICK_SLIP = "stick-slip"  # oscillating and stuck for at least STICK_FRACTION_MIN of the window
    BLOWUP = "blowup"  # the run diverged: no regime


def classify(
    amplitude: float, stick_fraction: float, decay: float = math.nan, blown_up: bool = False
) -> Regime:
    """The regime from the window's measures: x_u's half peak-to-peak ``amplitude``, the share of
    the window stuck, and ``decay`` = the second half's amplitude over the first half's
    (`decay_ratio`; NaN when unknown: never decaying). Thresholds: STEADY_AMPLITUDE,
    STICK_FRACTION_MIN, DECAY_RATIO."""
    if blown_up or not math.isfinite(amplitude):
        return Regime.BLOWUP
    if amplitude <= STEADY_AMPLITUDE:
        return Regime.STEADY
    if stick_fraction >= STICK_FRACTION_MIN:
        return Regime.STICK_SLIP
    if decay < DECAY_RATIO:
        return Regime.DECAYING
    return Regime.OSCILLATING


def decay_of(first: float, second: float) -> float:
    """`classify`'s decay: the second half's amplitude over the first half's (NaN if unknown)."""
    return second / first if first > 0.0 and math.isfinite(second) else math.nan


def decay_ratio(x: np.ndarray) -> float:
    """`decay_of` the peak-to-peaks of the two halves of x (NaN if too short)."""
    half = len(x) // 2
    if half < 4:
        return math.nan
    return decay_of(float(np.ptp(x[:half])), float(np.ptp(x[half:])))


def spectrum(t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum of x(t) with a Hann window (mean removed).

    Returns (frequencies in cycles per unit dimensionless time, amplitudes);
    a pure sine of amplitude A shows a peak of about A.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if len(t) < 4:
        return np.zeros(0), np.zeros(0)
    dt = (t[-1] - t[0]) / (len(t) - 1)
    win = np.hanning(len(x))
    amp = np.abs(np.fft.rfft((x - x.mean()) * win)) * 2.0 / win.sum()
    return np.fft.rfftfreq(len(x), dt), amp


def dominant_frequency(t: np.ndarray, x: np.ndarray, f_min: float = 0.1) -> float:
    """Frequency of the largest spectral peak above f_min, refined by a parabola through the
    log amplitudes of its bin and its neighbours.

    The refinement is applied only at a true local maximum (the parabola opens downwards) and
    moves the estimate by at most half a bin, so the result stays inside the peak's bin: the
    largest bin at the f_min edge of a monotone spectrum (a diverging run) is not a peak and is
    reported as it is, never extrapolated (once to -0.229 cycles per unit)."""
    f, a = spectrum(t, x)
    keep = f >= f_min
    if not keep.any() or a[keep].max() == 0.0:
        return 0.0
    idx = np.nonzero(keep)[0]
    k = idx[np.argmax(a[idx])]
    if 0 < k < len(a) - 1:
        y0, y1, y2 = np.log(a[k - 1] + 1e-300), np.log(a[k] + 1e-300), np.log(a[k + 1] + 1e-300)
        den = y0 - 2.0 * y1 + y2
        if den < 0.0 and y1 >= y0 and y1 >= y2:
            shift = min(0.5, max(-0.5, 0.5 * (y0 - y2) / den))
            return float(f[k] + shift * (f[1] - f[0]))
    return float(f[k])


def stick_intervals(t: np.ndarray, stick: np.ndarray) -> list[tuple[float, float]]:
    """Maximal runs of stick == 1 as (t_start, t_end)."""
    s = np.asarray(stick) > 0.5
    if not s.any():
        return []
    edges = np.diff(s.astype(np.int8), prepend=0, append=0)
    starts = np.nonzero(edges == 1)[0]
    ends = np.nonzero(edges == -1)[0] - 1
    return [(float(t[a]), float(t[b])) for a, b in zip(starts, ends, strict=True)]


def stick_fraction(stick: np.ndarray) -> float:
    """Fraction of samples in stick."""
    s = np.asarray(stick)
    return float(np.mean(s > 0.5)) if len(s) else 0.0


def upward_crossings(t: np.ndarray, x: np.ndarray, level: float) -> np.ndarray:
    """Times where x crosses ``level`` upwards (linear interpolation)."""
    d = np.asarray(x) - level
    k = np.nonzero((d[:-1] < 0.0) & (d[1:] >= 0.0))[0]
    return t[k] - d[k] * (t[k + 1] - t[k]) / (d[k + 1] - d[k])


def period(t: np.ndarray, x: np.ndarray) -> float:
    """Mean period from upward crossings of the mid-level; nan if fewer than two."""
    mid = 0.5 * (np.max(x) + np.min(x))
    tc = upward_crossings(t, x, mid)
    return float(np.mean(np.diff(tc))) if len(tc) >= 2 else math.nan


def fig8_samples(t: np.ndarray, x: np.ndarray, xd: np.ndarray) -> np.ndarray:
    """Fig. 8's Poincare-like samples: x where dx/dt = 0 (interpolated)."""
    xd = np.asarray(xd)
    k = np.nonzero(np.sign(xd[:-1]) * np.sign(xd[1:]) < 0.0)[0]
    w = xd[k] / (xd[k] - xd[k + 1])
    return x[k] + w * (x[k + 1] - x[k])


@dataclass(frozen=True)
class Summary:
    """The measures of a run over the window [t_start, t_end]."""

    regime: Regime  # `classify` of the window
    stick_fraction: float
    dominant_hz: float
    amplitude: float  # half peak-to-peak of x of the upper pad
    x1_min: float
    x1_max: float
    period: float
    stick_phases_per_period: float
    t_start: float
    t_end: float

    def as_dict(self) -> dict[str, float | str]:
        return asdict(self)


def summarize(
    t: np.ndarray,
    x: np.ndarray,
    stick: np.ndarray,
    t_start: float | None = None,
    transient_fraction: float = 0.5,
) -> Summary:
    """Regime (`classify`), stick fraction, frequency and amplitude of x(t) after the transient.

    The window is [t_start, t_end]; by default it starts after the first
    ``transient_fraction`` of the run.
    """
    t = np.asarray(t, dtype=float)
    if len(t) == 0:
        raise ValueError("empty trace")
    if t_start is None:
        t_start = float(t[0] + transient_fraction * (t[-1] - t[0]))
    keep = t >= t_start
    tw, xw, sw = t[keep], np.asarray(x)[keep], np.asarray(stick)[keep]
    amp = 0.5 * float(xw.max() - xw.min())
    frac = stick_fraction(sw)
    regime = classify(amp, frac, decay_ratio(xw))
    per = period(tw, xw) if amp > STEADY_AMPLITUDE else math.nan
    n_stick = len(stick_intervals(tw, sw))
    span = float(tw[-1] - tw[0])
    phases = n_stick * per / span if (span > 0 and math.isfinite(per)) else 0.0
    return Summary(
        regime=regime,
        stick_fraction=frac,
        dominant_hz=dominant_frequency(tw, xw) if amp > STEADY_AMPLITUDE else 0.0,
        amplitude=amp,
        x1_min=float(xw.min()),
        x1_max=float(xw.max()),
        period=per,
        stick_phases_per_period=phases,
        t_start=float(tw[0]),
        t_end=float(tw[-1]),
    )
