"""The panels without a browser: y axes whose ticks stay distinct, the Campbell grid and its
verdict, the units toggle, the spectrum (app/live/panels/: plots.py,
campbell.py, display.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from stickslip.model.description.params import Params


# --- the panel: axes, Campbell grid, units -------------------------------------------------
def uplot_ticks(lo: float, hi: float, n: int = 6) -> list[str]:
    """Tick labels as uPlot prints them by default: evenly spaced, at most three decimals."""
    return [f"{round(v, 3):g}" for v in np.linspace(lo, hi, n)]


@pytest.mark.parametrize(
    ("lo", "hi"),
    [
        (0.011, 0.011 + 2e-6),  # x at v = 2 (steady sliding): the reported "0.011" at every tick
        (0.0110423, 0.0110423),  # exactly flat
        (0.0, 0.0),
        (-3e-9, 4e-9),  # tiny around zero
        (0.25, 0.5),  # mu in stick-slip: no scaling needed
        (-0.05, 0.06),
    ],
)
def test_y_frame_keeps_tick_labels_distinct(lo: float, hi: float) -> None:
    from stickslip.app.live.panels.plots import y_frame

    frame = y_frame(lo, hi)
    shown = frame.apply(np.array([lo, hi]))
    assert frame.lo <= shown[0] <= shown[1] <= frame.hi  # the data lies inside the range
    ticks = uplot_ticks(frame.lo, frame.hi)
    assert len(set(ticks)) == len(ticks), ticks
    if hi - lo >= 0.01:
        assert frame.offset == 0.0 and frame.exponent == 0  # plain numbers where they suffice
    label = frame.label("x")
    assert ("×10" in label) == (frame.exponent != 0) and ("−" in label or "+" in label) == (frame.offset != 0)


def test_y_frame_is_kept_while_the_data_stays_inside() -> None:
    from stickslip.app.live.panels.plots import y_frame

    frame = y_frame(0.0110, 0.0110 + 2e-6)
    assert frame.holds(0.0110 + 1e-7, 0.0110 + 1.9e-6)  # a little movement: the axis stays
    assert not frame.holds(0.0, 0.05)  # stick-slip starts: re-frame
    assert not frame.holds(0.0110, 0.0110 + 1e-9)  # the data shrank to a sliver: re-frame


@pytest.mark.parametrize(
    ("decel", "v", "t_end"),
    [(-0.05, 1.0, 40.0), (0.0, 2.0, 200.0)],  # braked to rest at t = 20; steady sliding at v = 2
)
def test_the_span_floor_keeps_round_off_flat(decel: float, v: float, t_end: float) -> None:
    """At rest v_r is 0 to round-off (the axis read ×10⁻¹⁵) and at v = 2 mu is constant to 1e-9 (×10⁻⁹):
    with the page's floors every time plot shows plain ticks there, in both unit systems, while the
    stick-slip at v = 1 is framed as without a floor."""
    from stickslip.app.live.panels.display import Display
    from stickslip.app.live.panels.layout import span_floors
    from stickslip.app.live.panels.plots import y_frame
    from stickslip.app.live.panels.snapshot import HISTORY_TIME
    from stickslip.model.description.units import Units
    from stickslip.model.systems.layout import CH
    from tests.conftest import cached_run

    def frames(run, d: Display) -> dict[str, tuple[object, object]]:
        t = run.trace[:, CH["t"]]
        h = run.trace[t > t[-1] - HISTORY_TIME]
        shown = {
            "x": d.x(h[:, [CH["x_u"], CH["x_l"]]]),
            "v_r": d.speed(h[:, [CH["vr_u"], CH["vr_l"]]]),
            "mu": h[:, [CH["mu_u"], CH["mu_l"]]],
        }
        floor = span_floors(d)
        return {k: (y_frame(y.min(), y.max(), floor[k]), y_frame(y.min(), y.max())) for k, y in shown.items()}

    run = cached_run(v, t_end=t_end, sample_every=10, decel=decel)
    magnified = 0
    for system in ("dimensionless", "physical"):
        d = Display(Units.of(Params()), system)
        for name, (floored, bare) in frames(run, d).items():
            assert floored.exponent == 0 and floored.offset == 0.0, (system, name, floored)
            magnified += bare.exponent <= -6  # what the page showed without a floor
    assert magnified >= 2  # the case is real: round-off spans 1e-9 or less on at least two plots
    # a span of exactly the floor (as the page saw at v = 2, x at 0.0110741: "x (×10⁻³)") is plain too
    assert y_frame(0.0110741, 0.0110741 + 1e-9, span_floors(Display(Units.of(Params())))["x"]).exponent == 0
    stick_slip = frames(cached_run(1.0, t_end=60.0, sample_every=10), Display(Units.of(Params())))
    for name, (floored, bare) in stick_slip.items():
        assert floored == dataclasses.replace(bare, min_span=floored.min_span), name


def test_campbell_growth_changes_sign_at_the_critical_speed(params: Params) -> None:
    """The Campbell grid's largest growth rate is positive below v_c and negative above it,
    crossing zero at stability.critical_speed; the unstable mode is the pads' x mode."""
    from stickslip.model.analysis import stability

    grid = np.linspace(0.3, 2.0, 18)
    camp = stability.campbell(params, grid)
    v_c = camp.critical_speed
    assert v_c == pytest.approx(stability.critical_speed(params))
    top = np.nanmax(camp.growth, axis=1)
    assert np.all(top[grid < v_c - 0.05] > 0) and np.all(top[grid > v_c + 0.05] < 0)
    j = int(np.nanargmax(camp.growth[0]))
    assert camp.names[j].startswith("pads x")
    omega_x = stability.pad_frequencies_hz(params)["x"]
    assert camp.frequency[0, j] == pytest.approx(omega_x, rel=0.05)
    for k in (0, 9, 17):  # the grid agrees with the eigenvalues at that speed
        ev = stability.analyse(params, grid[k]).eigenvalues
        assert top[k] == pytest.approx(ev[0].real, abs=1e-9)


