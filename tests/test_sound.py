"""The run's sound, judged from the WAV files themselves: pitch in Hz, levels across runs, the Listen clip."""

from __future__ import annotations

import io
import json
import re
import subprocess
import sys
import wave
from pathlib import Path

import numpy as np
import pytest

from stickslip.app import sound
from stickslip.model.analysis.regime import dominant_frequency, summarize
from stickslip.model.description.params import Params
from stickslip.model.description.units import Units
from stickslip.model.systems.layout import CH, N_CH
from tests.conftest import cached_run

BIN = Path(sys.executable).parent
SAMPLE_EVERY = 50  # the CLI's default


def read_wav(data: bytes | Path) -> tuple[np.ndarray, int]:
    """(samples in units of full scale, sample rate) of a 16-bit mono WAV, read with the standard library."""
    raw = data.read_bytes() if isinstance(data, Path) else data
    with wave.open(io.BytesIO(raw), "rb") as w:
        assert (w.getnchannels(), w.getsampwidth()) == (1, 2)
        rate = w.getframerate()
        pcm = np.frombuffer(w.readframes(w.getnframes()), dtype="<i2")
    return pcm.astype(float) / 32767.0, rate


def file_hz(x: np.ndarray, rate: int) -> float:
    """The dominant frequency of samples, in Hz (Hann-windowed FFT, parabola-refined)."""
    return dominant_frequency(np.arange(len(x)) / rate, x, f_min=50.0)


def rms_db(x: np.ndarray) -> float:
    rms = float(np.sqrt(np.mean(np.square(x))))
    return 20.0 * np.log10(rms) if rms > 0.0 else -np.inf


