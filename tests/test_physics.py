"""The paper's numbers, computed: frequencies, eigenvalues, critical speed, regimes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stickslip.model.analysis import stability
from stickslip.model.analysis.regime import stick_intervals, summarize
from stickslip.model.description.params import Params
from tests.conftest import cached_run
from tests.helpers import amplitude_at_speed, braking_run, stick_slip_phase


def test_pad_natural_frequencies(params: Params) -> None:
    f = stability.pad_frequencies_hz(params)
    assert round(f["x"], 1) == 3.1
    assert round(f["y"], 1) == 2.7
    assert round(f["phi"], 1) == 1.3


def test_frequencies_are_eigenvalues_of_the_undamped_pad(params: Params) -> None:
    """Omega_x,y,phi are the imaginary parts of the frictionless, undamped Jacobian."""
    p = params.with_(c_x=0.0, c_y=0.0, c_s=0.0, c=0.0, f_s=0.0, f_c=0.0)
    eq = stability.analyse(p, 1.0)
    im = np.sort(np.abs(eq.eigenvalues.imag)) / (2 * math.pi)
    for target in stability.pad_frequencies_hz(p).values():
        assert np.min(np.abs(im - target)) < 0.02 * target


@pytest.mark.parametrize(("v", "re", "im"), [(1.0, 0.22, 19.58), (2.0, -0.27, 19.58)])
def test_paper_eigenvalues(params: Params, v: float, re: float, im: float) -> None:
    """Each rounds to the printed digits (re was fitted through Delta, im is reproduced)."""
    eq = stability.analyse(params, v)
    z = stability.x_mode(params, eq.eigenvalues)
    assert z.real == pytest.approx(re, abs=0.005)
    assert z.imag == pytest.approx(im, abs=0.005)


def test_eigenvalues_barely_depend_on_the_frozen_contact_position(params: Params) -> None:
    zs = [
        stability.x_mode(params, stability.analyse(params, 1.0, s).eigenvalues)
        for s in np.linspace(0.0, 1.0, 5)
    ]
    assert np.ptp([z.real for z in zs]) < 1e-4


def test_critical_speed(params: Params) -> None:
    """Fig. 8's 1.25 to its printed digits (1.244 of the old Delta = 14.5 fails here)."""
    v_c = stability.critical_speed(params)
    assert v_c == pytest.approx(1.25, abs=0.005)
    assert stability.max_real_part(params, v_c - 0.05) > 0 > stability.max_real_part(params, v_c + 0.05)


def test_critical_speed_follows_the_stribeck_law(params: Params) -> None:
    """With damping c_x and slope (f_s - f_c)/v_s e^{-v/v_s}: v_c = v_s ln(b/a) (Eq. 6 linearised)."""
    g = params.groups
    eq = stability.analyse(params, 1.0)
    p_bar = abs(params.k_en * (eq.state[2] - eq.state[6] * 0.0))
    a = params.c_x / (2 * params.m * g.sqrt_eta0)
    b = g.eta6 * p_bar * (params.f_s - params.f_c) / params.v_s / (2 * params.m * g.eta0)
    assert stability.critical_speed(params) == pytest.approx(params.v_s * math.log(b / a), abs=0.01)


@pytest.mark.parametrize("v", [1.0, 2.0])
def test_disc_first_mode_is_the_papers_frequency(params: Params, v: float) -> None:
    """The boundary stiffness k is fitted so the disc mode sits at 1.25 Hz at v = 1 and v = 2
    (material frame: the same k at both; model/analysis/calibration.py)."""
    z = stability.disc_mode(stability.analyse(params, v))
    assert z.imag / (2 * math.pi) == pytest.approx(1.25, abs=0.005)
    assert z.real < 0


def test_disc_mode_fluctuates_with_the_contact_position(params: Params) -> None:
    """Eq. (9)'s time-varying stiffness (the paper's Fig. 7 remark): the contact springs weigh
    phi(sigma)^2, 1/2 at sigma = 0 (its mean), 1 at 1/8 and 0 at 3/8."""
    hz = {
        s: stability.disc_mode(stability.analyse(params, 2.0, s)).imag / (2 * math.pi)
        for s in (0, 1 / 8, 3 / 8)
    }
    assert hz[3 / 8] < hz[0] < hz[1 / 8]
    assert hz[1 / 8] - hz[3 / 8] < 0.05


def test_literal_disc_diverges(params: Params) -> None:
    """Eq. (9) exactly as printed (no flexible boundary, the axial terms of the paper frame): the
    disc mode M has a positive real eigenvalue."""
    lit = params.with_(disc="literal", frame="paper")
    for v, rate in ((1.0, 6.2), (2.0, 12.5)):
        z = stability.disc_mode(stability.analyse(lit, v))
        assert z.imag == pytest.approx(0.0, abs=1e-9)
        assert z.real == pytest.approx(rate, rel=0.02)


