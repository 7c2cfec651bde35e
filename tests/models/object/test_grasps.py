"""Grasps on a reconstructed shell: antipodal on a box's opposite faces, collision-free."""

import numpy as np
import pytest
import trimesh
from scipy.optimize import linprog
from scipy.spatial import cKDTree

from p2p_data.camera import Intrinsics, look_at
from p2p_data.geometry import OrientedBox, invert_transform, make_transform, rotation_angle_deg
from p2p_data.sim.gripper import MAX_OPENING
from p2p_models.object.grasps import (
    GraspConfig,
    _boxes,
    _boxes_overlap,
    _collides,
    _Hull,
    _points_in_box,
    sample_grasps,
    thinned,
)
from p2p_models.object.shell import render_shell

HALF = np.array([0.03, 0.02, 0.05])  # a 6 x 4 x 10 cm box standing on the floor
T_BOX = make_transform(translation=(0.1, 0.0, HALF[2]))
INTR = Intrinsics.from_fov(160, 120, 55.0)
CAM = look_at((0.1, -0.15, 0.37), (0.1, 0.0, 0.05))


@pytest.fixture(scope="module")
def grasps():
    mesh = trimesh.creation.box(2 * HALF).apply_transform(T_BOX)
    shell = render_shell(mesh, INTR, CAM)
    return sample_grasps(shell, 0.0, np.random.default_rng(0), GraspConfig(k=24))


def test_box_grasps_close_on_opposite_faces_with_antipodal_normals(grasps):
    assert len(grasps) >= 10
    for g in grasps:
        local = invert_transform(T_BOX) @ g.T_world_G
        y = local[:3, 1]
        axis = int(np.argmax(np.abs(y)))
        assert axis in (0, 1), "no finger can go under a box standing on the floor"
        assert abs(y[axis]) > np.cos(np.radians(10))  # closing along a face normal
        assert g.width == pytest.approx(2 * HALF[axis], abs=0.004)
        contacts = (g.contacts - T_BOX[:3, 3]) @ T_BOX[:3, :3]
        # each contact on a face, the two faces opposite, the TCP between them
        assert np.allclose(np.abs(contacts[:, axis]), HALF[axis], atol=0.004)
        assert contacts[0, axis] * contacts[1, axis] < 0
        assert np.all(np.abs(contacts) <= HALF + 0.004)
        mid = contacts.mean(axis=0)
        offset = local[:3, 3] - mid
        assert np.linalg.norm(offset - (offset @ local[:3, 2]) * local[:3, 2]) < 1e-6


def test_grasps_clear_the_floor_and_fit_the_gripper(grasps):
    for g in grasps:
        assert g.width <= MAX_OPENING
        # the fingertips (10 mm past the TCP along z) stay above the floor
        tips = g.T_world_G[:3, 3] + 0.010 * g.T_world_G[:3, 2]
        assert tips[2] > 0.0


def test_grasps_are_diverse_and_best_first(grasps):
    scores = [g.score for g in grasps]
    assert scores == sorted(scores, reverse=True) and 0 < scores[-1] <= scores[0] <= 1
    for i, a in enumerate(grasps):
        for b in grasps[:i]:
            far = np.linalg.norm(a.T_world_G[:3, 3] - b.T_world_G[:3, 3]) >= 0.01
            turned = rotation_angle_deg(a.T_world_G[:3, :3], b.T_world_G[:3, :3]) >= 20
            assert far or turned


def test_a_box_wider_than_the_opening_has_no_grasp():
    wide = trimesh.creation.box((0.12, 0.12, 0.03)).apply_transform(
        make_transform(translation=(0.1, 0.0, 0.015)))
    shell = render_shell(wide, INTR, CAM)
    assert sample_grasps(shell, 0.0, np.random.default_rng(0)) == []


