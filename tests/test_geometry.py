"""app/geometry.py, brake.py, overlays.py: the live brake and the recorder's ring are closed, sit
where the physics says, and their colours are fair."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from stickslip.app import brake as brk
from stickslip.app import geometry as geo
from stickslip.app.live.scene import overlays as ov
from stickslip.model.description.params import Params


@pytest.fixture(scope="module")
def brake() -> brk.Brake:
    return brk.build_brake(Params())


def _mesh(part: brk.Part) -> trimesh.Trimesh:
    return trimesh.Trimesh(part.vertices, part.faces, process=False)


def _rotate(wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate points v (m, 3) by one quaternion (w, x, y, z)."""
    w, u = wxyz[0], np.asarray(wxyz[1:])
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


@pytest.mark.parametrize("name", ["sector", "hat", "studs", "caliper", "lining", "backing"])
def test_every_part_is_a_closed_outward_facing_solid(brake: brk.Brake, name: str) -> None:
    parts = getattr(brake, name)
    for part in parts if isinstance(parts, tuple) else (parts,):
        mesh = _mesh(part)
        assert mesh.is_watertight and mesh.is_winding_consistent, name
        assert mesh.volume > 0, f"{name}: normals point inwards"


def test_sectors_tile_the_ring_of_table_1(brake: brk.Brake) -> None:
    r, w, h = geo.ring_dimensions(Params())
    assert (brake.inner_radius, brake.outer_radius) == pytest.approx((r - w / 2, r + w / 2))
    v = brake.sector.vertices
    assert v[:, 2].min() == pytest.approx(-h / 2, abs=1e-7) and v[:, 2].max() == pytest.approx(
        h / 2, abs=1e-7
    )
    half = np.abs(np.arctan2(v[:, 1], v[:, 0])).max()
    assert 2 * half * len(brake.sector_theta) == pytest.approx(2 * math.pi, rel=1e-3)  # no gaps, no overlap


def test_pads_touch_the_disc_faces_at_static_y(brake: brk.Brake) -> None:
    s = brake.scene
    h = s.disc.thickness
    for pad, side in ((0, 1.0), (1, -1.0)):
        pivot, tilt = geo.pad_pose(s, pad, 0.0, s.y_static[pad], 0.0, 0.0, 3000.0, 600.0)
        assert pivot[0] == pytest.approx((s.disc.radius, 0.0, side * h / 2)) and tilt[0] == 0.0
        lining = pivot[0] + brake.lining[pad].vertices
        face = lining[:, 2].min() if side > 0 else lining[:, 2].max()
        assert face == pytest.approx(side * h / 2, abs=1e-7)  # on the face, not in it, not above it
        backing = pivot[0] + brake.backing[pad].vertices
        assert np.all(side * backing[:, 2] >= side * lining[:, 2].max() - 1e-7)  # the plate is outboard
        # the pad follows a deflected disc: y = y_static + W keeps it on the drawn (lifted) face
        w = 2e-4
        lifted, _ = geo.pad_pose(s, pad, 0.0, s.y_static[pad] + w, 0.0, w, 3000.0, 600.0)
        assert lifted[0, 2] - pivot[0, 2] == pytest.approx(w * s.h * 3000.0)
        # its own normal motion (a change of the contact's compression) uses the pad exaggeration
        own, _ = geo.pad_pose(s, pad, 0.0, s.y_static[pad] + w, 0.0, 0.0, 3000.0, 600.0)
        assert own[0, 2] - pivot[0, 2] == pytest.approx(w * s.h * 600.0)


