"""The sound of a run: a radiated-sound proxy from trace rows, written as a 16-bit mono WAV.

The proxy (docs/sound.md) is an acceleration in m/s², because the far-field pressure
of a compact vibrating body follows its surface acceleration:

    a(t) = Σ_pads ẍ_pad · L · η0  +  Ẅ · h · η0

the pads' tangential acceleration (summed over the pads axis) plus the disc's normal
acceleration under the pads (W, the trace's ``w``), both converted from the paper's
dimensionless units by `stickslip.model.description.units.Units`. Time is physical: one unit of the
paper's time is 1/√η0 s, so a t_end = 100 run is about 69 ms of sound.

Levels are absolute: full scale (0 dBFS) is the fixed `A_REF` m/s² for every run, so
a quiet run sounds quiet beside a loud one; samples beyond full scale are clipped,
counted and reported, never silently rescaled. The proxy is low-passed below
`BAND_HZ` (zero phase) at the trace's own rate before it is resampled (cubic) to
`SAMPLE_RATE`, so the stick-slip harmonics above the audio band do not alias.
"""

from __future__ import annotations

import io
import math
import wave
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import butter, sosfiltfilt

from stickslip.model.analysis.regime import dominant_frequency
from stickslip.model.description.params import Params
from stickslip.model.description.units import Units
from stickslip.model.systems.layout import CH
from stickslip.model.systems.reduced import PAD_SUFFIX

SAMPLE_RATE = 48_000  # Hz: the stick-slip's 5th harmonic (~22.3 kHz at v = 1) stays below Nyquist
BAND_HZ = 20_000.0  # Hz: edge of the anti-alias low-pass, the top of hearing
FILTER_ORDER = 12  # Butterworth, run forward and backward (zero phase, twice the attenuation)
A_REF = 2.0e8  # m/s²: the proxy's value at 0 dBFS, the same for every run
FULL_SCALE = 32767  # int16 sample at a = A_REF
FADE_S = 0.005  # s: fade in/out at the ends of a Listen clip (no click when playback starts or stops)
XFADE_CYCLES = 0.5  # crossfade at each loop joint of a Listen clip, in cycles of its dominant frequency
LOOP_WINDOW_S = 0.02  # s: a Listen clip's loop comes from the last 20 ms at most (the sound of now)


@dataclass(frozen=True)
class Audio:
    """Audio samples in units of full scale (1.0 = `A_REF`), before clipping."""

    samples: np.ndarray  # float64, 1.0 = full scale
    sample_rate: int
    band_hz: float  # the content is band-limited to this (the low-pass edge or the trace's own Nyquist)
    trace_rate_hz: float  # the trace's sample rate in physical time


def proxy(rows: np.ndarray, params: Params) -> tuple[np.ndarray, np.ndarray]:
    """(physical time in s, radiated-sound proxy a(t) in m/s²) at the trace's sample times."""
    rows = np.asarray(rows, dtype=float)
    if rows.ndim != 2 or rows.shape[1] < len(CH) or len(rows) < 4:
        raise ValueError(f"rows: need at least 4 trace rows of {len(CH)} channels, got shape {rows.shape}")
    u = Units.of(params)
    if not np.all(np.isfinite(rows)):
        raise ValueError("rows: the trace has non-finite values")
    t = rows[:, CH["t"]]
    if not np.all(np.diff(t) > 0.0):
        raise ValueError("rows: the trace's times must increase")
    xd_sum = sum(rows[:, CH[f"xd_{pad}"]] for pad in PAD_SUFFIX)
    xdd_sum = np.gradient(xd_sum, t)  # dimensionless: Σ ẍ
    wdd = np.gradient(np.gradient(rows[:, CH["w"]], t), t)
    eta0 = u.sqrt_eta0**2
    a = xdd_sum * u.length * eta0 + wdd * u.thickness * eta0
    return np.asarray(u.seconds(t)), a


