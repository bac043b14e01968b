"""What a recording holds and how it is laid out: the entity tree and the blueprint.

`ENTITIES` is the single list of the scalar entities (entity path, trace channel, meaning), as
documented in docs/recordings.md; `PHYSICAL` their copies in physical units, `SPECTRA`, `PHASE`,
`DISC_FIELD` and the `SCENE_*` brake the other entities; `series_styles` the series' names, colours
and aggregation; `blueprint` the layout a person sees on opening the file (two tabs, the paper's
units and physical ones: the brake in 3-D, a spectrum, the phase portrait and the time series).
The logger (`stickslip.app.recording.recorder`) writes these entities, the reader
(`stickslip.app.recording.rrd`) and `stickslip replay` read them back.
"""

from __future__ import annotations

import rerun as rr
import rerun.blueprint as rrb

from stickslip.app import geometry as geo
from stickslip.app.recording.rrd import CLOCK, TIMELINE
from stickslip.model.description.units import Units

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
    clock = ((CLOCK, "t", "dimensionless time t = sqrt(eta0) t_phys (Eq. 3); the timeline is t_phys"),)
    pads = [(e.format(pad), c.format(s), m) for pad, s in PADS for e, c, m in per_pad]
    return (*clock, *pads, *disc)


#: (entity path, trace channel, meaning) for every scalar that is logged.
ENTITIES = _entities()
SPECTRA = tuple((f"spectra/{pad}/{q}", f"{q}_{s}") for pad, s in PADS for q in ("x", "y"))
PHASE = "phase/upper"
DISC_FIELD = "disc/W"  # FD model only: W(x) at the nodes, one strip of (x, W) per frame
#: The brake's 3-D scene (app/recording/scene.py): the disc frame (turning), its sectors, hat and
#: studs under it, the fixed caliper, and each pad's frame with its lining and backing plate.
SCENE_DISC, SCENE_PADS = "scene/disc", tuple(f"scene/pads/{pad}" for pad, _ in PADS)
SCENE_CALIPER = "scene/caliper"
#: Physical copies of the quantities the physical tab plots: (entity, trace channel, unit).
PHYSICAL_X = tuple((f"physical/pads/{pad}/x", f"x_{s}", "mm") for pad, s in PADS)
PHYSICAL_VR = tuple((f"physical/friction/{pad}/vr", f"vr_{s}", "m/s") for pad, s in PADS)
PHYSICAL_V = ("physical/disc/v", "v", "m/s")
PHYSICAL_W = ("physical/disc/w", "w", "µm")
#: The contact forces in kN (Eq. 3: P = P̄ h, F = F̄ h; `Units.force_kn`).
PHYSICAL_P = tuple((f"physical/contact/{pad}/pressure", f"P_{s}", "kN") for pad, s in PADS)
PHYSICAL_F = tuple((f"physical/contact/{pad}/friction", f"F_{s}", "kN") for pad, s in PADS)
#: The one line on what the SI values mean (`units.scale_note`), shown on the physical tab.
UNITS_NOTE = "physical/units_note"
PHYSICAL_SPECTRUM = "physical/spectra/upper/x"  # X1's amplitude (mm) against frequency (kHz)
PHYSICAL = (*PHYSICAL_X, *PHYSICAL_VR, PHYSICAL_V, PHYSICAL_W, *PHYSICAL_P, *PHYSICAL_F)
#: The pads' series colours, as the live page's charts (app/live/panels/plots.py): upper blue, lower orange.
PAD_RGB = ((31, 119, 180), (232, 113, 10))
DISC_SERIES_RGB = (90, 90, 90)
#: The force panels open on ±this many times |P| at the preload (the lines off the plot's edges).
FORCE_SPAN = 1.3


def w_class_path(k: int) -> str:
    """The entity of the disc's sectors in W's colour class k (0: most negative, `brake.DIVERGING`)."""
    return f"{SCENE_DISC}/w/{k}"


def series_styles() -> dict[str, object]:
    """The static style of every time series: name and colour; the stick states keep their max."""
    out: dict[str, object] = {}
    for path, _, _ in ENTITIES:
        pad = next((i for i, (name, _) in enumerate(PADS) if f"/{name}/" in f"/{path}/"), None)
        colour = PAD_RGB[pad] if pad is not None else DISC_SERIES_RGB
        policy = rr.components.AggregationPolicy.Max if path.endswith("/stick") else None
        name = "t (dimensionless time)" if path == CLOCK else path.split("/", 1)[1]
        out[path] = rr.SeriesLines(names=name, colors=[colour], aggregation_policy=policy)
    for i, (path, _, unit) in enumerate((*PHYSICAL_X, *PHYSICAL_VR, *PHYSICAL_P, *PHYSICAL_F)):
        name = path.removeprefix("physical/")
        out[path] = rr.SeriesLines(names=f"{name} ({unit})", colors=[PAD_RGB[i % 2]])
    for path, _, unit in (PHYSICAL_V, PHYSICAL_W):
        out[path] = rr.SeriesLines(
            names=f"{path.removeprefix('physical/')} ({unit})", colors=[DISC_SERIES_RGB]
        )
    return out


def _series(
    name: str, contents: list[str], y: tuple[float, float] | None = None, lock: bool = True
) -> rrb.TimeSeriesView:
    """A time series panel whose legend is off the data (the name says which colour is which)."""
    return rrb.TimeSeriesView(
        name=name,
        contents=contents,
        plot_legend=rrb.PlotLegend(visible=False),
        axis_y=None if y is None else rrb.ScalarAxis(range=y, zoom_lock=lock),
    )