def test_a_pad_drawn_off_the_contact_point_rides_on_the_drawn_face(brake: brk.Brake) -> None:
    """x moves the drawn pad off σ, where an exaggerated disc is higher or lower: it follows the face."""
    s = brake.scene
    w_drawn, slope = 1.5e-4, 2e-4  # W and dW/ds of the drawn disc where the pad is drawn
    for pad in (0, 1):
        flat, t0 = geo.pad_pose(s, pad, 0.05, s.y_static[pad], 0.0, 0.0, 3000.0, 600.0)
        on, t1 = geo.pad_pose(
            s, pad, 0.05, s.y_static[pad], 0.0, 0.0, 3000.0, 600.0, w_drawn=w_drawn, slope_drawn=slope
        )
        assert on[0, 2] - flat[0, 2] == pytest.approx(w_drawn * s.h * 3000.0)  # both faces lift with W
        assert t1[0] - t0[0] == pytest.approx(math.atan(slope * s.h * 3000.0))  # and tilt with it


def test_recorder_box_pads_grip_the_disc_and_move_with_its_surface(brake: brk.Brake) -> None:
    s = brake.scene
    h = s.disc.thickness
    up = geo.pad_vertices(s, 0, 0.0, s.y_static[0], 0.0, 0.0, 2000.0)
    lo = geo.pad_vertices(s, 1, 0.0, s.y_static[1], 0.0, 0.0, 2000.0)
    assert up[:, 2].min() == pytest.approx(h / 2, abs=1e-6) and lo[:, 2].max() == pytest.approx(
        -h / 2, abs=1e-6
    )
    assert _mesh(brk.Part(up, s.pad.faces)).volume == pytest.approx(0.1 * 0.05 * 0.01, rel=1e-5)
    moved = geo.pad_vertices(s, 0, 0.02, s.y_static[0], 0.0, 0.0, 2000.0)
    assert np.allclose(moved[:, 1] - up[:, 1], -0.02 * s.length, atol=1e-6)
    frames = geo.pad_vertices(
        s, 1, np.array([0.0, 0.02]), np.full(2, s.y_static[1]), np.zeros(2), np.zeros(2), 1.0
    )
    assert frames.shape == (2, 8, 3) and np.allclose(frames[0], lo, atol=1e-6)


def test_a_stuck_pad_moves_with_the_disc_surface_under_it(brake: brk.Brake) -> None:
    """While stuck, x' = v = σ': the drawn pad and the drawn material point under it move together."""
    s = brake.scene
    d_sigma = 1e-3  # a stuck pad's x grows by the same amount
    w = np.zeros(len(s.disc.theta))
    before = geo.disc_vertices(s, w, geo.disc_angle(0.3, s.length), 1.0)
    after = geo.disc_vertices(s, w, geo.disc_angle(0.3 + d_sigma, s.length), 1.0)
    under = np.argmin(np.linalg.norm(before[:, :2] - [s.disc.radius, 0.0], axis=1))  # a point under the pads
    surface = after[under, :2] - before[under, :2]
    p0, _ = geo.pad_pose(s, 0, 0.01, s.y_static[0], 0.0, 0.0, 1.0)
    p1, _ = geo.pad_pose(s, 0, 0.01 + d_sigma, s.y_static[0], 0.0, 0.0, 1.0)
    step = (p1 - p0)[0]
    assert step[1] == pytest.approx(surface[1], rel=1e-3)  # the same tangential step, same direction
    assert step[0] == 0.0 and abs(surface[0]) < 0.05 * abs(surface[1])  # (the disc's is a chord)
    assert surface[1] < 0  # the disc turns clockwise seen from +z: its surface at +x moves along -y


def _vane_angles(brake: brk.Brake, sigma: float) -> np.ndarray:
    pos, wxyz = brk.sector_poses(brake, np.zeros(len(brake.sector_theta)), 3000.0)
    angle = float(geo.disc_angle(sigma, brake.scene.length))
    disc = np.array([math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)])
    centre = np.array([[brake.scene.disc.radius, 0.0, 0.0]])  # a vane's middle, sector frame
    world = np.stack([_rotate(disc, _rotate(q, centre) + p)[0] for p, q in zip(pos, wxyz, strict=True)])
    return np.arctan2(world[:, 1], world[:, 0])


