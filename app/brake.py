"""The brake both views draw: a vented disc of rigid sectors, its hat and studs, pads, caliper.

`build_brake` makes every part once from Table 1's dimensions (stickslip.app.geometry's
ring and pads), the parts the paper leaves out in proportion to them; `sector_poses` moves
the disc's sectors with the deflection W each frame and `diverging_rgb` / `nice_scale`
colour them by W. The meshes and their colours live here; the kinematics they follow (disc
angle, pad poses) are app/geometry.py's. The live page (app/live/scene/view.py) and the Rerun
recording (app/recording/scene.py) both draw this one geometry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh

from stickslip.app.geometry import Scene, build_scene, quat_zx, ring_dimensions
from stickslip.model.description.params import Params

HAT_RGB = (120, 126, 136)
STUD_RGB = (55, 58, 64)
CALIPER_RGB = (150, 156, 168)
BACKING_RGB = (96, 100, 108)


@dataclass(frozen=True)
class Part:
    """A closed triangle mesh in its own frame: float32 vertices, uint32 faces."""

    vertices: np.ndarray
    faces: np.ndarray

    @classmethod
    def of(cls, *meshes: trimesh.Trimesh) -> Part:
        m: trimesh.Trimesh = trimesh.util.concatenate(list(meshes)) if len(meshes) > 1 else meshes[0]  # type: ignore[assignment]
        return cls(np.asarray(m.vertices, dtype=np.float32), np.asarray(m.faces, dtype=np.uint32))


#: Drawing proportions of the parts the paper leaves out (fractions of h, b, q or the ring's width).
N_VANES = 48  # sectors of the vented disc, each one vane
PLATE_SHARE = 0.32  # each friction plate's share of h; the vane channel is the rest
BACKING_SHARE = 0.5  # backing-plate thickness / q
CALIPER_CLEARANCE = 0.012  # m between a backing plate and the caliper's arm (room for exaggerated motion)


@dataclass(frozen=True)
class Brake:
    """The live scene's meshes: a vented disc of `N_VANES` rigid sectors, hat, pads, caliper."""

    scene: Scene
    sector: Part  # one sector (two plates and a vane), centred on material angle 0, disc frame
    sector_theta: np.ndarray  # (N_VANES,) material angle of each sector's centre
    hat: Part  # hat, hub and bore, rigid, disc frame
    studs: Part  # the five wheel studs, disc frame
    lining: tuple[Part, Part]  # per pad: friction material, friction face at z = 0, pad frame
    backing: tuple[Part, Part]  # per pad: the steel backing plate with its abutment ears
    caliper: Part  # the bracket (a C-frame over the outer rim), world frame, fixed
    outer_radius: float
    inner_radius: float
    f_s: float  # the static friction coefficient: the friction arrows' scale


def _swept_box(r0: float, r1: float, t0: float, t1: float, z0: float, z1: float, n: int) -> trimesh.Trimesh:
    """A closed annular wedge r0..r1 × θ t0..t1 × z0..z1 with n arc segments."""
    theta = np.linspace(t0, t1, n + 1)
    corners = np.array([(r0, z0), (r1, z0), (r1, z1), (r0, z1)])
    verts = np.array([(r * math.cos(t), r * math.sin(t), z) for t in theta for r, z in corners])
    faces = []
    for k in range(n):
        for c in range(4):
            a, b = 4 * k + c, 4 * k + (c + 1) % 4
            faces += [(a, b, b + 4), (a, b + 4, a + 4)]
    last = 4 * n
    faces += [(0, 2, 1), (0, 3, 2), (last, last + 1, last + 2), (last, last + 2, last + 3)]
    mesh = trimesh.Trimesh(verts, np.array(faces), process=False)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def _box(lo: tuple[float, float, float], hi: tuple[float, float, float]) -> trimesh.Trimesh:
    lo_, hi_ = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    return trimesh.creation.box(
        extents=hi_ - lo_, transform=trimesh.transformations.translation_matrix((lo_ + hi_) / 2)
    )


