"""Pick-place conversion: the paper's conventions, and pick -> place -> pick round trips."""

import numpy as np
import pytest

from p2p_data.camera import Intrinsics, world_to_pixels
from p2p_data.geometry import make_transform, random_rotation, rotation_angle_rad
from p2p_data.sim.gripper import insertion_rotation
from p2p_models.object.conversion import (
    insert_rotation_from,
    object_rotation,
    pick_from_place,
    pick_rotation_for,
    place_from_pixel,
    tsdf_rotation,
    view_rotation,
)

RNG = np.random.default_rng(0)


def _hemisphere(n):
    d = RNG.normal(size=(n, 3))
    d[:, 2] = -np.abs(d[:, 2])  # insertion directions point down or sideways
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def test_insert_rotation_has_palm_along_a_insert_and_camera_up():
    for d in _hemisphere(300):
        R = insertion_rotation(d)
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0
        assert np.allclose(R[:, 2], d, atol=1e-9)  # palm normal
        x = R[:, 0]  # camera side: the world's up made orthogonal to d
        up = np.array([0.0, 0.0, 1.0]) - d[2] * d
        if np.linalg.norm(up) > 0.02:
            assert np.allclose(x, up / np.linalg.norm(up), atol=1e-9) and x[2] > 0


def test_view_looks_along_d_with_world_up_at_the_top_of_the_image():
    for d in _hemisphere(50):
        R = view_rotation(d)
        assert np.allclose(R[:, 2], d)
        assert R[2, 1] <= 1e-9  # image +y (down) never points up in the world
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0


def test_object_rotation_is_the_papers_and_inverts():
    R_pick, d = random_rotation(RNG), _hemisphere(1)[0]
    R_insert = insertion_rotation(d)
    R_obj = object_rotation(R_pick, R_insert)
    assert np.allclose(R_obj, np.linalg.inv(R_pick) @ R_insert)
    assert np.allclose(insert_rotation_from(R_pick, R_obj), R_insert)


def test_tsdf_rotation_depends_on_the_grasp_only():
    R_pick, R_world_C = random_rotation(RNG), random_rotation(RNG)
    for d in _hemisphere(20):
        R_insert, R_V = insertion_rotation(d), view_rotation(d)
        general = R_V.T @ (R_insert @ R_pick.T) @ R_world_C  # object turned, seen from V
        assert np.allclose(general, tsdf_rotation(R_pick, R_world_C), atol=1e-9)


@pytest.mark.parametrize("trial", range(20))
def test_pick_place_pick_round_trip(trial):
    rng = np.random.default_rng(trial)
    intr = Intrinsics.from_fov(160, 120, 60.0)
    d = _hemisphere(1)[0]
    T_world_V = make_transform(view_rotation(d), rng.uniform(-0.5, 0.5, 3))
    T_world_O0 = make_transform(random_rotation(rng), rng.uniform(-0.5, 0.5, 3))
    T_pick = T_world_O0 @ make_transform(random_rotation(rng), rng.uniform(-0.03, 0.03, 3))
    points_O = rng.uniform(-0.05, 0.05, (200, 3))
    uv, depth = rng.uniform([0, 0], [159, 119]), rng.uniform(0.3, 1.0)
    T_place, T_world_O = place_from_pixel(uv, depth, intr, T_world_V, T_pick, T_world_O0,
                                          points_O, clearance=0.005)
    assert np.allclose(T_place[:3, :3], insertion_rotation(d), atol=1e-9)
    back = pick_from_place(T_world_O, T_place, T_world_O0)
    assert np.allclose(back, T_pick, atol=1e-9)
    R_pick = pick_rotation_for(T_world_O[:3, :3], T_world_O0[:3, :3], d)
    assert rotation_angle_rad(R_pick, T_pick[:3, :3]) < 1e-6
    # the insertion ends at the pixel's scene point: the object's foremost point along d is
    # 5 mm short of it, and the volume centre lies on the line through it along d
    placed = points_O @ T_world_O[:3, :3].T + T_world_O[:3, 3]
    ahead = (placed @ d).max()
    hit = T_world_O[:3, 3] + (ahead - T_world_O[:3, 3] @ d + 0.005) * d
    px, z = world_to_pixels(hit[None], intr, T_world_V)
    assert np.allclose(px[0], uv, atol=1e-6) and z[0] == pytest.approx(depth)


def test_placing_straight_down_rests_the_object_above_the_surface():
    intr = Intrinsics.from_fov(160, 120, 60.0)
    d = np.array([0.0, 0.0, -1.0])
    T_world_V = make_transform(view_rotation(d), (0.0, 0.0, 1.0))
    T_world_O0 = make_transform(translation=(0.3, 0.0, 0.05))
    points_O = np.array([[0.0, 0.0, -0.04], [0.02, 0.0, 0.04]])
    _, T_world_O = place_from_pixel((intr.cx, intr.cy), 1.0, intr, T_world_V, T_world_O0,
                                    T_world_O0, points_O, clearance=0.005)
    # the ray through the centre pixel hits z = 0 at the origin; the lowest point is 5 mm up
    assert np.allclose(T_world_O[:3, 3], (0.0, 0.0, 0.045), atol=1e-9)