def test_verdict_from_the_grid_matches_the_eigenvalues(params: Params) -> None:
    from stickslip.app.live.panels.campbell import CAMPBELL_POINTS, CAMPBELL_V_HI, CAMPBELL_V_LO, verdict_from
    from stickslip.model.analysis import stability

    camp = stability.campbell(params, np.linspace(CAMPBELL_V_LO, CAMPBELL_V_HI, CAMPBELL_POINTS))
    for v in (0.8, 1.0, 1.6):
        got = verdict_from(camp, v)["max_real"]
        assert got == pytest.approx(stability.max_real_part(params, v), abs=0.02)
    assert verdict_from(camp, 0.0)["max_real"] is None


def test_display_converts_through_model_units(params: Params) -> None:
    from stickslip.app.live.panels.display import Display
    from stickslip.model.description.units import Units

    u = Units.of(params)
    phys, dim = Display(u, "physical"), Display(u, "dimensionless")
    assert dim.time(2.0) == 2.0 and dim.freq(3.09) == 3.09
    assert phys.time(1.0) == pytest.approx(1e3 * u.seconds(1.0))  # ms
    assert phys.freq(3.09) == pytest.approx(u.hz(3.09) / 1e3)  # kHz: ~4.46
    assert phys.speed(1.0) == pytest.approx(u.speed_m_s(1.0))
    assert phys.growth(0.2) == pytest.approx(u.rate_per_s(0.2))
    assert "dimensionless" in dim.note() and "SI" in phys.note()
    for note in (dim.note(), phys.note()):  # the paper's scales told against a car's disc (issue 24)
        speed = f"put v = 1 at {u.speed_m_s(1.0):.0f} m/s, where a car's brake disc slides at 5-40 m/s"
        assert speed in note and "not a car brake" in note, note


def test_spectrum_db_peaks_at_the_stick_slip_frequency() -> None:
    from stickslip.app.live.panels.plots import SPECTRUM_FLOOR_DB, SPECTRUM_MAX, spectrum_db
    from tests.conftest import cached_run

    run = cached_run(1.0, t_end=60.0, sample_every=50)
    rows = run.trace[run.trace[:, 0] > 40.0]
    f, db = spectrum_db(rows)
    assert f[0] == 0.0 and f[-1] == SPECTRUM_MAX  # a fixed grid: the chart's x range never moves
    assert db.max() == pytest.approx(0.0, abs=0.5) and db.min() >= SPECTRUM_FLOOR_DB
    assert f[np.argmax(db)] == pytest.approx(3.09, abs=0.1)  # the paper's stick-slip at v = 1
    assert np.all(spectrum_db(rows[:10])[1] == SPECTRUM_FLOOR_DB)  # too short: no spectrum


def test_a_pad_at_rest_has_no_dominant_frequency() -> None:
    """Braked to rest (v = 1 at a-bar = -0.05: v = 0 at t = 20) the stuck pads hold x exactly, and the
    largest bin of the round-off's spectrum (the window's lowest) read '0.2 cycles/unit'; stick-slip
    keeps its frequency."""
    from stickslip.app.live.panels.display import Display
    from stickslip.app.live.panels.layout import frequency_text
    from stickslip.app.live.panels.snapshot import HISTORY_TIME, window_statistics
    from stickslip.model.systems.layout import CH
    from tests.conftest import cached_run

    def window(run) -> np.ndarray:
        t = run.trace[:, CH["t"]]
        return run.trace[t > t[-1] - HISTORY_TIME]

    stuck, dom = window_statistics(window(cached_run(1.0, t_end=40.0, sample_every=10, decel=-0.05)))
    assert stuck > 0.99 and dom == 0.0
    stick, dom = window_statistics(window(cached_run(1.0, t_end=60.0, sample_every=10)))
    assert 0.05 < stick < 0.2 and dom == pytest.approx(3.09, abs=0.05)  # the paper's stick-slip at v = 1
    assert frequency_text(0.0, Display(Params())) == "— (no oscillation)"
    assert frequency_text(3.09, Display(Params())) == "3.09 cycles/unit"
