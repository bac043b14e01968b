"""The brake in a recording: the live page's geometry (app/brake.py), logged for Rerun's 3-D view.

Everything fixed is logged once, statically: each part's vertices, triangles and normals (the
vented disc's `N_VANES` sectors, hat and studs, the caliper, each pad's lining and backing
plate). What moves is logged per mesh frame, and only as poses and colours, never as vertices:

* ``scene/disc`` a `Transform3D` turning the disc frame by the disc angle −2πσ/L;
* ``scene/disc/w/K`` the `InstancePoses3D` of the sectors whose W falls in colour class K (one
  static sector mesh per class, coloured `DIVERGING[K]`): each lifted and tilted by W there
  (`brake.sector_poses`, × the exaggeration); the class is W on a scale that follows the run's peak
  |W| (`nice_scale`), so W's colours are the live page's nine BuRd colours without the blend
  between them, and a batch writes nine chunks for the disc, not one per sector;
* ``scene/pads/P`` a `Transform3D` placing pad P's friction face at its pose (`geometry.pad_pose`,
  riding on the drawn disc), and the lining's and backing's `albedo_factor`, stick or slip.

No component of an entity is logged both statically and per frame (Rerun would show the static
value on every frame). World axes as app/geometry.py: z out of the disc, pads at +x.
"""

from __future__ import annotations

import numpy as np
import rerun as rr
import trimesh

from stickslip.app import brake as brk
from stickslip.app import geometry as geo
from stickslip.app.recording.layout import SCENE_CALIPER, SCENE_DISC, SCENE_PADS, w_class_path
from stickslip.model.systems.layout import CH

#: The drawn face's slope under a pad is W's central difference over ± this material angle (rad).
SLOPE_DTHETA = 1e-3
BACKING_SHADE = 0.7  # the backing plate is this shade of its pad's stick/slip colour
CALIPER_ALPHA = 115  # the caliper bracket is see-through, as on the live page (opacity 0.45)

_SUFFIX = ("u", "l")


def _mesh(part: brk.Part, rgb: tuple[int, ...] | None = None) -> rr.Mesh3D:
    """A part's fixed mesh (vertices, triangles, smooth normals), with a fixed colour if given."""
    tm = trimesh.Trimesh(part.vertices, part.faces, process=False)
    return rr.Mesh3D(
        vertex_positions=part.vertices,
        triangle_indices=part.faces,
        vertex_normals=np.asarray(tm.vertex_normals, dtype=np.float32),
        albedo_factor=None if rgb is None else [*rgb[:3], rgb[3] if len(rgb) > 3 else 255],
    )


def _xyzw(wxyz: np.ndarray) -> np.ndarray:
    return np.asarray(wxyz, dtype=np.float32)[..., [1, 2, 3, 0]]


def _rgba(rgb: np.ndarray) -> np.ndarray:
    rgb = np.asarray(rgb, dtype=np.uint8)
    return np.concatenate([rgb, np.full((*rgb.shape[:-1], 1), 255, dtype=np.uint8)], axis=-1)