def test_an_upright_cone_is_grasped_across_its_sides():
    """A cone's sides face 24 degrees up here (radius 24 mm, height 54 mm), so the line
    along a side point's inward normal runs down into the base: without the other closing
    directions of its friction cone there is no pair above the base, and the gripper's
    fingers cannot close at the base on the floor (a 47 x 47 x 54 mm cone of the shelf's
    training set had no grasp at all)."""
    cone = trimesh.creation.cone(radius=0.024, height=0.054).apply_transform(
        make_transform(translation=(0.1, 0.0, 0.0)))
    shell = render_shell(cone, INTR, CAM)
    assert sample_grasps(shell, 0.0, np.random.default_rng(0), GraspConfig(axes=1)) == []
    grasps = sample_grasps(shell, 0.0, np.random.default_rng(0))
    assert len(grasps) >= 5
    for g in grasps:
        c = g.contacts
        assert abs(g.T_world_G[2, 1]) < np.sin(np.radians(30))  # closing nearly level
        assert (c[:, 2] > 0.005).all() and (c[:, 2] < 0.05).all()  # on the sides
        r = np.linalg.norm(c[:, :2] - [0.1, 0.0], axis=1)  # on the surface: r = R (1 - z/h)
        assert np.allclose(r, 0.024 * (1 - c[:, 2] / 0.054), atol=0.004)


def _overlap_by_lp(T: np.ndarray, half: np.ndarray, box: OrientedBox) -> bool:
    """Two boxes meet where one point satisfies both's face inequalities (a linear
    programme: an independent, exact answer)."""
    rows, rhs = [], []
    for T_b, h in ((T, half), (box.T_world_box, box.half_extents)):
        for k in range(3):
            n = T_b[:3, k]
            c = n @ T_b[:3, 3]
            rows += [n, -n]
            rhs += [c + h[k], -(c - h[k])]
    res = linprog(np.zeros(3), A_ub=np.array(rows), b_ub=np.array(rhs), bounds=[(None, None)] * 3)
    return res.status == 0


def test_boxes_overlap_is_exact_for_two_boxes():
    """Against a linear programme on 400 random bars about a box's edges and corners (the
    face axes alone would call a skew bar just past an edge a hit)."""
    rng = np.random.default_rng(0)
    box = OrientedBox(make_transform(trimesh.transformations.random_rotation_matrix(
        rng.random(3))[:3, :3], (0.1, -0.2, 0.3)), np.array([0.1, 0.06, 0.04]))
    got, want = [], []
    for _ in range(400):
        R = trimesh.transformations.random_rotation_matrix(rng.random(3))[:3, :3]
        corner = box.corners()[rng.integers(8)]
        T = make_transform(R, corner + rng.normal(0, 0.02, 3))
        half = np.array([0.05, 0.004, 0.004]) * rng.uniform(0.5, 1.5, 3)
        got.append(bool(_boxes_overlap(T[None], -half, half, box)[0]))
        want.append(_overlap_by_lp(T, half, box))
    assert got == want
    assert 50 < sum(want) < 350  # both answers are exercised


def _collides_one(T, width_open, hull, support_z, cfg, support):
    """The documented test for one pose, box by box (:func:`_boxes`): a box meets the hull
    unless the hull's vertices lie beyond one of its faces, or all 8 corners beyond one of
    the hull's face planes; it meets the support as in :func:`_collides`."""
    unit = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    local = (hull.vertices - T[:3, 3]) @ T[:3, :3]
    for lo, hi in _boxes(width_open, cfg.approach):
        corners = ((lo + hi) / 2 + unit * (hi - lo) / 2) @ T[:3, :3].T + T[:3, 3]
        beyond_box = np.any(local.max(axis=0) < lo) or np.any(local.min(axis=0) > hi)
        beyond_face = np.any(np.all(corners @ hull.planes[:, :3].T + hull.planes[:, 3] > 0,
                                    axis=0))
        if not beyond_box and not beyond_face:
            return True
        if support is not None and _boxes_overlap(T[None], lo, hi, support)[0]:
            return True
        if support is None and corners[:, 2].min() < support_z + cfg.table_clearance:
            return True
    return False


