"""Geometry: the one place where the brake's meshes are built and moved.

The annular beam of length L is drawn as a ring of mean radius R = L / 2π, radial
width A / h and thickness h (Table 1), gripped at world angle 0 by two pads of
length b (along the ring), the ring's width, and thickness q. Built once with
trimesh (topology fixed); each frame only poses, vertex positions and colours change:

* the disc: material-frame geometry lifted by the deflection W(θ) (× h ×
  disc exaggeration), turned by −2πσ/L about z (the disc turns under the pads, so
  its surface at the contact moves towards −y);
* the pads: moved along the tangent by x (× L, true scale: the stick-slip amplitude
  is centimetres; x > 0 is the disc's direction of motion), riding on the drawn disc
  face, plus their own normal motion relative to the disc (y − y_static − W, the
  change of the contact's compression, × h × pad exaggeration) and tilt φ.

Two sets of meshes: `Scene` (a plain ring and box pads) is what the Rerun recorder
draws; `Brake` (a vented disc of rigid sectors with its hat and wheel studs, pads
with backing plates, a caliper bracket) is the live viser scene. Both share the
kinematics below. Colours: `diverging_rgb` for W, Okabe-Ito hues for stick/slip.

World axes: z up (out of the disc's plane), pads at +x, the disc turns about z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh
from stickslip.model.description.params import Params

#: Default exaggerations (drawing only). W at v = 1 peaks at ~4 µm (M ≈ 2.3e-4 h): ×3000 lifts the
#: disc by ~1 cm. The pads' own normal motion relative to the disc face (y − y_static − W) is
#: ±4e-4 h (±6 µm, nearly in phase with x) and their tilt φ 0.6-1.7e-4 rad: ×200 draws ±1.3 mm
#: and 0.7-1.9°, visible without showing a contact that opens or a pad sunk into the disc.
DISC_EXAGGERATION = 3000.0
PAD_EXAGGERATION = 200.0
EXAGGERATION = DISC_EXAGGERATION  # the single factor of the recorder (and of older callers)
#: The disc's surface at the contact moves along −y (it turns clockwise seen from +z).
SURFACE_Y = -1.0

DISC_RGB = (150, 160, 175)  # the recorder's plain ring
HAT_RGB = (120, 126, 136)
STUD_RGB = (55, 58, 64)
CALIPER_RGB = (150, 156, 168)
BACKING_RGB = (96, 100, 108)
STICK_RGB = (230, 159, 0)  # a stuck pad: Okabe-Ito orange
SLIP_RGB = (0, 158, 115)  # a slipping pad: Okabe-Ito bluish green
FRICTION_RGB = (170, 40, 150)  # friction-force arrows: magenta, apart from the disc's and pads' hues
NORMAL_RGB = (25, 25, 30)  # normal-force arrows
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


@dataclass(frozen=True)
class DiscMesh:
    """The ring's fixed topology and its undeformed material-frame vertices."""

    vertices: np.ndarray  # (n, 3) float32, material frame
    faces: np.ndarray  # (m, 3) int32
    theta: np.ndarray  # (n_theta,) material angles of the grid columns
    column: np.ndarray  # (n,) column index (angle) of each vertex
    radius: float
    width: float
    thickness: float


@dataclass(frozen=True)
class PadMesh:
    """A pad box: its fixed topology and undeformed vertices centred at the origin."""

    vertices: np.ndarray  # (8, 3) float32
    faces: np.ndarray  # (12, 3) int32
    length: float
    width: float
    thickness: float


@dataclass(frozen=True)
class Scene:
    """Everything needed to draw a frame."""

    disc: DiscMesh
    pad: PadMesh
    length: float  # L
    h: float
    y_static: tuple[float, float]  # the pads' static y under the preload (upper, lower)
    p_ref: float = 1.0  # |P| at the preload: the normal force the arrows are scaled to


def ring_dimensions(params: Params) -> tuple[float, float, float]:
    """(mean radius, radial width, thickness) of the drawn ring."""
    return params.l / (2.0 * math.pi), params.area / params.h, params.h