def test_sigma_turns_the_vents(brake: brk.Brake) -> None:
    n = len(brake.sector_theta)
    a0 = _vane_angles(brake, 0.0)
    assert np.allclose(np.sort(np.mod(a0, 2 * np.pi)), 2 * np.pi * np.arange(n) / n, atol=1e-9)
    quarter = _vane_angles(brake, 0.25 * brake.scene.length)
    assert np.allclose(
        np.angle(np.exp(1j * (quarter - a0))), -np.pi / 2, atol=1e-9
    )  # a quarter turn clockwise
    half_pitch = _vane_angles(
        brake, 0.5 * brake.scene.length / n
    )  # half a vane pitch: vents where vanes were
    gap = np.abs(np.angle(np.exp(1j * (half_pitch[:, None] - a0[None, :])))).min()
    assert gap == pytest.approx(np.pi / n, rel=1e-6)


def test_sectors_lift_by_w_and_tilt_with_its_slope(brake: brk.Brake) -> None:
    s = brake.scene
    w = geo.mode_deflection(brake.sector_theta, 2e-4)
    pos, wxyz = brk.sector_poses(brake, w, 3000.0)
    assert np.allclose(pos[:, 2], w * s.h * 3000.0)
    # neighbouring sectors' tangential ends meet (to the second order of the slope change)
    v = brake.sector.vertices.astype(float)
    end = v[np.argmax(v[:, 1])][None, :] * [1, 1, 0]  # a point on a sector's +θ end, mid-plane
    start = end * [1, -1, 1]
    a = np.array([_rotate(q, end)[0] + p for p, q in zip(pos, wxyz, strict=True)])
    b = np.array(
        [_rotate(q, start)[0] + p for p, q in zip(np.roll(pos, -1, 0), np.roll(wxyz, -1, 0), strict=True)]
    )
    assert np.abs(a[:, 2] - b[:, 2]).max() < 0.05 * np.abs(pos[:, 2]).max()