def test_the_fully_open_jaws_of_a_tilted_grasp_are_checked_against_the_table():
    """A top grasp closing 30 degrees off level, set so that with the jaws open to a 30 mm
    width plus clearance (46 mm) the lower finger is 8 mm over the table: fully open
    (85 mm), as the simulator approaches, the same finger reaches below it."""
    from p2p_data.sim.gripper import FINGER_HALF, FINGER_Z
    tilt = np.radians(30)
    y = np.array([np.cos(tilt), 0.0, -np.sin(tilt)])  # the +y finger is the lower one
    z = np.array([0.0, 0.0, -1.0]) - (-np.sin(tilt)) * y  # down, square to y
    z /= np.linalg.norm(z)
    R = np.stack([np.cross(y, z), y, z], axis=1)
    unit = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T

    def lowest(opening):
        c = np.array([0.0, opening / 2 + FINGER_HALF[1], FINGER_Z]) + unit * FINGER_HALF
        return (c @ R.T)[:, 2].min()

    T = make_transform(R, (0.0, 0.0, 0.008 - lowest(0.046)))
    assert lowest(MAX_OPENING) + T[2, 3] < 0.0  # the case in point: into the table
    far = _Hull.of(np.random.default_rng(0).normal(size=(50, 3)) * 0.001 + 5.0, 0.0)
    cfg = GraspConfig()
    assert _collides(T[None], 0.046, far, 0.0, cfg)[0]
    T_high = T.copy()
    T_high[2, 3] += -lowest(MAX_OPENING) - T[2, 3] + 0.02  # fully open 2 cm over the table
    assert not _collides(T_high[None], 0.046, far, 0.0, cfg)[0]


@pytest.mark.parametrize("with_support", [True, False])
def test_batched_collision_check_equals_the_pose_by_pose_one(with_support):
    """300 poses about a random convex cloud resting on a support: the batched check (support
    first, the hull tests only where still open) gives the pose-by-pose answer."""
    rng = np.random.default_rng(1)
    cloud = rng.normal(size=(300, 3)) * [0.03, 0.02, 0.025] + [0.0, 0.0, 0.03]
    hull, cfg = _Hull.of(cloud, 0.002), GraspConfig()
    support = OrientedBox(make_transform(translation=(0.0, 0.0, -0.02)),
                          np.array([0.15, 0.15, 0.02])) if with_support else None
    lift = np.array([0.0, 0.0, 0.04])
    T = np.stack([make_transform(trimesh.transformations.random_rotation_matrix(
        rng.random(3))[:3, :3], rng.normal(0, 0.15, 3) + lift) for _ in range(300)])
    got = _collides(T, 0.06, hull, 0.0, cfg, support)
    want = [_collides_one(x, 0.06, hull, 0.0, cfg, support) for x in T]
    assert got.tolist() == want
    assert 30 < sum(want) < 270  # both answers are exercised


def test_a_slab_over_the_supports_edge_is_grasped_under_its_rim():
    """12 x 12 x 3 cm: no pair across it fits the jaws, so only a finger under it will do,
    where it overhangs the support's edge (x > 0.12); on a support without end, none."""
    slab = trimesh.creation.box((0.12, 0.12, 0.03)).apply_transform(
        make_transform(translation=(0.1, 0.0, 0.015)))
    support = OrientedBox(make_transform(translation=(-0.04, 0.0, -0.15)),
                          np.array([0.16, 0.3, 0.15]))  # top at z = 0, edge at x = 0.12
    shell = render_shell(slab, INTR, CAM)
    assert sample_grasps(shell, 0.0, np.random.default_rng(0)) == []
    grasps = sample_grasps(shell, 0.0, np.random.default_rng(0), support=support)
    assert len(grasps) >= 3
    cfg = GraspConfig()
    for g in grasps:
        assert abs(g.T_world_G[2, 1]) > np.cos(np.radians(25))  # closing across the slab
        assert g.contacts[:, 0].min() > 0.12  # on the overhang
        grown = OrientedBox(support.T_world_box, support.half_extents + cfg.table_clearance)
        w_open = min(MAX_OPENING, g.width + 2 * cfg.clearance)
        assert not any(_boxes_overlap(g.T_world_G[None], lo, hi, grown)[0]
                       for lo, hi in _boxes(w_open, cfg.approach))


