"""What a recording holds and how it is laid out: the entity tree and the blueprint.

`ENTITIES` is the single list of the scalar entities (entity path, trace channel, meaning), as
documented in docs/recordings.md; `SPECTRA`, `PHASE`, `DISC_FIELD` and the `SCENE_*` meshes are the
other entities; `blueprint` is the layout a person sees on opening the file (the 3-D scene, a
spectrum, the phase portrait and the time series). The logger (`stickslip.app.recording.recorder`) writes
these entities, the reader (`stickslip.app.recording.rrd`) and `stickslip replay` read them back.
"""

from __future__ import annotations

import rerun.blueprint as rrb

from stickslip.app import geometry as geo
from stickslip.app.recording.rrd import TIMELINE

APP_ID = "stickslip"
PADS = (("upper", "u"), ("lower", "l"))


def _entities() -> tuple[tuple[str, str, str], ...]:
    per_pad = (
        ("pads/{}/x", "x_{}", "horizontal displacement x = X/L"),
        ("pads/{}/y", "y_{}", "vertical displacement y = Y/h"),
        ("pads/{}/phi", "phi_{}", "rotation angle phi (rad)"),
        ("pads/{}/xd", "xd_{}", "dx/dt"),
        ("pads/{}/yd", "yd_{}", "dy/dt"),
        ("pads/{}/phid", "phid_{}", "dphi/dt"),
        ("pads/{}/stick", "stick_{}", "1 while the contact sticks, 0 while it slips"),
        ("contact/{}/pressure", "P_{}", "contact pressure P-bar = K_en alpha"),
        ("contact/{}/friction", "F_{}", "friction force F-bar = mu |P-bar|"),
        ("friction/{}/mu", "mu_{}", "Stribeck coefficient mu(v_r), Eq. (6)"),
        ("friction/{}/vr", "vr_{}", "relative velocity v_r = v - dx/dt"),
        ("friction/{}/sign", "s_{}", "sign variable S of the friction law"),
    )
    disc = (
        ("disc/M", "M", "modal amplitude M (reduced) or projection of W on Eq. (8) (fd)"),
        ("disc/Md", "Md", "dM/dt"),
        ("disc/w", "w", "disc deflection W under the pads"),
        ("disc/v", "v", "disc speed v(t)"),
        ("disc/sigma", "sigma", "contact position sigma = int v dt"),
    )
    pads = [(e.format(pad), c.format(s), m) for pad, s in PADS for e, c, m in per_pad]
    return (*pads, *disc)


#: (entity path, trace channel, meaning) for every scalar that is logged.
ENTITIES = _entities()
SPECTRA = tuple((f"spectra/{pad}/{q}", f"{q}_{s}") for pad, s in PADS for q in ("x", "y"))
PHASE = "phase/upper"
DISC_FIELD = "disc/W"  # FD model only: W(x) at the nodes, one strip of (x, W) per frame
SCENE_DISC, SCENE_PADS = "scene/disc", tuple(f"scene/pads/{pad}" for pad, _ in PADS)


def blueprint(scene: geo.Scene) -> rrb.Blueprint:
    """The layout a person sees on opening the file."""
    eye, target = geo.camera(scene)
    trail = rrb.VisibleTimeRange(
        TIMELINE,
        start=rrb.TimeRangeBoundary.cursor_relative(seconds=-1.0),
        end=rrb.TimeRangeBoundary.cursor_relative(),
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(
                    origin="/scene",
                    name="disc and pads (deflections exaggerated)",
                    eye_controls=rrb.EyeControls3D(position=eye, look_target=target, eye_up=(0, 0, 1)),
                ),
                rrb.Horizontal(
                    rrb.BarChartView(origin="/spectra/upper/x", name="spectrum of x1 (Hz)"),
                    rrb.Spatial2DView(
                        origin="/phase", name="phase portrait: x1 vs (dx1/dt) / omega_x", time_ranges=trail
                    ),
                ),
                row_shares=[3, 2],
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(name="pad x", contents=_both("/pads/{}/x")),
                rrb.TimeSeriesView(
                    name="relative velocity v_r and disc speed v",
                    contents=[*_both("/friction/{}/vr"), "/disc/v"],
                ),
                rrb.TimeSeriesView(name="friction force and contact pressure", contents=["/contact/**"]),
                rrb.TimeSeriesView(name="stick (1) / slip (0)", contents=_both("/pads/{}/stick")),
                rrb.TimeSeriesView(name="disc mode M", contents=["/disc/M"]),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def _both(pattern: str) -> list[str]:
    return [pattern.format(pad) for pad, _ in PADS]
