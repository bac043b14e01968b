"""Geometry: the ring and pads' kinematics, and the recorder's plain meshes.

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

This module owns those kinematics (`disc_angle`, `disc_vertices`, `pad_pose`, W on the
ring), the exaggerations, the stick/slip hues, the default camera and `Scene` (a plain ring
and box pads: what the Rerun recorder draws). The live viser scene's detailed brake (a
vented disc with its hat, pads with backing plates, a caliper) is app/live/scene/brake.py; what it
draws over the brake (force arrows, trails, the colour map of W) is app/live/scene/overlays.py. Both
build on this module and nothing here imports them.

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
STICK_RGB = (230, 159, 0)  # a stuck pad: Okabe-Ito orange
SLIP_RGB = (0, 158, 115)  # a slipping pad: Okabe-Ito bluish green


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
    grid = np.meshgrid(np.arange(2), np.arange(n_r), np.arange(n_theta), indexing="ij")
    lay, ir, jt = (g.ravel() for g in grid)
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
    i2, j2 = np.meshgrid(np.arange(n_r - 1), np.arange(n_theta), indexing="ij")
    i, j = i2.ravel(), j2.ravel()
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
    y_static = params.y_static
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
    out = pivot[:, None, :] + rotate_x(local[None, :, :], tilt[:, None])
    out = out.astype(np.float32)
    return out[0] if single else out


def rotate_x(v: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotate points (..., 3) about the x axis by ``angle`` (broadcast against v[..., 0])."""
    c, s = np.cos(angle), np.sin(angle)
    x, y, z = np.broadcast_arrays(v[..., 0], c * v[..., 1] - s * v[..., 2], s * v[..., 1] + c * v[..., 2])
    return np.stack([x, y, z], axis=-1)


def quat_zx(theta: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """wxyz quaternions (n, 4) of a turn θ about z followed by a tilt β about the turned x axis."""
    c1, s1 = np.cos(np.asarray(theta) / 2), np.sin(np.asarray(theta) / 2)
    c2, s2 = np.cos(np.asarray(beta) / 2), np.sin(np.asarray(beta) / 2)
    return np.stack(np.broadcast_arrays(c1 * c2, c1 * s2, s1 * s2, s1 * c2), axis=-1)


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


#: The Rerun view opens on the contact: from beside the pads' leading ends, low over the disc's
#: face (azimuth and elevation in degrees seen from the contact, distance in mean radii R), so that
#: the disc shows between the two pads and the caliper's arms hide neither.
CONTACT_AZIMUTH = -70.0
CONTACT_ELEVATION = 24.0
CONTACT_DISTANCE = 1.2


def contact_camera(scene: Scene) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(eye position, look-at target) aimed at the contact (R, 0, 0)."""
    r = scene.disc.radius
    az, el = math.radians(CONTACT_AZIMUTH), math.radians(CONTACT_ELEVATION)
    target = np.array([r, 0.0, 0.0])
    eye = target + CONTACT_DISTANCE * r * np.array(
        [math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)]
    )
    return (float(eye[0]), float(eye[1]), float(eye[2])), (r, 0.0, 0.0)


__all__ = [
    "CONTACT_AZIMUTH",
    "CONTACT_DISTANCE",
    "CONTACT_ELEVATION",
    "DISC_EXAGGERATION",
    "DISC_RGB",
    "EXAGGERATION",
    "PAD_EXAGGERATION",
    "SLIP_RGB",
    "STICK_RGB",
    "SURFACE_Y",
    "DiscMesh",
    "PadMesh",
    "Scene",
    "build_disc",
    "build_pad",
    "build_scene",
    "camera",
    "contact_camera",
    "disc_angle",
    "disc_vertices",
    "field_deflection",
    "mode_deflection",
    "pad_pose",
    "pad_vertices",
    "quat_zx",
    "ring_dimensions",
    "rotate_x",
]