def blueprint(scene: geo.Scene, units: Units) -> rrb.Blueprint:
    """The layout a person sees on opening the file: two tabs, the paper's units and physical ones.

    Both have the brake in 3-D (opening on the contact) and the time on the timeline ``time``
    in physical seconds; the first plots the paper's dimensionless quantities (its names say that
    their time axis is physical, and how to read the paper's t off it), the second mm, m/s, µm, kN
    and kHz. Playback runs at one time unit per wall second, the live page's default rate.
    """
    second_per_unit = units.second_per_unit
    p_kn = units.force_kn(scene.p_ref)  # |P| at the preload
    eye, target = geo.contact_camera(scene)
    # the one timeline is physical: the paper's tab says how to read its t off the axis
    t_from = f"time / {1e3 * second_per_unit:.4g} ms"
    against = f"time axis in ms: t = {t_from}"
    trail = rrb.VisibleTimeRange(
        TIMELINE,
        start=rrb.TimeRangeBoundary.cursor_relative(seconds=-second_per_unit),
        end=rrb.TimeRangeBoundary.cursor_relative(),
    )
    key = "upper pad blue, lower orange"

    def view3d() -> rrb.Spatial3DView:
        return rrb.Spatial3DView(
            origin="/scene",
            name="brake at the contact (W colour: blue down, red up; pads orange stick, green slip)",
            eye_controls=rrb.EyeControls3D(position=eye, look_target=target, eye_up=(0, 0, 1)),
        )

    paper = rrb.Horizontal(
        rrb.Vertical(
            view3d(),
            rrb.Horizontal(
                rrb.BarChartView(
                    origin="/spectra/upper/x",
                    name="spectrum of x1: amplitude vs cycles per time unit",
                    plot_legend=rrb.PlotLegend(visible=False),
                ),
                rrb.Spatial2DView(
                    origin="/phase", name="phase portrait: x1 vs (dx1/dt) / omega_x", time_ranges=trail
                ),
            ),
            row_shares=[3, 2],
        ),
        rrb.Vertical(
            _series(f"pad x = X/L against time in ms (t = {t_from}; {key})", _both("/pads/{}/x")),
            _series(
                f"relative velocity v_r ({key}) and disc speed v (grey), dimensionless",
                [*_both("/friction/{}/vr"), "/disc/v"],
            ),
            _series(
                f"contact pressure P-bar = K_en alpha (P/h, N/m; {key})",
                _both("/contact/{}/pressure"),
                (-FORCE_SPAN * scene.p_ref, FORCE_SPAN * scene.p_ref),  # both pads' ±P at the preload
                lock=False,
            ),
            _series(
                f"friction force F-bar = mu |P-bar| (F/h, N/m; {key})",
                _both("/contact/{}/friction"),
                (0.0, FORCE_SPAN * scene.p_ref),
                lock=False,
            ),
            _series(f"stick (1) / slip (0) ({key})", _both("/pads/{}/stick"), (-0.1, 1.1)),
            _series("disc mode M (dimensionless)", ["/disc/M"]),
        ),
        column_shares=[3, 2],
        name=f"paper's units (dimensionless; {against})",
    )
    physical = rrb.Horizontal(
        rrb.Vertical(
            view3d(),
            rrb.BarChartView(
                origin=f"/{PHYSICAL_SPECTRUM}",
                name="spectrum of X1: amplitude (mm) vs frequency (kHz)",
                plot_legend=rrb.PlotLegend(visible=False),
            ),
            rrb.TextDocumentView(origin=f"/{UNITS_NOTE}", name="what the SI values mean"),
            row_shares=[12, 8, 3],
        ),
        rrb.Vertical(
            _series(f"pad displacement X (mm; {key})", [f"/{p}" for p, _, _ in PHYSICAL_X]),
            _series(
                f"relative velocity v_r (m/s; {key}) and disc surface speed (grey)",
                [*(f"/{p}" for p, _, _ in PHYSICAL_VR), f"/{PHYSICAL_V[0]}"],
            ),
            _series("disc deflection W under the pads (µm)", [f"/{PHYSICAL_W[0]}"]),
            _series(
                f"contact pressure P = P-bar h (kN; {key})",
                [f"/{p}" for p, _, _ in PHYSICAL_P],
                (-FORCE_SPAN * p_kn, FORCE_SPAN * p_kn),
                lock=False,
            ),
            _series(
                f"friction force F = mu |P| (kN; {key})",
                [f"/{p}" for p, _, _ in PHYSICAL_F],
                (0.0, FORCE_SPAN * p_kn),
                lock=False,
            ),
            _series(f"friction coefficient mu ({key})", _both("/friction/{}/mu")),
            _series(f"stick (1) / slip (0) ({key})", _both("/pads/{}/stick"), (-0.1, 1.1)),
        ),
        column_shares=[3, 2],
        name="physical units (mm, m/s, kN, kHz; time in ms)",
    )
    return rrb.Blueprint(
        rrb.Tabs(paper, physical, active_tab=0),
        rrb.TimePanel(timeline=TIMELINE, playback_speed=second_per_unit),
        collapse_panels=True,
    )


def _both(pattern: str) -> list[str]:
    return [pattern.format(pad) for pad, _ in PADS]