def test_v1_from_a_small_perturbation_reaches_stick_slip() -> None:
    r = cached_run(1.0, init="equilibrium", perturb=1e-6)
    assert r.ok
    s = summarize(r["t"], r["x_u"], r["stick_u"])
    assert s.regime == "stick-slip"
    assert s.stick_fraction > 0.02
    assert s.amplitude > 1e3 * 1e-6
    # the paper's 3.05 within 2 % (the table's criterion), the spectrum's peak where the time domain
    # puts it (1 / the mean time between stick onsets: 3.0897 against 3.0895), and below the bare
    # pad x mode (3.117) by more than 0.5 %: the stick phases lengthen the cycle (a pad ringing at
    # its own mode passed the old 3.05 +- 0.1)
    onsets = np.array([a for a, _ in stick_intervals(r["t"], r["stick_u"]) if a >= s.t_start])
    assert s.dominant_hz == pytest.approx(3.05, rel=0.02)
    assert s.dominant_hz == pytest.approx(1.0 / np.diff(onsets).mean(), rel=2e-3)
    assert s.dominant_hz < 0.995 * stability.pad_frequencies_hz(Params())["x"]


def test_v2_from_the_preload_settles_at_the_eigenvalue_rate() -> None:
    """From the preload state (x = 0, 0.011 from the equilibrium) the pads decay by more than
    five orders of magnitude in 100 time units, at the x mode's rate Re = -0.27."""
    r = cached_run(2.0)
    eq = stability.analyse(Params(), 2.0)
    dist = np.abs(r["x_u"] - eq.state[0])

    def peak(a: float) -> float:
        return float(dist[(r["t"] >= a) & (r["t"] < a + 10.0)].max())

    assert peak(0.0) > 1e-2 and peak(0.0) / peak(90.0) > 1e5
    rate = math.log(peak(30.0) / peak(10.0)) / 20.0
    assert rate == pytest.approx(stability.x_mode(Params(), eq.eigenvalues).real, rel=0.05)
    assert summarize(r["t"], r["x_u"], r["stick_u"]).stick_fraction == 0.0
    assert np.abs(r["M"][r["t"] >= 90.0]).max() < 1e-4  # the disc settles too


def test_v2_from_preload_settles_and_disc_is_bounded() -> None:
    r = cached_run(2.0)
    assert r.ok
    assert summarize(r["t"], r["x_u"], r["stick_u"]).regime == "steady"
    assert np.abs(r["M"]).max() < 1e-2


def test_pads_are_mirrored_apart_from_the_sin_phi_terms() -> None:
    """Upper and lower pad move alike (the paper shows only the upper one)."""
    r = cached_run(1.0)
    upper = summarize(r["t"], r["x_u"], r["stick_u"])
    lower = summarize(r["t"], r["x_l"], r["stick_l"])
    assert upper.amplitude == pytest.approx(lower.amplitude, rel=0.01)
    assert upper.dominant_hz == pytest.approx(lower.dominant_hz, rel=0.01)
    assert upper.stick_fraction == pytest.approx(lower.stick_fraction, abs=0.01)
    n = len(r["t"]) // 2
    assert np.max(np.abs(r["x_u"][n:] - r["x_l"][n:])) < 0.05 * np.ptp(r["x_u"][n:])
    # the K_t2 (x/eta6 - F/K_t1) sin(phi) terms of Eqs. (4b, e) are not mirrored: ~1.5e-4 of y
    assert np.allclose(r["y_u"][n:], -r["y_l"][n:], rtol=0, atol=2e-4 * Params().y_static)


@pytest.mark.slow
@pytest.mark.parametrize("decel", [-0.005, -0.002])
def test_braking_stays_bounded_to_standstill_and_beyond(decel: float) -> None:
    r = braking_run(decel)
    assert r.ok, r.message
    assert r["v"][-1] == 0.0
    assert np.isfinite(r.trace).all()
    assert np.abs(r["M"]).max() < 1e-2
    assert np.abs(r["x_u"]).max() < 0.5
    # stick-slip appears below the critical speed and lasts until standstill
    t_first, _, amp, _ = stick_slip_phase(decel)
    v_first = 2.0 + decel * t_first
    assert 0.5 < v_first < stability.critical_speed(Params())
    assert amp > 0.02


