"""Geometry: the one place where the disc and pad meshes are built and moved.

The annular beam of length L is drawn as a ring of mean radius R = L / 2π, radial
width A / h and thickness h (Table 1), gripped at world angle 0 by two pads of
length b (along the ring), the ring's width, and thickness q. Built once with
trimesh (topology fixed); each frame only vertex positions change:

* the disc: material-frame vertices lifted by the deflection W(θ) (× h ×
  exaggeration), and a rotation by −2πσ/L about z (the disc turns under the pads);
* the pads: boxes moved by x (× L, true scale: the stick-slip amplitude is
  centimetres), and by the deviation of y from its static value (× h ×
  exaggeration) and φ (× exaggeration), which are tiny.

World axes: z up (out of the disc's plane), pads at +x, the disc turns about z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh

from model.params import Params

#: Default exaggeration of the tiny deflections (W, y deviation, φ).
EXAGGERATION = 2000.0
DISC_RGB = (150, 160, 175)
STICK_RGB = (220, 60, 40)  # a stuck pad
SLIP_RGB = (40, 120, 220)  # a slipping pad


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
    y_static = params.k_y * params.delta / (params.k_y + params.k_en)
    return Scene(build_disc(params), build_pad(params), params.l, params.h, (-y_static, y_static))


def camera(scene: Scene) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(eye position, look-at target) framing the disc with both pads in view.

    Slightly above the disc's plane, beside the pads, so that the upper pad,
    the lower pad and the whole ring show at once.
    """
    r = scene.disc.radius
    return (2.6 * r, -2.2 * r, 0.9 * r), (0.35 * r, 0.0, 0.0)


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


#: φ is drawn at this fraction of the exaggeration, so that the tilted pads stay clear of the disc.
TILT_SHARE = 0.1


def pad_vertices(
    scene: Scene,
    pad: int,
    x: np.ndarray | float,
    y: np.ndarray | float,
    phi: np.ndarray | float,
    w_under: np.ndarray | float,
    exaggeration: float,
) -> np.ndarray:
    """World vertices of pad 0 (upper) or 1 (lower) for its state x, y, φ.

    The pad rests on the disc's surface at its static y; it is lifted by the
    disc's deflection under it and by its own deviation from the static y
    (exaggerated), slid along the ring by x·L (true scale) and tilted by φ about
    the radial axis (at ``TILT_SHARE`` of the exaggeration). Scalars give one
    frame (8, 3), arrays of n frames give (n, 8, 3); float32.
    """
    single = np.ndim(x) == 0
    x, y, phi, w_under = (np.atleast_1d(np.asarray(a, dtype=np.float64)) for a in (x, y, phi, w_under))
    side = 1.0 - 2.0 * pad
    m = scene.pad
    base = m.vertices.astype(np.float64)
    tilt = (phi * exaggeration * TILT_SHARE * side)[:, None]
    c, s = np.cos(tilt), np.sin(tilt)
    lift = ((w_under + (y - scene.y_static[pad])) * scene.h * exaggeration)[:, None]
    out = np.empty((len(x), len(base), 3), dtype=np.float32)
    out[:, :, 0] = base[:, 0] + scene.disc.radius
    out[:, :, 1] = c * base[:, 1] - s * base[:, 2] + (x * scene.length)[:, None]
    out[:, :, 2] = s * base[:, 1] + c * base[:, 2] + side * (scene.disc.thickness + m.thickness) / 2 + lift
    return out[0] if single else out


__all__ = [
    "DISC_RGB",
    "EXAGGERATION",
    "SLIP_RGB",
    "STICK_RGB",
    "DiscMesh",
    "PadMesh",
    "Scene",
    "build_disc",
    "build_pad",
    "build_scene",
    "disc_angle",
    "disc_vertices",
    "field_deflection",
    "mode_deflection",
    "pad_vertices",
]