def build_disc(params: Params, n_theta: int = 128, n_r: int = 3) -> DiscMesh:
    """A closed (watertight) annulus on an r × θ grid, top and bottom faces and both walls."""
    radius, width, thick = ring_dimensions(params)
    r = np.linspace(radius - width / 2, radius + width / 2, n_r)
    theta = np.linspace(0.0, 2.0 * math.pi, n_theta, endpoint=False)
    # vertex (layer, i_r, j_theta): layer 0 top (z = +h/2), 1 bottom
    lay, ir, jt = np.meshgrid(np.arange(2), np.arange(n_r), np.arange(n_theta), indexing="ij")
    lay, ir, jt = lay.ravel(), ir.ravel(), jt.ravel()
    verts = np.column_stack(
        [
            r[ir] * np.cos(theta[jt]),
            r[ir] * np.sin(theta[jt]),
            np.where(lay == 0, thick / 2, -thick / 2),
        ]
    )

    def vid(layer: np.ndarray | int, i: np.ndarray | int, j: np.ndarray | int) -> np.ndarray:
        return (np.asarray(layer) * n_r + np.asarray(i)) * n_theta + np.asarray(j) % n_theta

    faces = []
    i, j = np.meshgrid(np.arange(n_r - 1), np.arange(n_theta), indexing="ij")
    i, j = i.ravel(), j.ravel()
    for layer, flip in ((0, False), (1, True)):  # top faces up, bottom faces down
        a, b, c, d = vid(layer, i, j), vid(layer, i + 1, j), vid(layer, i + 1, j + 1), vid(layer, i, j + 1)
        tri = [np.column_stack([a, b, c]), np.column_stack([a, c, d])]
        faces += [t[:, ::-1] if flip else t for t in tri]
    j = np.arange(n_theta)
    for i_wall, flip in ((n_r - 1, False), (0, True)):  # outer wall faces out, inner faces in
        a, b, c, d = vid(0, i_wall, j), vid(1, i_wall, j), vid(1, i_wall, j + 1), vid(0, i_wall, j + 1)
        tri = [np.column_stack([a, b, c]), np.column_stack([a, c, d])]
        faces += [t[:, ::-1] if flip else t for t in tri]
    mesh = trimesh.Trimesh(verts, np.concatenate(faces), process=False)
    if mesh.volume < 0:  # make the normals point outwards
        mesh.invert()
    return DiscMesh(
        vertices=np.asarray(mesh.vertices, dtype=np.float32),
        faces=np.asarray(mesh.faces, dtype=np.int32),
        theta=theta,
        column=jt.astype(np.int32),
        radius=radius,
        width=width,
        thickness=thick,
    )


def build_pad(params: Params) -> PadMesh:
    """A box b (tangential, y) × ring width (radial, x) × q (vertical, z), centred at 0."""
    _, width, _ = ring_dimensions(params)
    box = trimesh.creation.box(extents=(width, params.b, params.q))
    return PadMesh(
        vertices=np.asarray(box.vertices, dtype=np.float32),
        faces=np.asarray(box.faces, dtype=np.int32),
        length=params.b,
        width=width,
        thickness=params.q,
    )


def build_scene(params: Params) -> Scene:
    """The recorder's ring and box pads, and the static state: y_s = K_y δ / (K_y + K_en), P = K_en y_s."""
    y_static = params.k_y * params.delta / (params.k_y + params.k_en)
    p_ref = params.k_en * y_static
    return Scene(
        build_disc(params),
        build_pad(params),
        params.l,
        params.h,
        (-y_static, y_static),
        p_ref if p_ref > 0 else 1.0,
    )


def mode_deflection(theta: np.ndarray, m: np.ndarray | float) -> np.ndarray:
    """W on the ring for the reduced model: Eq. (8), M sin(θ + π/4) with θ = 2πx/L.

    A scalar M gives (n_theta,); an array of n frames gives (n, n_theta).
    """
    return np.multiply.outer(m, np.sin(theta + 0.25 * math.pi))


def field_deflection(
    theta: np.ndarray, x_nodes: np.ndarray, w_nodes: np.ndarray, length: float
) -> np.ndarray:
    """W on the ring from nodal fields W(x_j) (FD model), periodic linear interpolation.

    ``w_nodes`` is (p,) for one frame or (n_frames, p).
    """
    x = theta * length / (2.0 * math.pi)
    w = np.atleast_2d(w_nodes)
    out = np.stack([np.interp(x, x_nodes, row, period=length) for row in w])
    return out[0] if np.ndim(w_nodes) == 1 else out


def disc_vertices(
    scene: Scene, w_theta: np.ndarray, angle: np.ndarray | float, exaggeration: float
) -> np.ndarray:
    """World disc vertices: lifted by W(θ) (one value per grid column), turned by ``angle``.

    ``w_theta`` may be (n_theta,) for one frame or (n_frames, n_theta); ``angle``
    then a scalar or (n_frames,). Returns float32 (n_verts, 3) or (n_frames, n_verts, 3).
    """
    w = np.atleast_2d(np.asarray(w_theta, dtype=np.float64))
    ang = np.atleast_1d(np.asarray(angle, dtype=np.float64))[:, None]
    base = scene.disc.vertices.astype(np.float64)
    c, s = np.cos(ang), np.sin(ang)
    out = np.empty((w.shape[0], len(base), 3), dtype=np.float32)
    out[:, :, 0] = c * base[:, 0] - s * base[:, 1]
    out[:, :, 1] = s * base[:, 0] + c * base[:, 1]
    out[:, :, 2] = base[:, 2] + w[:, scene.disc.column] * (scene.h * exaggeration)
    return out[0] if np.ndim(w_theta) == 1 else out