def test_colour_map_is_symmetric_about_a_neutral_zero() -> None:
    scale = 3e-4
    w = np.linspace(0.0, scale, 41)
    pos, neg = ov.diverging_rgb(w, scale).astype(int), ov.diverging_rgb(-w, scale).astype(int)
    pal = np.asarray(ov.DIVERGING)
    assert tuple(ov.diverging_rgb(np.array([0.0]), scale)[0]) == ov.DIVERGING[len(pal) // 2]
    assert tuple(pos[-1]) == ov.DIVERGING[-1] and tuple(neg[-1]) == ov.DIVERGING[0]
    # mirror colours: -W on the map equals +W on the mirrored map, and both are equally light
    mirrored = pal[::-1]
    u = (w / scale) * 0.5 * (len(pal) - 1) + 0.5 * (len(pal) - 1)
    i = np.minimum(np.floor(u).astype(int), len(pal) - 2)
    f = (u - i)[:, None]
    assert np.abs(neg - np.rint(mirrored[i] * (1 - f) + mirrored[i + 1] * f)).max() <= 1
    luma = np.array([0.2126, 0.7152, 0.0722])
    for side in (pos, neg):  # |W| reads as darkness on either side: the neutral zero is the lightest
        assert np.all(np.diff(side @ luma) < 0.5)
    assert np.all(pos[1:, 0] > pos[1:, 2]) and np.all(neg[1:, 2] > neg[1:, 0])  # red up, blue down
    assert np.array_equal(ov.diverging_rgb(np.array([5 * scale]), scale), pos[-1:].astype(np.uint8))


def test_stick_slip_colours_are_apart_from_the_disc_map() -> None:
    ramp = ov.diverging_rgb(np.linspace(-1, 1, 401), 1.0).astype(int)
    for rgb in (geo.STICK_RGB, geo.SLIP_RGB):
        assert np.abs(ramp - np.array(rgb)).max(axis=1).min() > 50
    assert np.abs(np.subtract(geo.STICK_RGB, geo.SLIP_RGB)).max() > 120


def test_nice_scale_covers_the_peak_without_flicker() -> None:
    for peak in (1.2e-5, 7.7e-5, 1e-4, 2.31e-4, 6.1e-4, 3e-3):
        s = ov.nice_scale(peak)
        assert max(peak, ov.W_SCALE_FLOOR) <= s <= 1.5 * max(peak, ov.W_SCALE_FLOOR) * (1 + 1e-9)
    assert ov.nice_scale(2.3e-4) == ov.nice_scale(2.4e-4)
    assert ov.nice_scale(0.0) == ov.W_SCALE_FLOOR


def test_force_arrows_are_scaled_and_point_the_right_way(brake: brk.Brake) -> None:
    s = brake.scene
    pivots = np.array([[s.disc.radius, 0.0, s.h / 2], [s.disc.radius, 0.0, -s.h / 2]])
    mu = 0.3
    p = np.array([-s.p_ref, s.p_ref])  # the upper pad's P is negative (it presses the disc down)
    pts, rgb = ov.force_arrows(
        brake, pivots, np.zeros(2), p, mu * s.p_ref * np.ones(2), np.array([1.0, -1.0])
    )
    d = pts[:, 1] - pts[:, 0]
    assert d[0] == pytest.approx((0, 0, ov.NORMAL_LENGTH)) and d[2] == pytest.approx(
        (0, 0, -ov.NORMAL_LENGTH)
    )
    f_len = ov.FRICTION_LENGTH * mu / brake.f_s
    assert d[1] == pytest.approx((0, geo.SURFACE_Y * f_len, 0))  # s > 0: dragged along the disc's motion
    assert d[3] == pytest.approx((0, -geo.SURFACE_Y * f_len, 0))  # s < 0: against it
    assert tuple(rgb[0]) == ov.NORMAL_RGB and tuple(rgb[1]) == ov.FRICTION_RGB


def test_trail_is_a_strip_chart_of_x_coloured_stick_or_slip(brake: brk.Brake) -> None:
    t = np.linspace(9.5, 10.0, 6)
    x = np.stack([np.linspace(0.0, 0.05, 6), np.linspace(0.0, 0.04, 6)])
    stick = np.stack([np.array([1, 1, 1, 0, 0, 0]), np.zeros(6)])
    seg, rgb = ov.trail_segments(brake, t, x, stick, 10.0)
    assert seg.shape == (2, 5, 2, 3) and rgb.shape == (2, 5, 2, 3)
    newest = seg[0, -1, 1]
    assert newest == pytest.approx(
        (brake.outer_radius + ov.TRAIL_GAP, geo.SURFACE_Y * 0.05, brake.scene.h / 2)
    )
    assert seg[0, 0, 0, 0] - newest[0] == pytest.approx(
        0.5 / ov.TRAIL_TIME * ov.TRAIL_LENGTH
    )  # older: further out
    assert tuple(rgb[0, 0, 0]) == geo.STICK_RGB and tuple(rgb[0, -1, 0]) == geo.SLIP_RGB
    assert np.all(rgb[1] == geo.SLIP_RGB)


def test_camera_frames_the_disc_and_the_contact(brake: brk.Brake) -> None:
    eye, target = geo.camera(brake.scene)
    r = brake.outer_radius
    assert np.linalg.norm(np.subtract(eye, target)) < 5 * r  # the disc spans > 23° of the 45° vertical view
    assert eye[2] > 0 and eye[0] > r  # above the disc, on the pads' side


def test_a_large_deflection_lowers_the_drawn_disc_exaggeration() -> None:
    """A real viser scene: the FD disc's flutter (W ~ 0.3 h) must not tear the sectors apart;
    the effective exaggeration keeps the lift within MAX_LIFT_SHARE of the radius, while the
    reduced model's v = 1 deflection (2.3e-4 h) is drawn at the chosen exaggeration."""
    from stickslip.app.live.scene.view import MAX_LIFT_SHARE, SceneView
    from stickslip.app.live.server import serve
    from stickslip.model.systems.layout import CH, N_CH

    server = serve("127.0.0.1", 0)
    try:
        view = SceneView(server, Params())
        row = np.zeros(N_CH)
        row[CH["M"]] = 2.3e-4
        view.update(row, None, None, "small")
        assert view.disc_ex_now == view.disc_exaggeration
        row[CH["M"]] = 0.3
        view.update(row, None, None, "large")
        lift = np.abs(np.asarray(view.sectors.batched_positions)[:, 2]).max()
        assert lift <= MAX_LIFT_SHARE * view.geom.disc.radius * (1 + 1e-6)
        assert lift > 0.5 * MAX_LIFT_SHARE * view.geom.disc.radius  # still visibly bent
        assert view.disc_ex_now < 0.01 * view.disc_exaggeration
        assert f"lift ×{view.disc_ex_now:.2g})" in view.legend.content  # the legend says what is drawn
    finally:
        server.stop()


# --- the recorder's plain ring and box pads (geometry.Scene) ---------------------------
@pytest.fixture(scope="module")
def scene() -> geo.Scene:
    return geo.build_scene(Params())


def test_disc_is_watertight_with_the_papers_dimensions(scene: geo.Scene) -> None:
    mesh = trimesh.Trimesh(scene.disc.vertices, scene.disc.faces, process=False)
    assert mesh.is_watertight and mesh.is_winding_consistent
    r, w, h = scene.disc.radius, scene.disc.width, scene.disc.thickness
    assert r == pytest.approx(1.0 / (2 * np.pi)) and w == pytest.approx(8e-4 / 0.016) and h == 0.016
    assert mesh.volume == pytest.approx(2 * np.pi * r * w * h, rel=2e-3)


def test_deformation_changes_only_z_and_keeps_the_vertex_count(scene: geo.Scene) -> None:
    w = geo.mode_deflection(scene.disc.theta, 3e-4)
    flat = geo.disc_vertices(scene, np.zeros_like(w), 0.0, 2000.0)
    bent = geo.disc_vertices(scene, w, 0.0, 2000.0)
    assert bent.shape == flat.shape == scene.disc.vertices.shape
    assert np.array_equal(bent[:, :2], flat[:, :2])
    dz = bent[:, 2] - flat[:, 2]
    assert np.allclose(dz, w[scene.disc.column] * scene.h * 2000.0, atol=1e-7)
    assert np.abs(dz).max() > 0


def test_rotation_turns_the_disc_about_z(scene: geo.Scene) -> None:
    w = np.zeros(len(scene.disc.theta))
    a = geo.disc_vertices(scene, w, 0.0, 1.0)
    b = geo.disc_vertices(scene, w, float(geo.disc_angle(0.25, 1.0)), 1.0)  # a quarter turn
    assert np.allclose(b[:, 0], a[:, 1], atol=1e-6) and np.allclose(b[:, 1], -a[:, 0], atol=1e-6)
    assert np.array_equal(a[:, 2], b[:, 2])


def test_pads_grip_the_disc_from_both_sides(scene: geo.Scene) -> None:
    up = geo.pad_vertices(scene, 0, 0.0, scene.y_static[0], 0.0, 0.0, 2000.0)
    lo = geo.pad_vertices(scene, 1, 0.0, scene.y_static[1], 0.0, 0.0, 2000.0)
    h = scene.disc.thickness
    assert up[:, 2].min() == pytest.approx(h / 2, abs=1e-6)  # resting on the top face
    assert lo[:, 2].max() == pytest.approx(-h / 2, abs=1e-6)  # against the bottom face
    r = scene.disc.radius
    assert up[:, 0].mean() == pytest.approx(r, abs=1e-6)  # over the ring, at world angle 0
    moved = geo.pad_vertices(scene, 0, 0.02, scene.y_static[0], 0.0, 0.0, 2000.0)
    # x slides it along the disc's direction of motion, which is -y at the contact (app/geometry.py)
    assert np.allclose(moved[:, 1] - up[:, 1], -0.02 * scene.length, atol=1e-6)
    mesh = trimesh.Trimesh(up, scene.pad.faces, process=False)
    assert mesh.is_watertight and mesh.volume == pytest.approx(0.1 * 0.05 * 0.01, rel=1e-6)