def build_brake(params: Params, n_vanes: int = N_VANES, scene: Scene | None = None) -> Brake:
    """The live scene's brake for ``params``: dimensions from Table 1, the rest in proportion
    (``scene``: the ring and pads of ``params`` already built, `geometry.build_scene`)."""
    scene = build_scene(params) if scene is None else scene
    radius, width, h = ring_dimensions(params)
    r_in, r_out = radius - width / 2, radius + width / 2
    dth = 2.0 * math.pi / n_vanes
    plate = PLATE_SHARE * h
    vane = 0.45 * r_in * dth / 2  # half the vane's tangential thickness
    sector = Part.of(
        _swept_box(r_in, r_out, -dth / 2, dth / 2, h / 2 - plate, h / 2, 2),
        _swept_box(r_in, r_out, -dth / 2, dth / 2, -h / 2, -h / 2 + plate, 2),
        _box((r_in, -vane, -h / 2 + plate), (r_out, vane, h / 2 - plate)),
    )
    # hat: a neck inside the ring's inner edge, a wall up to a flange with a bore (profile in r, z)
    wall_r, wall_t = 0.78 * r_in, 0.05 * r_in
    top, flange = h / 2 + 0.17 * r_in, 0.05 * r_in
    bore = 0.3 * r_in
    profile = [
        (bore, top),
        (wall_r - wall_t, top),
        (wall_r - wall_t, h / 2 - plate),
        (r_in + 0.1 * plate, h / 2 - plate),
        (r_in + 0.1 * plate, h / 2),
        (wall_r, h / 2),
        (wall_r, top + flange),
        (bore, top + flange),
        (bore, top),
    ]
    hat = trimesh.creation.revolve(np.array(profile[::-1]), sections=96)
    if hat.volume < 0:
        hat.invert()
    pcd, stud_r, stud_l = 0.55 * r_in, 0.03 * r_in, 0.12 * r_in
    studs = [
        trimesh.creation.cylinder(
            radius=stud_r,
            height=stud_l,
            sections=16,
            transform=trimesh.transformations.translation_matrix(
                (pcd * math.cos(a), pcd * math.sin(a), top + flange + stud_l / 2)
            ),
        )
        for a in 2.0 * math.pi * np.arange(5) / 5 + 0.1
    ]
    b, q = params.b, params.q
    qb = BACKING_SHARE * q
    linings, backings = [], []
    for side in (1.0, -1.0):
        z = np.array([0.0, side * q])
        zb = np.array([side * q, side * (q + qb)])
        linings.append(Part.of(_box((-width / 2, -b / 2, z.min()), (width / 2, b / 2, z.max()))))
        ear = 0.12 * b
        backings.append(
            Part.of(
                _box((-0.54 * width, -0.53 * b, zb.min()), (0.54 * width, 0.53 * b, zb.max())),
                _box((-0.2 * width, -0.53 * b - ear, zb.min()), (0.3 * width, 0.53 * b + ear, zb.max())),
            )
        )
    # the caliper: two arms over the backing plates joined by a bridge outside the rim
    arm_in = h / 2 + q + qb + CALIPER_CLEARANCE
    arm_t, half_w = 0.9 * q + 0.006, 0.3 * b
    bridge_r0, bridge_r1 = r_out + 0.015, r_out + 0.015 + 1.2 * q + 0.008
    caliper = Part.of(
        _box((radius - 0.3 * width, -half_w, arm_in), (bridge_r1, half_w, arm_in + arm_t)),
        _box((radius - 0.3 * width, -half_w, -arm_in - arm_t), (bridge_r1, half_w, -arm_in)),
        _box((bridge_r0, -half_w, -arm_in), (bridge_r1, half_w, arm_in)),
    )
    return Brake(
        scene=scene,
        sector=sector,
        sector_theta=dth * np.arange(n_vanes),
        hat=Part.of(hat),
        studs=Part.of(*studs),
        lining=(linings[0], linings[1]),
        backing=(backings[0], backings[1]),
        caliper=caliper,
        outer_radius=r_out,
        inner_radius=r_in,
        f_s=float(params.f_s),
    )