def second_half(x: np.ndarray) -> np.ndarray:
    """The file after its start-up transient (the same window `stickslip check` uses)."""
    return x[len(x) // 2 :]


def wav_of(tmp_path: Path, name: str, v: float, **kw: object) -> tuple[np.ndarray, int, dict]:
    r = cached_run(v, sample_every=SAMPLE_EVERY, **kw)
    assert r.ok, r.message
    stats = sound.write_wav(tmp_path / f"{name}.wav", r.trace, r.params)
    x, rate = read_wav(tmp_path / f"{name}.wav")
    return x, rate, stats


def test_run_wav_pitch_is_the_stick_slip_frequency_in_hz(tmp_path: Path) -> None:
    """`stickslip run --wav`: the file's pitch = the run's dimensionless frequency x sqrt(eta0) (1 %)."""
    wav = tmp_path / "v1.wav"
    r = subprocess.run(
        [
            str(BIN / "stickslip"),
            "run",
            "--v",
            "1",
            "--out",
            str(tmp_path / "v1.rrd"),
            "--wav",
            str(wav),
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    sqrt_eta0 = Units.of(Params()).sqrt_eta0
    assert out["regime"] == "stick-slip"
    assert out["dominant_hz_physical"] == pytest.approx(out["dominant_hz"] * sqrt_eta0, rel=1e-12)
    assert out["duration_s_physical"] == pytest.approx(100.0 / sqrt_eta0, rel=1e-12)  # 69 ms
    assert out["amplitude_mm"] == pytest.approx(out["amplitude"] * 1e3, rel=1e-12)  # L = 1 m
    x, rate = read_wav(wav)
    assert rate >= 44_100
    assert len(x) / rate == pytest.approx(out["duration_s_physical"], abs=2.0 / rate)
    assert out["wav"]["path"] == str(wav) and out["wav"]["clipped_samples"] == 0
    assert file_hz(second_half(x), rate) == pytest.approx(out["dominant_hz"] * sqrt_eta0, rel=0.01)
    assert 4.3e3 < file_hz(second_half(x), rate) < 4.6e3  # squeal, about 4.46 kHz


def test_pitch_follows_the_disc_material(tmp_path: Path) -> None:
    """A softer disc (E/2) rings lower in Hz; the file still matches frequency x sqrt(eta0) of its Params."""
    x, rate, _ = wav_of(tmp_path, "soft", 1.0, e=98e9)
    r = cached_run(1.0, sample_every=SAMPLE_EVERY, e=98e9)
    s = summarize(r["t"], r["x_u"], r["stick_u"])
    assert s.regime == "stick-slip"
    assert file_hz(second_half(x), rate) == pytest.approx(Units.of(r.params).hz(s.dominant_hz), rel=0.01)


def test_steady_sliding_is_40_db_quieter_than_stick_slip(tmp_path: Path) -> None:
    """The level reference is fixed, so a v = 2 steady run is near silence beside v = 1 stick-slip."""
    loud, _, loud_stats = wav_of(tmp_path, "v1", 1.0)
    quiet, _, _ = wav_of(tmp_path, "v2", 2.0)
    at_rest, _, _ = wav_of(tmp_path, "v2eq", 2.0, init="equilibrium")
    assert -20.0 < rms_db(second_half(loud)) < -3.0 and loud_stats["clipped_samples"] == 0
    assert rms_db(second_half(quiet)) <= rms_db(second_half(loud)) - 40.0  # after the start-up transient
    assert rms_db(at_rest) <= rms_db(loud) - 40.0  # started at its equilibrium: the whole file


def test_braking_gets_louder_when_stick_slip_starts(tmp_path: Path) -> None:
    """Braking from v0 = 1.6 at a-bar = -0.01: the pads start to stick near v = 0.9; the file gets louder."""
    kw = {"decel": -0.01}
    x, rate, _ = wav_of(tmp_path, "brake", 1.6, **kw)
    r = cached_run(1.6, sample_every=SAMPLE_EVERY, **kw)
    stuck = r["stick_u"] > 0.5
    assert stuck.any() and not stuck[: len(stuck) // 2].any()  # onset within the run, not at its start
    onset = Units.of(r.params).seconds(r["t"][np.argmax(stuck)])

    def window(t0: float, t1: float) -> np.ndarray:
        return x[int(t0 * rate) : int(t1 * rate)]

    unit = Units.of(r.params).second_per_unit
    before = window(onset - 30 * unit, onset - 10 * unit)
    after = window(onset + 5 * unit, onset + 25 * unit)
    assert len(before) > 100 and len(after) > 100
    assert rms_db(after) >= rms_db(before) + 20.0


def test_anti_alias_and_level() -> None:
    """A tone in the pads' velocity: 4.46 kHz passes at its level, 30 kHz (18 kHz once aliased) does not."""
    p = Params()
    u = Units.of(p)
    t = np.arange(20_000) * 5e-3  # the trace's time grid at sample_every 50, dt 1e-4
    rows = np.zeros((len(t), N_CH))
    rows[:, CH["t"]] = t
    levels = {}
    for f_hz in (4.46e3, 30e3):
        f = f_hz / u.sqrt_eta0  # cycles per unit
        a_peak = 0.5 * sound.A_REF  # m/s², -6 dBFS
        rows[:, CH["xd_u"]] = a_peak / (2 * np.pi * f * u.length * u.sqrt_eta0**2) * np.sin(2 * np.pi * f * t)
        x, rate = read_wav(sound.wav_bytes(rows, p))
        mid = x[len(x) // 4 : -len(x) // 4]  # away from the filter's edge effects
        levels[f_hz] = rms_db(mid)
        if f_hz < 20e3:
            assert file_hz(mid, rate) == pytest.approx(f_hz, rel=1e-3)
    assert levels[4.46e3] == pytest.approx(20 * np.log10(0.5 / np.sqrt(2)), abs=0.2)
    assert levels[30e3] <= levels[4.46e3] - 70.0


def test_clipping_is_counted_not_hidden() -> None:
    samples = np.array([0.5, 1.5, -2.0, -1.0, 0.0])
    pcm, clipped = sound.pcm16(samples)
    assert clipped == 2
    assert sound.level_stats(sound.Audio(samples, 48_000, 20e3, 289e3))["clipped_samples"] == 2
    assert list(np.frombuffer(pcm, dtype="<i2")) == [16384, 32767, -32767, -32767, 0]


def test_listen_clip_loops_whole_cycles_without_a_click() -> None:
    """The live page's clip from ~5 units of history: ~2 s, same pitch and level, no click at the joints."""
    r = cached_run(1.0, sample_every=SAMPLE_EVERY)
    window = r.trace[r["t"] > r["t"][-1] - 5.0]  # the live history: ~3.5 ms of sound
    x, rate = read_wav(sound.clip_wav(window, r.params, seconds=2.0))
    assert len(x) / rate == pytest.approx(2.0, abs=1e-3)
    direct, _ = read_wav(sound.wav_bytes(window, r.params))
    s = summarize(r["t"], r["x_u"], r["stick_u"])
    body = x[rate // 10 : -rate // 10]  # inside the fades at the ends
    assert file_hz(body, rate) == pytest.approx(Units.of(r.params).hz(s.dominant_hz), rel=0.003)
    assert rms_db(body) == pytest.approx(rms_db(direct), abs=1.0)
    steepest = np.max(np.abs(np.diff(direct)))
    assert np.max(np.abs(np.diff(body))) <= 1.05 * steepest  # a click would be a step beyond the signal's


def test_listen_clip_of_a_long_trace_is_its_last_seconds() -> None:
    r = cached_run(1.0, sample_every=SAMPLE_EVERY)
    seconds = 0.02
    x, rate = read_wav(sound.clip_wav(r.trace, r.params, seconds=seconds))
    full, _ = read_wav(sound.wav_bytes(r.trace, r.params))
    assert len(x) == round(seconds * rate)
    mid = slice(len(x) // 4, 3 * len(x) // 4)  # away from the fades
    assert np.allclose(x[mid], full[-len(x) :][mid], atol=2.0 / 32767)


@pytest.mark.parametrize("bad", [np.zeros((3, N_CH)), np.zeros((10, 5))])
def test_too_little_trace_is_refused(bad: np.ndarray) -> None:
    with pytest.raises(ValueError, match="rows"):
        sound.wav_bytes(bad, Params())


def test_listen_clip_is_the_sound_of_now() -> None:
    """A long live history (braking: quiet, then stick-slip) loops its last 20 ms, not the quiet start."""
    r = cached_run(1.6, sample_every=SAMPLE_EVERY, decel=-0.01)
    window = r.trace[r["t"] > 20.0]  # 80 units = 55 ms; stick-slip starts near t = 68
    x, rate = read_wav(sound.clip_wav(window, r.params, seconds=1.0))
    direct, _ = read_wav(sound.wav_bytes(window, r.params))
    now = direct[-round(sound.LOOP_WINDOW_S * rate) :]
    body = x[rate // 10 : -rate // 10]
    assert rms_db(body) == pytest.approx(rms_db(now), abs=1.5)
    assert rms_db(body) >= rms_db(direct[: len(direct) // 2]) + 20.0


def test_listen_clip_after_a_reset_uses_the_new_run() -> None:
    """A history that spans a reset (time steps back) is heard from the reset on."""
    loud = cached_run(1.0, sample_every=SAMPLE_EVERY)
    quiet = cached_run(2.0, sample_every=SAMPLE_EVERY, init="equilibrium")
    rows = np.concatenate([loud.trace[loud["t"] > 95.0], quiet.trace[quiet["t"] < 5.0]])
    x, _ = read_wav(sound.clip_wav(rows, loud.params))
    assert rms_db(x) < -60.0


def test_a_coarse_trace_is_reported_not_passed_off(tmp_path: Path) -> None:
    """Sampled every 2000 steps (7.2 kHz physical) the squeal cannot be heard: the stats say so."""
    coarse = cached_run(1.0, t_end=20.0, sample_every=2000)
    stats = sound.write_wav(tmp_path / "coarse.wav", coarse.trace, coarse.params)
    assert stats["trace_rate_hz"] == pytest.approx(Units.of(coarse.params).sqrt_eta0 / 0.2, rel=1e-9)
    assert stats["band_hz"] < sound.BAND_HZ and "aliased" in stats["note"]
    fine = cached_run(1.0, sample_every=SAMPLE_EVERY)
    assert "note" not in sound.write_wav(tmp_path / "fine.wav", fine.trace, fine.params)


def test_run_summary_prints_both_unit_systems(tmp_path: Path) -> None:
    wav = tmp_path / "short.wav"
    r = subprocess.run(
        [str(BIN / "stickslip"), "run", "--t-end", "20", "--out", str(tmp_path / "s.rrd"), "--wav", str(wav)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    sqrt_eta0 = Units.of(Params()).sqrt_eta0
    f, khz = re.search(r"dominant\s+([0-9.]+) cycles per unit = ([0-9.]+) kHz", r.stdout).groups()
    assert float(khz) * 1e3 == pytest.approx(float(f) * sqrt_eta0, rel=1e-3)
    units, ms = re.search(r"duration\s+([0-9.]+) units = ([0-9.]+) ms", r.stdout).groups()
    assert (float(units), float(ms)) == (20.0, pytest.approx(20e3 / sqrt_eta0, rel=1e-3))
    amp, mm = re.search(r"amplitude\s+([0-9.]+) = ([0-9.]+) mm", r.stdout).groups()
    assert float(mm) == pytest.approx(float(amp) * 1e3, rel=1e-3)
    assert re.search(rf"sound\s+{re.escape(str(wav))} \(13\.8\d ms at 48 kHz, RMS -\d+\.\d dBFS", r.stdout)


@pytest.mark.slow
def test_the_browser_decodes_the_listen_clip_at_its_pitch() -> None:
    """Chromium's own decoder (an <audio> element and Web Audio) reads the clip: 2 s, 4.46 kHz."""
    import base64

    from tests.browser import browser_page

    r = cached_run(1.0, sample_every=SAMPLE_EVERY)
    clip = sound.clip_wav(r.trace[r["t"] > r["t"][-1] - 5.0], r.params)
    b64 = base64.b64encode(clip).decode()
    with browser_page() as page:
        page.set_content(f'<audio id="a" controls src="data:audio/wav;base64,{b64}"></audio>')
        page.wait_for_function("document.getElementById('a').readyState >= 1", timeout=20_000)
        duration = page.evaluate("document.getElementById('a').duration")
        got = page.evaluate(
            """async (b64) => {
                const bytes = Uint8Array.from(atob(b64), c => c.charCodeAt(0));
                const ctx = new OfflineAudioContext(1, 1, 48000);
                const buf = await ctx.decodeAudioData(bytes.buffer);
                const x = buf.getChannelData(0);
                let up = 0;  // upward zero crossings in the middle second
                for (let i = 24000; i < 72000; i++) if (x[i - 1] < 0 && x[i] >= 0) up++;
                return {rate: buf.sampleRate, n: buf.length, up: up};
            }""",
            b64,
        )
    assert duration == pytest.approx(2.0, abs=1e-3)
    assert got["rate"] == 48000 and got["n"] == 96000
    s = summarize(r["t"], r["x_u"], r["stick_u"])
    assert got["up"] == pytest.approx(Units.of(r.params).hz(s.dominant_hz), rel=0.01)  # crossings per second


def test_run_reports_clipping(tmp_path: Path) -> None:
    """The printed literal disc diverges at v = 2: its last samples are beyond full scale, and run says so."""
    wav = tmp_path / "diverging.wav"
    args = ["run", "--set", "disc=literal", "--v", "2", "--out", str(tmp_path / "d.rrd"), "--wav", str(wav)]
    r = subprocess.run(
        [str(BIN / "stickslip"), *args, "--json"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 1  # the run blew up (physically): the WAV holds what was simulated
    clipped = json.loads(r.stdout)["wav"]["clipped_samples"]
    assert clipped > 0 and f"{clipped:,} samples clipped" in r.stderr
    x, _ = read_wav(wav)
    assert np.count_nonzero(np.abs(x) == 1.0) >= clipped


def test_listen_is_at_run_wavs_level_and_says_so(tmp_path: Path) -> None:
    """Issue 24 measured Listen at -22.4 dBFS RMS beside `run --wav`'s -10.4 at v = 1. Both use one full
    scale: the clip of a settled run's live history (100 units, the live page's sampling) is within
    0.5 dB of the run's WAV after its start, and the page's line states the level and the scale; a
    young run's clip (t <= 3, the growth from equilibrium in its loop) is quieter, and its line says why."""
    r = cached_run(1.0, sample_every=SAMPLE_EVERY)
    x_run, _, stats = wav_of(tmp_path, "run", 1.0)
    wav, line = sound.listen_clip(r.trace, r.params, seconds=2.0)
    x, rate = read_wav(wav)
    body = x[rate // 10 : -rate // 10]
    assert rms_db(body) == pytest.approx(rms_db(second_half(x_run)), abs=0.5)
    assert stats["rms_dbfs"] == pytest.approx(rms_db(x_run), abs=0.1)
    rms = float(line.split(" dBFS RMS")[0])
    assert rms == pytest.approx(rms_db(x), abs=0.1) and "stickslip run --wav" in line and "young" not in line
    young, young_line = sound.listen_clip(r.trace[r["t"] <= 3.0], r.params, seconds=2.0)
    assert rms_db(read_wav(young)[0]) < rms_db(body) - 5.0
    assert "the run is young" in young_line