def _with_empty_pose(pos: np.ndarray, quat: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The sectors' poses per frame (n_f, n_sectors, 3 | 4) and their scales, each frame with a
    last pose of scale 0 (what `_class_columns` draws for a class that holds no sector)."""
    n_f = len(pos)
    t = np.concatenate([pos, np.zeros((n_f, 1, 3), dtype=np.float32)], axis=1)
    q = np.concatenate([quat, np.tile(np.array([0.0, 0.0, 0.0, 1.0], dtype=np.float32), (n_f, 1, 1))], axis=1)
    sc = np.ones((n_f, t.shape[1], 3), dtype=np.float32)
    sc[:, -1] = 0.0
    return t, q, sc


def _class_columns(
    member: np.ndarray, poses: tuple[np.ndarray, np.ndarray, np.ndarray]
) -> rr.ComponentColumnList:
    """One colour class's instance poses per frame (``member`` (n_f, n_sectors)): the sectors in it,
    or the single pose of scale 0 where none is (no poses at all would draw the mesh once, unposed);
    ``poses`` are `_with_empty_pose`'s, made once for all classes."""
    empty = np.logical_not(np.any(member, axis=1))
    keep = np.concatenate([member, empty[:, None]], axis=1)  # the last, zero-scale pose for empty frames
    t, q, sc = poses
    return rr.InstancePoses3D.columns(translations=t[keep], quaternions=q[keep], scales=sc[keep]).partition(
        keep.sum(axis=1)
    )


class BrakeScene:
    """The brake's static meshes, and its per-frame poses and colours, for one recording."""

    def __init__(self, brake: brk.Brake, exaggeration: float) -> None:
        self.brake = brake
        self.exaggeration = exaggeration
        self.peak = 0.0  # the largest |W| at the sectors so far: the colour scale follows it

    def log_static(self, rec: rr.RecordingStream) -> None:
        """Every part's topology, vertices and fixed colours (once)."""
        b = self.brake
        rec.log(f"{SCENE_DISC}/hat", _mesh(b.hat, brk.HAT_RGB), static=True)
        rec.log(f"{SCENE_DISC}/studs", _mesh(b.studs, brk.STUD_RGB), static=True)
        rec.log(SCENE_CALIPER, _mesh(b.caliper, (*brk.CALIPER_RGB, CALIPER_ALPHA)), static=True)
        sector = _mesh(b.sector)  # converted once, logged for each class with its own colour
        for k, rgb in enumerate(brk.DIVERGING):
            rec.log(w_class_path(k), sector, static=True)
            rec.log(w_class_path(k), rr.Mesh3D.from_fields(albedo_factor=[*rgb[:3], 255]), static=True)
        for i, path in enumerate(SCENE_PADS):
            rec.log(f"{path}/lining", _mesh(b.lining[i]), static=True)
            rec.log(f"{path}/backing", _mesh(b.backing[i]), static=True)

    def w_at(
        self, theta: np.ndarray, sel: np.ndarray, field: np.ndarray | None, x_nodes: np.ndarray | None
    ) -> np.ndarray:
        """W (n_frames, len(theta)) at material angles ``theta``: Eq. (8)'s mode, or the FD field."""
        if field is not None and x_nodes is not None:
            return np.atleast_2d(geo.field_deflection(theta, x_nodes, field, self.brake.scene.length))
        return geo.mode_deflection(theta, sel[:, CH["M"]])

    def w_under(
        self, theta: np.ndarray, sel: np.ndarray, field: np.ndarray | None, x_nodes: np.ndarray | None
    ) -> np.ndarray:
        """W (n_frames,) of each frame at its own material angle ``theta[j]`` (where a pad is drawn)."""
        if field is not None and x_nodes is not None:
            length = self.brake.scene.length
            return np.array(
                [
                    geo.field_deflection(np.array([th]), x_nodes, f, length)[0]
                    for th, f in zip(theta, field, strict=True)
                ]
            )
        # Eq. (8) at each frame's own angle: the diagonal of mode_deflection's (n, n) outer product
        return sel[:, CH["M"]] * np.sin(np.asarray(theta) + 0.25 * np.pi)

    def log_frames(
        self,
        rec: rr.RecordingStream,
        index: list[rr.TimeColumn],
        sel: np.ndarray,
        field: np.ndarray | None = None,
        x_nodes: np.ndarray | None = None,
    ) -> None:
        """Poses and colours of the frames ``sel`` (trace rows) at the times ``index``."""
        b, g, ex = self.brake, self.brake.scene, self.exaggeration
        n_f = len(sel)
        angle = np.asarray(geo.disc_angle(sel[:, CH["sigma"]], g.length), dtype=np.float64)
        turn = np.zeros((n_f, 4))
        turn[:, 2], turn[:, 3] = np.sin(angle / 2), np.cos(angle / 2)
        rec.send_columns(SCENE_DISC, indexes=index, columns=rr.Transform3D.columns(quaternion=turn))
        w = self.w_at(b.sector_theta, sel, field, x_nodes)  # (n_f, n_sectors)
        # the scale steps up with the run's peak |W| so far, as the live page's legend does
        peaks = np.maximum.accumulate(np.maximum(np.abs(w).max(axis=1), self.peak))
        self.peak = float(peaks[-1])
        levels, at = np.unique(peaks, return_inverse=True)
        scales = np.array([brk.nice_scale(brk.SCALE_SHARE * p) for p in levels])[at]
        classes = brk.diverging_class(w, scales[:, None])  # (n_f, n_sectors)
        pos_f, wxyz = brk.sector_poses(b, w, ex)
        poses = _with_empty_pose(pos_f.astype(np.float32), _xyzw(wxyz))  # (n_f, n_sectors + 1, 3 | 4)
        for k in range(len(brk.DIVERGING)):
            cols = _class_columns(classes == k, poses)
            rec.send_columns(w_class_path(k), indexes=index, columns=cols)
        for i, path in enumerate(SCENE_PADS):
            pivot, tilt = self.pad_poses(i, sel, angle, field, x_nodes)
            half = tilt / 2
            quat = np.column_stack([np.sin(half), np.zeros(n_f), np.zeros(n_f), np.cos(half)])
            rec.send_columns(
                path, indexes=index, columns=rr.Transform3D.columns(translation=pivot, quaternion=quat)
            )
            stuck = sel[:, CH[f"stick_{_SUFFIX[i]}"]] > 0.5
            lining = np.where(stuck[:, None], geo.STICK_RGB, geo.SLIP_RGB)
            backing = np.rint(lining * BACKING_SHADE)
            for part, rgb in (("lining", lining), ("backing", backing)):
                rec.send_columns(
                    f"{path}/{part}", indexes=index, columns=rr.Mesh3D.columns(albedo_factor=_rgba(rgb))
                )

    def pad_poses(
        self,
        pad: int,
        sel: np.ndarray,
        angle: np.ndarray,
        field: np.ndarray | None,
        x_nodes: np.ndarray | None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Pad ``pad``'s friction-face pivots (n, 3) and tilts (n,): on the drawn disc face, as live."""
        g, s = self.brake.scene, _SUFFIX[pad]
        x = sel[:, CH[f"x_{s}"]]
        theta = np.arctan2(geo.SURFACE_Y * x * g.length, g.disc.radius) - angle  # material angle there
        d = SLOPE_DTHETA
        w3 = np.stack([self.w_under(theta + o, sel, field, x_nodes) for o in (-d, 0.0, d)])
        return geo.pad_pose(
            g,
            pad,
            x,
            sel[:, CH[f"y_{s}"]],
            sel[:, CH[f"phi_{s}"]],
            sel[:, CH["w"]],
            self.exaggeration,
            w_drawn=w3[1],
            slope_drawn=(w3[2] - w3[0]) / (2 * d * g.disc.radius),
        )


__all__ = ["BrakeScene"]
