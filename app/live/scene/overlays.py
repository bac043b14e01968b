"""What the live scene draws over the brake: force arrows, the pads' trails, the colours of W.

`force_arrows` turns the contact forces P and F into arrows on each pad, `trail_segments`
the pads' recent x into a stick/slip coloured strip chart beside the rim; the colours of W
(`diverging_rgb`, `nice_scale`, Paul Tol's BuRd) are app/brake.py's, re-exported here. Pure
numpy on the meshes of app/brake.py and the kinematics of app/geometry.py; view.py shows them.
"""

from __future__ import annotations

import math

import numpy as np

from stickslip.app.brake import BACKING_SHARE, DIVERGING, W_SCALE_FLOOR, Brake, diverging_rgb, nice_scale
from stickslip.app.geometry import SLIP_RGB, STICK_RGB, SURFACE_Y, rotate_x

FRICTION_RGB = (170, 40, 150)  # friction-force arrows: magenta, apart from the disc's and pads' hues
NORMAL_RGB = (25, 25, 30)  # normal-force arrows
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
        start_n, start_f = (pivots[pad] + rotate_x(v, tilts[pad]) for v in (back, end))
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


__all__ = [
    "DIVERGING",
    "FRICTION_LENGTH",
    "FRICTION_RGB",
    "NORMAL_LENGTH",
    "NORMAL_RGB",
    "TRAIL_GAP",
    "TRAIL_LENGTH",
    "TRAIL_TIME",
    "W_SCALE_FLOOR",
    "diverging_rgb",
    "force_arrows",
    "nice_scale",
    "trail_segments",
]