@pytest.mark.slow
def test_faster_braking_shortens_the_stick_slip_phase() -> None:
    """The paper's first braking claim, measured: the phase runs from the first stick to the stick
    that holds the pad for good, and every cycle in between sticks (no stick onsets further apart
    than two periods of the pads' x mode: measured 0.47 at most, 1.45 periods, as the cycle slows
    near standstill); the pad is held within half a time unit of the disc's stop (measured 0.15 and
    0.20 before it). The onset is delayed below v_c by the slow passage through the Hopf point, more
    for faster braking (v_first 0.85 against 0.92), so the phase is shorter by more than kinematics'
    0.4."""
    fast, slow = stick_slip_phase(-0.005), stick_slip_phase(-0.002)
    period_x = 1.0 / stability.pad_frequencies_hz(Params())["x"]
    for (_, t_held, _, gap), decel in ((fast, -0.005), (slow, -0.002)):
        assert abs(t_held - 2.0 / -decel) < 0.5 and gap < 2.0 * period_x, (decel, t_held, gap)
    v_fast, v_slow = 2.0 - 0.005 * fast[0], 2.0 - 0.002 * slow[0]
    assert v_fast < v_slow - 0.05 and v_slow < stability.critical_speed(Params()) - 0.2
    assert fast[1] - fast[0] < 0.4 * (slow[1] - slow[0])


@pytest.mark.slow
@pytest.mark.parametrize("v", [0.8, 0.6, 0.4, 0.2])
def test_at_equal_speed_the_braking_rate_does_not_change_the_amplitude(v: float) -> None:
    """The stick-slip cycle is slaved to the instantaneous speed: at the same v both braking runs
    have the same amplitude (within 1 %), and it shrinks as v falls."""
    fast, slow = amplitude_at_speed(-0.005, v), amplitude_at_speed(-0.002, v)
    assert fast == pytest.approx(slow, rel=0.01)
    assert amplitude_at_speed(-0.005, v - 0.1) < fast


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="the cycle is slaved to v: at equal speed faster braking gives the same amplitude "
    "(docs/model.md, 'Reproduced'), the paper's conclusion (3) does not hold",
)
def test_faster_braking_enlarges_the_amplitude() -> None:
    """Conclusion (3) of the paper, read at equal instantaneous speed (the only fair comparison)."""
    assert amplitude_at_speed(-0.005, 0.6) > 1.05 * amplitude_at_speed(-0.002, 0.6)


def test_dominant_frequency_stays_inside_its_peak_bin() -> None:
    """The parabolic refinement never leaves the peak's bin: a tone between bins is refined
    (to better than a tenth of a bin), and the diverging v = 3 run (a monotone spectrum whose
    largest bin above f_min sits at its edge) is reported at that bin, never at a negative
    frequency (it was -0.229 before)."""
    from stickslip.model.analysis.regime import dominant_frequency, spectrum
    from stickslip.model.integration.simulate import simulate

    t = np.arange(0.0, 20.0, 0.005)
    f_true = 3.0 + 0.37 / 20.0  # between two bins of a 20-unit window
    got = dominant_frequency(t, np.sin(2 * np.pi * f_true * t))
    assert abs(got - f_true) < 0.1 / 20.0
    # Eq. (9) in the paper frame at the previous calibration: blows up at t = 2.65
    run = simulate(
        Params({"v": 3.0, "frame": "paper", "k": 5.7e7, "delta": 14.5}), t_end=20.0, sample_every=50
    )
    half = len(run["t"]) // 2
    tt, xx = run["t"][half:], run["x_u"][half:]
    f, _ = spectrum(tt, xx)
    got = dominant_frequency(tt, xx)
    assert got >= 0.1 - 0.5 * (f[1] - f[0]) and got > 0.0


@pytest.mark.slow
def test_after_standstill_the_stick_law_freezes_and_tanh_vibrates_briefly() -> None:
    """Fig. 10's "the vibration lasts for a short time" after the disc stops (t = 400): with the
    stick law the pad is held at once (x constant within 0.5 time units); with tanh (viscous near
    v_r = 0) it goes on oscillating, never stuck, for about 2 time units, then creeps."""
    stick = braking_run(-0.005)
    tanh = cached_run(2.0, t_end=450.0, sample_every=20, decel=-0.005, friction="tanh")
    t_stop = 400.0

    def window(r, a: float, b: float) -> np.ndarray:
        return (r["t"] >= t_stop + a) & (r["t"] < t_stop + b)

    assert np.ptp(stick["x_u"][window(stick, 0.5, 50.0)]) == 0.0
    assert np.abs(stick["xd_u"][window(stick, 0.5, 50.0)]).max() < 1e-12
    assert np.abs(tanh["xd_u"][window(tanh, 0.0, 2.0)]).max() > 1e-3
    assert tanh["stick_u"][window(tanh, 0.0, 1.5)].max() == 0.0  # slipping, |v_r| > v_stick
    assert tanh["stick_u"][window(tanh, 5.0, 50.0)].min() == 1.0  # then creeping inside the band