def _uniform(t: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The samples on a uniform grid (the trace's is uniform unless dt changed mid-run)."""
    step = np.diff(t)
    if np.ptp(step) <= 1e-6 * step.mean():
        return t, a
    dt = float(np.median(step))
    n = math.floor((t[-1] - t[0]) / dt) + 1
    tu = t[0] + dt * np.arange(n)
    return tu, np.interp(tu, t, a)


def band_limit(t_s: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Low-pass the proxy below `BAND_HZ` at its own rate; returns (t, a, band edge in Hz)."""
    t_s, a = _uniform(t_s, a)
    fs_in = (len(t_s) - 1) / (t_s[-1] - t_s[0])
    edge = min(BAND_HZ, 0.45 * fs_in)
    sos = butter(FILTER_ORDER, edge, fs=fs_in, output="sos")
    if len(a) > 3 * (2 * len(sos) + 1):  # sosfiltfilt's edge padding needs this many samples
        a = sosfiltfilt(sos, a)
    return t_s, a, edge


def to_audio(rows: np.ndarray, params: Params, sample_rate: int = SAMPLE_RATE) -> Audio:
    """The run's sound in physical time at ``sample_rate`` (samples in units of full scale)."""
    t_s, a, edge = band_limit(*proxy(rows, params))
    n = math.floor((t_s[-1] - t_s[0]) * sample_rate) + 1
    tau = t_s[0] + np.arange(n) / sample_rate
    fs_in = (len(t_s) - 1) / (t_s[-1] - t_s[0])
    return Audio(CubicSpline(t_s, a)(tau) / A_REF, sample_rate, edge, fs_in)


def pcm16(samples: np.ndarray) -> tuple[bytes, int]:
    """16-bit little-endian PCM of ``samples`` (1.0 = full scale) and the number of clipped samples."""
    scaled = np.round(np.asarray(samples) * FULL_SCALE)
    clipped = int(np.count_nonzero(np.abs(scaled) > FULL_SCALE))
    return np.clip(scaled, -FULL_SCALE, FULL_SCALE).astype("<i2").tobytes(), clipped


def _wav(pcm: bytes, sample_rate: int) -> bytes:
    buf = io.BytesIO()
    with wave.open(buf, "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(sample_rate)
        w.writeframes(pcm)
    return buf.getvalue()


def level_stats(audio: Audio, clipped: int | None = None) -> dict[str, float | int | str]:
    """Duration, RMS and peak (dBFS re `A_REF`), clipped samples and rates of an `Audio`.

    ``clipped`` defaults to the count `pcm16` would clip. ``note`` is there only when
    the trace was sampled too coarsely for the full audio band.
    """
    if clipped is None:
        clipped = int(np.count_nonzero(np.abs(np.round(audio.samples * FULL_SCALE)) > FULL_SCALE))
    x = np.clip(audio.samples, -1.0, 1.0)
    rms = float(np.sqrt(np.mean(x**2))) if len(x) else 0.0
    peak = float(np.max(np.abs(x))) if len(x) else 0.0
    note = {}
    if audio.band_hz < BAND_HZ:
        note["note"] = (
            f"the trace is sampled at {audio.trace_rate_hz / 1e3:.3g} kHz of physical time: the sound "
            f"holds only 0-{audio.band_hz / 1e3:.3g} kHz, and a squeal above "
            f"{audio.trace_rate_hz / 2e3:.3g} kHz is aliased (sample the run more finely)"
        )
    return {
        "duration_s": len(x) / audio.sample_rate,
        "sample_rate": audio.sample_rate,
        "rms_dbfs": dbfs(rms),
        "peak": peak,
        "peak_dbfs": dbfs(peak),
        "clipped_samples": clipped,
        "band_hz": audio.band_hz,
        "trace_rate_hz": audio.trace_rate_hz,
        "a_ref_m_s2": A_REF,
        **note,
    }


def dbfs(level: float) -> float:
    """A level in units of full scale as dBFS (-inf for silence)."""
    return 20.0 * math.log10(level) if level > 0.0 else -math.inf


def wav_bytes(rows: np.ndarray, params: Params) -> bytes:
    """The WAV file (16-bit mono PCM at `SAMPLE_RATE`) of the run's sound, as bytes."""
    pcm, _ = pcm16(to_audio(rows, params).samples)
    return _wav(pcm, SAMPLE_RATE)


def write_wav(path: str | Path, rows: np.ndarray, params: Params) -> dict[str, float | int | str]:
    """Write the run's sound to ``path``; returns its stats (see `level_stats`)."""
    audio = to_audio(rows, params)
    pcm, clipped = pcm16(audio.samples)
    Path(path).write_bytes(_wav(pcm, SAMPLE_RATE))
    return {**level_stats(audio, clipped), "path": str(path)}


def _best_lag(a: np.ndarray, lag0: float, half_width: float) -> float:
    """The lag (fractional samples) within lag0 ± half_width where ``a`` best matches itself."""
    lo, hi = max(1, int(lag0 - half_width)), min(len(a) - 8, int(lag0 + half_width) + 1)
    if hi - lo < 2:
        return lag0
    lags = np.arange(lo, hi + 1)
    corr = np.array(
        [
            np.dot(a[k:], a[:-k]) / (np.sqrt(np.dot(a[k:], a[k:]) * np.dot(a[:-k], a[:-k])) + 1e-300)
            for k in lags
        ]
    )
    k = int(np.argmax(corr))
    if 0 < k < len(corr) - 1:
        den = corr[k - 1] - 2.0 * corr[k] + corr[k + 1]
        return float(lags[k] + (0.5 * (corr[k - 1] - corr[k + 1]) / den if den != 0.0 else 0.0))
    return float(lags[k])


def loop_length(a: np.ndarray, fs: float, f0: float, max_len: float) -> float:
    """A loop length in samples (fractional, at most ``max_len``): whole cycles of the signal ``a``.

    The period starts from f0 (Hz) and is refined by the normalised autocorrelation of
    ``a`` at a lag of as many cycles as fit half of ``a`` (long overlap, fine resolution).
    """
    if f0 <= 0.0 or fs / f0 > max_len:
        return float(max_len)
    cycle = fs / f0
    m = max(1, int(0.5 * len(a) // cycle))
    cycle = _best_lag(a, m * cycle, 0.5 * cycle) / m
    return max(1, int(max_len // cycle)) * cycle


def clip_wav(rows: np.ndarray, params: Params, seconds: float = 2.0) -> bytes:
    """About ``seconds`` of sound for the live page's Listen control, as WAV bytes (see `clip_audio`)."""
    return listen_clip(rows, params, seconds)[0]


def listen_clip(rows: np.ndarray, params: Params, seconds: float = 2.0) -> tuple[bytes, str]:
    """The Listen clip's WAV bytes and the line the page shows beside it: its level on `write_wav`'s
    scale (the same `A_REF`: `run --wav` of a settled run at this v gives the same RMS) and which part
    of the run it is. A young run's loop holds its start, quieter than the settled stick-slip (the
    clip at t = 3 of a v = 1 run is -18 dBFS RMS, at t >= 12 -10.2 as `run --wav`'s -10.4)."""
    audio = clip_audio(rows, params, seconds)
    pcm, clipped = pcm16(audio.samples)
    st = level_stats(audio, clipped)
    t = np.asarray(rows, dtype=float)[:, CH["t"]]
    back = np.nonzero(np.diff(t) <= 0.0)[0]
    t = t[back[-1] + 1 :] if len(back) else t
    u = Units.of(params)
    span_ms = 1e3 * float(u.seconds(t[-1] - t[0]))
    looped = span_ms < 1e3 * seconds
    text = (
        f"{st['rms_dbfs']:.1f} dBFS RMS, peak {st['peak_dbfs']:.1f} dBFS, on the scale of "
        f"stickslip run --wav (0 dBFS = {A_REF:.0e} m/s²): the last "
        f"{min(span_ms, 1e3 * LOOP_WINDOW_S) if looped else 1e3 * seconds:.3g} ms of the run"
        + (", looped" if looped else "")
    )
    from_start = len(t) > 1 and t[0] <= 1.5 * (t[1] - t[0])  # the rows begin at the run's t = 0
    if looped and from_start and float(u.seconds(t[-1])) < LOOP_WINDOW_S:
        text += "; the run is young, so the loop holds its quieter start"
    if clipped:
        text += f"; {clipped} samples clipped"
    return _wav(pcm, SAMPLE_RATE), text


def clip_audio(rows: np.ndarray, params: Params, seconds: float = 2.0) -> Audio:
    """The Listen clip's samples (before clipping: `level_stats` counts what would clip).

    Only the rows after the last backward step of time are used (a live history that
    spans a reset). A trace longer than ``seconds`` of physical time gives its last
    ``seconds``. A shorter one (the live history: 5 to 100 units = 3.5 to 69 ms) is
    extended by repeating whole cycles of its end: within the last `LOOP_WINDOW_S`, the
    loop is as many cycles of the dominant frequency as fit 60 % of it (the period
    refined by autocorrelation, see `loop_length`), and each joint is a raised-cosine
    crossfade of `XFADE_CYCLES` cycles into the samples just before the loop, so the
    wrap is continuous. The clip fades in and out over `FADE_S`. Same level reference
    as `write_wav`.
    """
    if not seconds > 0.0:
        raise ValueError(f"seconds={seconds}: must be > 0")
    rows = np.asarray(rows, dtype=float)
    back: np.ndarray | list[int] = (
        np.nonzero(np.diff(rows[:, CH["t"]]) <= 0.0)[0] if rows.ndim == 2 and len(rows) > 1 else []
    )
    if len(back):
        rows = rows[back[-1] + 1 :]
    t_s, a, edge = band_limit(*proxy(rows, params))
    fs_in = (len(t_s) - 1) / (t_s[-1] - t_s[0])
    n_out = round(seconds * SAMPLE_RATE)
    tau = np.arange(n_out) / SAMPLE_RATE
    spline = CubicSpline(t_s, a)
    span = t_s[-1] - t_s[0]
    if span >= seconds:  # the last n_out samples of `to_audio`'s grid
        n_full = math.floor(span * SAMPLE_RATE) + 1
        out = spline(t_s[0] + (n_full - n_out + np.arange(n_out)) / SAMPLE_RATE)
    else:
        n_seg = max(8, min(len(a), round(LOOP_WINDOW_S * fs_in)))
        seg = a[-n_seg:]
        f0 = dominant_frequency(t_s[-n_seg:], seg, f_min=20.0)
        period_s = loop_length(seg - seg.mean(), fs_in, f0, 0.6 * (n_seg - 1)) / fs_in
        xfade = min(XFADE_CYCLES / f0 if f0 > 0.0 else 0.1 * period_s, 0.4 * period_s, span - period_s)
        start = t_s[-1] - period_s  # the loop plays [start, t_end) over and over
        phase = np.mod(tau, period_s)
        out = spline(start + phase)
        into = phase > period_s - xfade  # near the joint: blend towards the samples before `start`
        if xfade > 0.0 and into.any():
            w = 0.5 - 0.5 * np.cos(math.pi * (phase[into] - (period_s - xfade)) / xfade)
            out[into] = (1.0 - w) * out[into] + w * spline(start + phase[into] - period_s)
    out = out / A_REF
    n_fade = min(int(FADE_S * SAMPLE_RATE), n_out // 4)
    if n_fade > 0:
        ramp = 0.5 - 0.5 * np.cos(math.pi * np.arange(n_fade) / n_fade)
        out[:n_fade] *= ramp
        out[-n_fade:] *= ramp[::-1]
    return Audio(out, SAMPLE_RATE, edge, fs_in)


__all__ = [
    "A_REF",
    "BAND_HZ",
    "SAMPLE_RATE",
    "Audio",
    "clip_audio",
    "clip_wav",
    "dbfs",
    "level_stats",
    "listen_clip",
    "pcm16",
    "proxy",
    "to_audio",
    "wav_bytes",
    "write_wav",
]