def disc_angle(sigma: np.ndarray | float, length: float) -> np.ndarray | float:
    """Rotation of the disc about z: the material point x = σ sits under the pads (angle 0)."""
    return -2.0 * math.pi * np.asarray(sigma) / length


#: φ is drawn at this share of the pad exaggeration (a pad tilted by 2° dips 1.7 mm into the disc at its end).
TILT_SHARE = 1.0


def pad_pose(
    scene: Scene,
    pad: int,
    x: np.ndarray | float,
    y: np.ndarray | float,
    phi: np.ndarray | float,
    w_under: np.ndarray | float,
    disc_exaggeration: float,
    pad_exaggeration: float | None = None,
    *,
    w_drawn: np.ndarray | float | None = None,
    slope_drawn: np.ndarray | float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """(pivot (n, 3), tilt (n,)) of pad 0 (upper) or 1 (lower): the centre of its friction face.

    The face rests on the drawn disc face at the static y: lifted by W under it
    (× disc exaggeration); ``w_drawn`` and ``slope_drawn`` (dW/ds, s along the tangent)
    give the drawn disc's W where the pad is drawn (x moves it off the model's contact
    point σ, so an exaggerated disc is higher or lower there), default ``w_under`` and
    flat. It moves off the face by the change of the contact's compression
    y − y_static − W (× pad exaggeration), along the tangent by x·L (true scale, in the
    disc's direction of motion, `SURFACE_Y`), and tilts with the drawn face and by φ
    about the radial axis through the pivot (at `TILT_SHARE` of the pad exaggeration).
    """
    if pad_exaggeration is None:  # one factor given: keep the defaults' ratio
        pad_exaggeration = disc_exaggeration * PAD_EXAGGERATION / DISC_EXAGGERATION
    pad_ex = pad_exaggeration
    x, y, phi, w_under = (np.atleast_1d(np.asarray(a, dtype=np.float64)) for a in (x, y, phi, w_under))
    w_face = w_under if w_drawn is None else np.atleast_1d(np.asarray(w_drawn, dtype=np.float64))
    side = 1.0 - 2.0 * pad
    pivot = np.empty((len(x), 3))
    pivot[:, 0] = scene.disc.radius
    pivot[:, 1] = SURFACE_Y * x * scene.length
    own = y - scene.y_static[pad] - w_under
    pivot[:, 2] = side * scene.disc.thickness / 2 + scene.h * (w_face * disc_exaggeration + own * pad_ex)
    face_tilt = np.arctan(np.asarray(slope_drawn, dtype=np.float64) * scene.h * disc_exaggeration)
    return pivot, phi * pad_ex * TILT_SHARE * side + face_tilt


def pad_vertices(
    scene: Scene,
    pad: int,
    x: np.ndarray | float,
    y: np.ndarray | float,
    phi: np.ndarray | float,
    w_under: np.ndarray | float,
    exaggeration: float,
    pad_exaggeration: float | None = None,
) -> np.ndarray:
    """World vertices of the recorder's box pad 0 (upper) or 1 (lower) for its state x, y, φ.

    Posed by `pad_pose` (``exaggeration`` is the disc's; the pad's defaults to it × the defaults' ratio).
    Scalars give one frame (8, 3), arrays of n frames give (n, 8, 3); float32.
    """
    single = np.ndim(x) == 0
    pivot, tilt = pad_pose(scene, pad, x, y, phi, w_under, exaggeration, pad_exaggeration)
    side = 1.0 - 2.0 * pad
    base = scene.pad.vertices.astype(np.float64)
    local = base + np.array([0.0, 0.0, side * scene.pad.thickness / 2])  # friction face at z = 0
    out = pivot[:, None, :] + _rotate_x(local[None, :, :], tilt[:, None])
    out = out.astype(np.float32)
    return out[0] if single else out


def _rotate_x(v: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotate points (..., 3) about the x axis by ``angle`` (broadcast against v[..., 0])."""
    c, s = np.cos(angle), np.sin(angle)
    x, y, z = np.broadcast_arrays(v[..., 0], c * v[..., 1] - s * v[..., 2], s * v[..., 1] + c * v[..., 2])
    return np.stack([x, y, z], axis=-1)


def quat_zx(theta: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """wxyz quaternions (n, 4) of a turn θ about z followed by a tilt β about the turned x axis."""
    c1, s1 = np.cos(np.asarray(theta) / 2), np.sin(np.asarray(theta) / 2)
    c2, s2 = np.cos(np.asarray(beta) / 2), np.sin(np.asarray(beta) / 2)
    return np.stack(np.broadcast_arrays(c1 * c2, c1 * s2, s1 * s2, s1 * c2), axis=-1)


# --- the live scene's brake -------------------------------------------------------------------
@dataclass(frozen=True)
class Part:
    """A closed triangle mesh in its own frame: float32 vertices, uint32 faces."""

    vertices: np.ndarray
    faces: np.ndarray

    @classmethod
    def of(cls, *meshes: trimesh.Trimesh) -> Part:
        m = trimesh.util.concatenate(list(meshes)) if len(meshes) > 1 else meshes[0]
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


def build_brake(params: Params, n_vanes: int = N_VANES) -> Brake:
    """The live scene's brake for ``params``: dimensions from Table 1, the rest in proportion."""
    scene = build_scene(params)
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
    """(positions (n, 3), wxyz (n, 4)) of the disc's sectors in the disc frame.

    Each sector turns to its material angle, rises by W there (× h × exaggeration)
    and tilts with the slope of the drawn W along the ring (central differences).
    """
    w = np.asarray(w_sector, dtype=np.float64) * brake.scene.h * exaggeration
    dth = 2.0 * math.pi / len(w)
    slope = (np.roll(w, -1) - np.roll(w, 1)) / (2.0 * dth * brake.scene.disc.radius)
    pos = np.zeros((len(w), 3))
    pos[:, 2] = w
    return pos, quat_zx(brake.sector_theta, np.arctan(slope))


# --- what the live scene overlays: forces, trails, colours ---------------------------------------
#: |P| at the preload is drawn NORMAL_LENGTH (m) long, the friction force at the static limit
#: f_s |P(preload)| FRICTION_LENGTH: a friction arrow is μ / f_s of it.
NORMAL_LENGTH = 0.06
FRICTION_LENGTH = 0.08
#: The pads' trail: the last TRAIL_TIME of x drawn as a strip chart outward from the rim,
#: age along the radius (TRAIL_LENGTH m for TRAIL_TIME), x along the tangent (true scale).
TRAIL_TIME = 0.7
TRAIL_LENGTH = 0.075
TRAIL_GAP = 0.04


def force_arrows(
    brake: Brake,
    pivots: np.ndarray,
    tilts: np.ndarray,
    p_bar: np.ndarray,
    f_bar: np.ndarray,
    sign: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Arrow (start, end) points (4, 2, 3) and colours: per pad, normal then friction force on the pad.

    The normal force |P| pushes the pad off the disc face: drawn from the back of the
    backing plate outwards. The friction force F·s drags the pad along the disc's
    motion (s > 0) or against it: drawn from the pad's end on that side, along the
    tangent at the lining's mid-height. Scales: `NORMAL_LENGTH` per P(preload),
    `FRICTION_LENGTH` per f_s P(preload).
    """
    scale = NORMAL_LENGTH / brake.scene.p_ref
    f_scale = FRICTION_LENGTH / (brake.f_s * brake.scene.p_ref) if brake.f_s > 0 else 0.0
    b, q = brake.scene.pad.length, brake.scene.pad.thickness
    pts = np.empty((4, 2, 3))
    for pad in range(2):
        side = 1.0 - 2.0 * pad
        tangential = SURFACE_Y * f_bar[pad] * sign[pad]
        back = np.array([0.0, 0.0, side * q * (1.0 + BACKING_SHARE)])
        end = np.array([0.0, math.copysign(b / 2, tangential), side * q / 2])
        start_n, start_f = (pivots[pad] + _rotate_x(v, tilts[pad]) for v in (back, end))
        pts[2 * pad] = (start_n, start_n + np.array([0.0, 0.0, side * abs(p_bar[pad]) * scale]))
        pts[2 * pad + 1] = (start_f, start_f + np.array([0.0, tangential * f_scale, 0.0]))
    colours = np.array([NORMAL_RGB, FRICTION_RGB] * 2, dtype=np.uint8)
    return pts, colours


def trail_segments(
    brake: Brake, t: np.ndarray, x: np.ndarray, stick: np.ndarray, t_now: float
) -> tuple[np.ndarray, np.ndarray]:
    """Line segments (2, n − 1, 2, 3) and colours (2, n − 1, 2, 3) of both pads' recent x.

    ``t`` (n,), ``x`` and ``stick`` (2, n): samples of the last `TRAIL_TIME`; a segment is
    coloured stick or slip by its older end. Each pad's trail lies in its friction-face plane.
    """
    n = len(t)
    if n < 2:
        return np.zeros((2, 0, 2, 3)), np.zeros((2, 0, 2, 3), dtype=np.uint8)
    r = brake.outer_radius + TRAIL_GAP + (t_now - np.asarray(t)) / TRAIL_TIME * TRAIL_LENGTH
    pts = np.empty((2, n, 3))
    for pad in range(2):
        pts[pad, :, 0] = r
        pts[pad, :, 1] = SURFACE_Y * np.asarray(x[pad]) * brake.scene.length
        pts[pad, :, 2] = (1.0 - 2.0 * pad) * brake.scene.disc.thickness / 2
    seg = np.stack([pts[:, :-1], pts[:, 1:]], axis=2)
    rgb = np.where((np.asarray(stick)[:, :-1] > 0.5)[..., None], STICK_RGB, SLIP_RGB).astype(np.uint8)
    return seg, np.repeat(rgb[:, :, None, :], 2, axis=2)


def diverging_rgb(w: np.ndarray, scale: float) -> np.ndarray:
    """uint8 RGB of W on the symmetric `DIVERGING` map: −scale blue, 0 neutral, +scale red.

    Piecewise linear between the scheme's nine colours; W beyond ±scale saturates.
    """
    u = np.clip(np.asarray(w, dtype=np.float64) / scale, -1.0, 1.0)
    pal = np.asarray(DIVERGING, dtype=np.float64)
    pos = (u + 1.0) * 0.5 * (len(pal) - 1)
    i = np.minimum(np.floor(pos).astype(int), len(pal) - 2)
    f = (pos - i)[..., None]
    return np.rint(pal[i] * (1.0 - f) + pal[i + 1] * f).astype(np.uint8)


#: The colour scale of W never drops below this (W/h): at v = 2 (steady, |W| ~ 1e-5) the disc stays pale.
W_SCALE_FLOOR = 5e-5


def nice_scale(peak: float, floor: float = W_SCALE_FLOOR) -> float:
    """The smallest (1, 1.5, 2, 3, 5, 7) × 10^k at or above max(peak, floor): a steady scale."""
    v = max(float(peak), floor)
    k = math.floor(math.log10(v))
    for m in (1.0, 1.5, 2.0, 3.0, 5.0, 7.0, 10.0):
        if m * 10.0**k >= v * (1 - 1e-12):
            return m * 10.0**k
    return 10.0 ** (k + 1)


#: The default view: azimuth and elevation (degrees) of the eye seen from the target, and its
#: distance in mean radii R. Chosen for a canvas ~0.75 as wide as tall (the page's 3D view between
#: its two panels) down to ~1.3 wider than tall: the disc, both pads' outer faces and the trails show.
CAMERA_AZIMUTH = -38.0
CAMERA_ELEVATION = 38.0
CAMERA_DISTANCE = 4.5


def camera(scene: Scene) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(eye position, look-at target) framing the disc with the contact at the front right.

    Above the disc's plane on the pads' side (`CAMERA_AZIMUTH`, `CAMERA_ELEVATION`,
    `CAMERA_DISTANCE`), aimed between the disc's centre and the contact.
    """
    r = scene.disc.radius
    az, el = math.radians(CAMERA_AZIMUTH), math.radians(CAMERA_ELEVATION)
    target = np.array([0.3, -0.05, -0.1]) * r
    eye = target + CAMERA_DISTANCE * r * np.array(
        [math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)]
    )
    return (float(eye[0]), float(eye[1]), float(eye[2])), (
        float(target[0]),
        float(target[1]),
        float(target[2]),
    )


__all__ = [
    "DISC_EXAGGERATION",
    "DISC_RGB",
    "EXAGGERATION",
    "PAD_EXAGGERATION",
    "SLIP_RGB",
    "STICK_RGB",
    "Brake",
    "DiscMesh",
    "PadMesh",
    "Part",
    "Scene",
    "build_brake",
    "build_disc",
    "build_pad",
    "build_scene",
    "camera",
    "disc_angle",
    "disc_vertices",
    "diverging_rgb",
    "field_deflection",
    "force_arrows",
    "mode_deflection",
    "nice_scale",
    "pad_pose",
    "pad_vertices",
    "sector_poses",
    "trail_segments",
]