def test_shell_grasps_lift_objects_in_the_simulator():
    from p2p_bench.micro.grasps import GraspBenchConfig, run_grasp_bench

    rows = run_grasp_bench(GraspBenchConfig(objects=3, per_object=2), progress=False)
    for r in rows:
        assert r.trials >= 2, r
        assert r.lifted >= 0.75 * r.trials, r  # the full benchmark measures >= 90 %


def test_approaches_at_the_asked_tilts_point_that_far_below_the_horizontal():
    """A closing axis 8 degrees off level: after the 12 evenly spaced approaches, two per asked
    tilt, square to it and that far below the horizontal, right-handed; a near-vertical
    axis leaves none."""
    from p2p_models.object.grasps import _frames
    t = np.radians(8.0)
    y = np.array([np.cos(t) * 0.6, np.cos(t) * 0.8, np.sin(t)])
    frames = _frames(y, 12, (0.0, 20.0, 35.0))
    assert len(frames) == 12 + 6
    for R, tilt in zip(frames[12:], (0.0, 0.0, 20.0, 20.0, 35.0, 35.0), strict=True):
        assert np.allclose(R.T @ R, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
        assert np.allclose(R[:, 1], y)
        assert np.degrees(np.arcsin(-R[2, 2])) == pytest.approx(tilt, abs=1e-9)
    assert not np.allclose(frames[14][:, 2], frames[15][:, 2])  # either side of the axis
    assert len(_frames(np.array([0.0, 0.1, 0.995]), 12, (20.0,))) == 12


def test_the_sampler_approaches_at_the_asked_tilts():
    """Only grasps approaching 25 degrees below the horizontal admitted: approaches every 30
    degrees give none; asked for that tilt, the sampler finds them, all at it."""
    mesh = trimesh.creation.box(2 * HALF).apply_transform(T_BOX)
    shell = render_shell(mesh, INTR, CAM)

    def at_25(g):
        return abs(np.degrees(np.arcsin(-g.T_world_G[2, 2])) - 25.0) < 1e-6

    plain = GraspConfig(k=8)
    assert sample_grasps(shell, 0.0, np.random.default_rng(0), plain, keep=at_25) == []
    tilted = GraspConfig(k=8, approach_elevations_deg=(25.0,))
    got = sample_grasps(shell, 0.0, np.random.default_rng(0), tilted, keep=at_25)
    assert len(got) >= 2
    with pytest.raises(ValueError, match="approach_elevations_deg"):
        GraspConfig(approach_elevations_deg=(95.0,))


def _blocks_cloud(*blocks):
    """Surface points (every 2 mm) of axis-aligned boxes given as (centre, size), m."""
    pts = []
    for centre, size in blocks:
        box = trimesh.creation.box(size).apply_transform(make_transform(translation=centre))
        pts.append(trimesh.sample.sample_surface_even(box, 4000, radius=0.002, seed=0)[0])
    return np.concatenate(pts)


def test_closing_fingers_checked_against_the_surface_pass_a_hull_face_over_a_gap():
    """A 20 mm bar (y) grasped across from above, and a block 45 mm to its side (x) whose
    convex hull with the bar reaches 25 mm across the +y finger's closing travel (from
    its fully open 42.5 mm in to 18 mm): against the hull the grasp is refused, against the
    points none of which lie in that travel it is admitted; a point put in it is caught."""
    bar = ((0.0, 0.0, 0.015), (0.06, 0.02, 0.03))
    side = ((-0.045, 0.03, 0.015), (0.01, 0.01, 0.03))
    cloud = _blocks_cloud(bar, side)
    hull, cfg = _Hull.of(cloud, 0.001), GraspConfig(hull_margin=0.001)
    R = np.array([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])  # y along y, z down
    assert np.allclose(np.cross(R[:, 1], R[:, 2]), R[:, 0])
    T = make_transform(R, (0.0, 0.0, 0.015))[None]
    w_open = 0.02 + 2 * cfg.clearance
    assert _collides(T, w_open, hull, -1.0, cfg)[0]
    assert not _collides(T, w_open, hull, -1.0, cfg, surface=cloud)[0]
    intruder = _blocks_cloud(((0.0, 0.024, 0.015), (0.004, 0.004, 0.004)))
    blocked = np.concatenate([cloud, intruder])
    assert _collides(T, w_open, _Hull.of(blocked, 0.001), -1.0, cfg, surface=blocked)[0]


def test_points_in_box_matches_the_definition():
    """Random frames and points: a point is in the box [lo, hi] of a frame exactly when its
    coordinates in that frame lie within the corners."""
    rng = np.random.default_rng(3)
    R = np.stack([trimesh.transformations.random_rotation_matrix(rng.random(3))[:3, :3]
                  for _ in range(40)])
    t = rng.normal(0.0, 0.02, (40, 3))
    lo, hi = np.array([-0.011, 0.01, -0.03]), np.array([0.011, 0.05, 0.01])
    points = rng.normal(0.0, 0.04, (60, 3))
    want = [bool(np.any(np.all(((points - t[k]) @ R[k] >= lo)
                               & ((points - t[k]) @ R[k] <= hi), axis=1))) for k in range(40)]
    assert _points_in_box(R, t, lo, hi, points).tolist() == want
    assert 5 < sum(want) < 35  # both answers are exercised


def test_a_closing_check_out_of_its_choices_is_a_config_error():
    with pytest.raises(ValueError, match="closing_check must be hull or surface"):
        GraspConfig(closing_check="mesh")


def test_a_clamp_lying_flat_is_grasped_across_a_bar_only_with_the_surface_check():
    """The YCB-like clamp (a C of 30 mm bars, 24 mm thick) flat on the floor: its convex
    hull is 12 cm across, so closing fingers that must stay off the hull find no grasp;
    tested against the shell's points, they find grasps across its bars, closing level
    (a vertical pinch would put a finger under it), their contacts on the clamp."""
    from dataclasses import replace

    from p2p_data.assets.ycb_like import CATEGORIES

    clamp = CATEGORIES["large_clamp_like"](lambda nominal: nominal)
    clamp.apply_transform(make_transform(trimesh.transformations.rotation_matrix(
        np.pi / 2, [1, 0, 0])[:3, :3]))
    clamp.apply_translation([0.1, 0.0, 0.0] - clamp.bounds.mean(axis=0)
                            + [0.0, 0.0, clamp.extents[2] / 2])
    shell = render_shell(clamp, INTR, look_at((0.1, -0.2, 0.35), (0.1, 0.0, 0.01)))
    cfg = GraspConfig(cone_scale=1.0, hull_margin=0.001, table_clearance=0.001,
                      rotations=36, k=72, min_angle_deg=8.0)
    assert sample_grasps(shell, 0.0, np.random.default_rng(0), cfg) == []
    got = sample_grasps(shell, 0.0, np.random.default_rng(0),
                        replace(cfg, closing_check="surface"))
    assert len(got) >= 5
    surface = cKDTree(trimesh.sample.sample_surface_even(clamp, 20000, seed=0)[0])
    for g in got:
        assert abs(g.T_world_G[2, 1]) < 0.5  # the closing axis within 30 degrees of level
        assert surface.query(g.contacts)[0].max() < 0.004


def test_thinned_keeps_one_point_a_cube():
    pts = np.array([[0.0001, 0, 0], [0.0004, 0, 0], [0.0012, 0, 0], [0.0001, 0.0011, 0]])
    assert thinned(pts, 0.001).tolist() == [pts[0].tolist(), pts[2].tolist(), pts[3].tolist()]
