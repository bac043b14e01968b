"""The live page's controls: Run, Physics, View and Record, each callback posting one command.

`live_controls` lays them out on a viser server for a `LiveSim` (stickslip.app.live.session); every
callback only posts a command to the simulation thread (or sets a drawing-only view
setting), and the returned ``follow`` moves the v slider with the running speed while the
disc brakes. What a physics control may offer is the parameter's own range,
stickslip.model.description.params.SPECS: `SLIDERS` and `BRAKE` keep only each control's
typical display span and step (`UiSpan`), and `slider_range` clips that span to SPECS (an
open lower end starts one step above it) and widens it to hold the starting value, so a
control never offers a value `Params` refuses and never hides the value a run started with.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import viser

from stickslip.app.live import requests as rq
from stickslip.app.live.panels.display import Display
from stickslip.app.live.panels.layout import exaggeration_sliders
from stickslip.app.live.panels.snapshot import Snapshot
from stickslip.app.live.session import STEP_TIME, LiveSim
from stickslip.model.description.params import SPECS, Params


@dataclass(frozen=True)
class UiSpan:
    """A control's typical display span [lo, hi] and step; what it may offer is SPECS[key]'s."""

    key: str
    lo: float
    hi: float
    step: float
    label: str


SLIDERS = (
    UiSpan("v", 0.0, 2.3, 0.01, "v (disc speed)"),
    UiSpan("decel", -0.05, 0.0, 0.001, "a-bar (deceleration)"),
    UiSpan("delta", 0.0, 30.0, 0.1, "preload delta"),
    UiSpan("f_s", 0.0, 1.0, 0.01, "f_s (static)"),
    UiSpan("f_c", 0.0, 1.0, 0.01, "f_c (Coulomb)"),
    UiSpan("v_s", 0.05, 2.0, 0.01, "v_s (Stribeck)"),
    UiSpan("c_x", 0.0, 1000.0, 5.0, "c_x (pad damping)"),
)
#: The Brake input: a deceleration from SPECS["decel"]'s lowest down to the gentlest brake
#: (a brake needs a-bar < 0: 0 is no braking), starting at BRAKE_START.
BRAKE = UiSpan("decel", -math.inf, -1e-6, 0.001, "brake a-bar")
BRAKE_START = -0.005
RATE_LOG10 = (-2.0, 3.0)  # the rate slider's visible range (log10 of time units per second)
#: The v slider follows the running speed (braking) unless the user moved it this recently.
FOLLOW_AFTER_S = 1.0


def slider_range(span: UiSpan, value: float) -> tuple[float, float]:
    """``span``'s (lo, hi) clipped to SPECS[span.key] and widened to hold ``value``.

    An open lower end (``lo_open``: the value itself is refused) starts one step above it.
    ValueError when the span and SPECS do not overlap (a table entry to fix).
    """
    spec = SPECS[span.key]
    lo, hi = max(span.lo, spec.lo), min(span.hi, spec.hi)
    if spec.lo_open and lo <= spec.lo:
        lo = spec.lo + span.step
    if not lo <= hi:
        raise ValueError(
            f"control {span.label!r}: span [{span.lo:g}, {span.hi:g}] outside {spec.range_text()}"
        )
    return min(lo, value), max(hi, value)


def rate_label(display: Display | None) -> str:
    """The rate slider's label: its value is log10 of time units per wall second; in physical units
    it says what 0 (one time unit per second) is in ms of the run."""
    if display is None or not display.physical:
        return "rate log10 (time units/s)"
    return f"rate log10 (0: {display.time(1.0):.3g} ms of the run per s)"


def live_controls(
    server: viser.ViserServer, sim: LiveSim, view: object
) -> Callable[[Snapshot, Display | None], None]:
    """Buttons and sliders: each callback posts one command. Returns ``follow(snapshot, display)``,
    which moves the v slider with the running speed (braking) and the a-bar slider with the
    run's deceleration (the Brake button sets it, and Reset keeps it) on the render thread."""
    gui = server.gui
    p: Params = sim.params
    with gui.add_folder("Run", order=0):
        step_label = f"Step +{STEP_TIME:g}"
        run = gui.add_button_group(
            "run",
            ("Play", "Pause", step_label, "Reset"),
            hint=f"{step_label} advances a paused run by {STEP_TIME:g} time units "
            f"({max(1, round(STEP_TIME / p.dt))} RK4 steps of dt = {p.dt:g})",
        )
        actions: dict[str, rq.Request] = {"Play": rq.Play(), "Pause": rq.Pause(), step_label: rq.Step(),
                                          "Reset": rq.Reset()}  # fmt: skip
        run.on_click(lambda ev: sim.post(actions[ev.target.value]))
        lo, hi = RATE_LOG10
        now = round(math.log10(sim.rate), 1)
        rate = gui.add_slider(
            rate_label(None), min=min(lo, now), max=max(hi, now), step=0.1, initial_value=now
        )

        def set_rate(ev: viser.GuiEvent) -> None:
            if ev.client is not None:  # the user's move (the program never sets it)
                sim.post(rq.Rate(10.0**rate.value))

        rate.on_update(set_rate)
    touched: dict[str, float] = {}
    sliders = {}
    with gui.add_folder("Physics", order=2):
        for span in SLIDERS:
            value = float(p.values[span.key])
            s_lo, s_hi = slider_range(span, value)
            slider = gui.add_slider(span.label, min=s_lo, max=s_hi, step=span.step, initial_value=value)
            slider.on_update(_poster(sim, span.key, slider, touched))
            sliders[span.key] = slider
        law = gui.add_dropdown("friction law", SPECS["friction"].choices, initial_value=p.friction)

        def set_law(ev: viser.GuiEvent) -> None:
            if ev.client is not None:
                sim.post(rq.SetParams({"friction": law.value}))

        law.on_update(set_law)
        b_lo, b_hi = slider_range(BRAKE, BRAKE_START)
        brake = gui.add_number(BRAKE.label, BRAKE_START, min=b_lo, max=b_hi, step=BRAKE.step)
        hint = f"decelerate from the current speed at a-bar (in [{b_lo:g}, 0))"
        gui.add_button("Brake", hint=hint).on_click(lambda _: sim.post(rq.Brake(brake.value)))
    with gui.add_folder("View", order=3):
        exaggeration_sliders(gui, view)
    with gui.add_folder("Record", order=4):
        gui.add_button("Start recording", hint="to recordings/live-DATE-TIME.rrd").on_click(
            lambda _: sim.post(rq.RecordStart())
        )
        gui.add_button("Stop recording").on_click(lambda _: sim.post(rq.RecordStop()))

    v_slider, a_slider = sliders["v"], sliders["decel"]

    def follow(snap: Snapshot, display: Display | None = None) -> None:
        """The v slider shows the running speed while it changes (braking), unless touched; the rate
        slider's label follows the page's units (``display``)."""
        label = rate_label(display)
        if rate.label != label:
            rate.label = label
        now = time.monotonic()
        decel = float(snap.params.decel)  # a Reset after Brake goes on braking: the slider says so
        if (
            now - touched.get("decel", -1e9) >= FOLLOW_AFTER_S
            and abs(a_slider.value - decel) > 0.5 * a_slider.step
        ):
            a_slider.value = min(max(decel, a_slider.min), a_slider.max)  # type: ignore[misc]  # viser: a setter
        v = snap["v"]
        if now - touched.get("v", -1e9) < FOLLOW_AFTER_S:
            return
        if abs(v_slider.value - v) > 0.5 * v_slider.step:
            v_slider.value = min(max(round(v, 2), v_slider.min), v_slider.max)  # type: ignore[misc]  # viser: a setter

    return follow


def _poster(
    sim: LiveSim, key: str, handle: viser.GuiSliderHandle, touched: dict[str, float]
) -> Callable[[viser.GuiEvent], None]:
    def post(ev: viser.GuiEvent) -> None:
        if ev.client is None:  # set by the program (the v slider following the brake): no command
            return
        touched[key] = time.monotonic()
        sim.post(rq.SetParams({key: handle.value}))

    return post


__all__ = ["BRAKE", "SLIDERS", "UiSpan", "live_controls", "rate_label", "slider_range"]