def sector_poses(brake: Brake, w_sector: np.ndarray, exaggeration: float) -> tuple[np.ndarray, np.ndarray]:
    """(positions (..., n, 3), wxyz (..., n, 4)) of the disc's n sectors in the disc frame.

    Each sector turns to its material angle, rises by W there (× h × exaggeration)
    and tilts with the slope of the drawn W along the ring (central differences).
    ``w_sector`` is (n,) for one frame or (n_frames, n).
    """
    w = np.asarray(w_sector, dtype=np.float64) * brake.scene.h * exaggeration
    dth = 2.0 * math.pi / w.shape[-1]
    slope = (np.roll(w, -1, axis=-1) - np.roll(w, 1, axis=-1)) / (2.0 * dth * brake.scene.disc.radius)
    pos = np.zeros((*w.shape, 3))
    pos[..., 2] = w
    return pos, quat_zx(brake.sector_theta, np.arctan(slope))


#: Paul Tol's BuRd diverging scheme (blue = W < 0, neutral grey-white = 0, red = W > 0).
DIVERGING = (
    (33, 102, 172),
    (67, 147, 195),
    (146, 197, 222),
    (209, 229, 240),
    (247, 247, 247),
    (253, 219, 199),
    (244, 165, 130),
    (214, 96, 77),
    (178, 24, 43),
)
#: The colour scale of W never drops below this (W/h): at v = 2 (steady, |W| ~ 1e-5) the disc stays pale.
W_SCALE_FLOOR = 5e-5
#: The colour scale is this share of the peak |W|: W is coloured most of the time, saturating at its
#: peaks. At v = 1 the mode's M is not a sine (its median |M| is a third of its peak), so at 0.6 the
#: disc showed strong blue and red (|W| above ~0.7 of the scale) in only ~40 % of the live page's frames;
#: at 0.3, in ~75 % (saturated a third of the time; the scale rounds up to a `nice_scale`).
SCALE_SHARE = 0.3


def diverging_rgb(w: np.ndarray, scale: float | np.ndarray) -> np.ndarray:
    """uint8 RGB of W on the symmetric `DIVERGING` map: −scale blue, 0 neutral, +scale red.

    Piecewise linear between the scheme's nine colours; W beyond ±scale saturates.
    """
    u = np.clip(np.asarray(w, dtype=np.float64) / scale, -1.0, 1.0)
    pal = np.asarray(DIVERGING, dtype=np.float64)
    pos = (u + 1.0) * 0.5 * (len(pal) - 1)
    i = np.minimum(np.floor(pos).astype(int), len(pal) - 2)
    f = (pos - i)[..., None]
    return np.rint(pal[i] * (1.0 - f) + pal[i + 1] * f).astype(np.uint8)


def diverging_class(w: np.ndarray, scale: float | np.ndarray) -> np.ndarray:
    """The index into `DIVERGING` of the colour nearest W's on that map (−scale 0, 0 the middle)."""
    u = np.clip(np.asarray(w, dtype=np.float64) / scale, -1.0, 1.0)
    return np.rint((u + 1.0) * 0.5 * (len(DIVERGING) - 1)).astype(np.int64)


def nice_scale(peak: float, floor: float = W_SCALE_FLOOR) -> float:
    """The smallest (1, 1.5, 2, 3, 5, 7) × 10^k at or above max(peak, floor): a steady scale."""
    v = max(float(peak), floor)
    k = math.floor(math.log10(v))
    for m in (1.0, 1.5, 2.0, 3.0, 5.0, 7.0, 10.0):
        if m * 10.0**k >= v * (1 - 1e-12):
            return m * 10.0**k
    return 10.0 ** (k + 1)


__all__ = [
    "BACKING_RGB",
    "BACKING_SHARE",
    "CALIPER_RGB",
    "DIVERGING",
    "HAT_RGB",
    "N_VANES",
    "SCALE_SHARE",
    "STUD_RGB",
    "W_SCALE_FLOOR",
    "Brake",
    "Part",
    "build_brake",
    "diverging_class",
    "diverging_rgb",
    "nice_scale",
    "sector_poses",
]
