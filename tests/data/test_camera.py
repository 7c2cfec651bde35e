"""Pinhole intrinsics, look-at, OpenGL conversions and (un)projection against known answers."""

import math

import numpy as np
import pybullet
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from p2p_data import camera as c
from p2p_data.errors import ConfigError
from p2p_data.geometry import euler_to_matrix, make_transform


def test_from_fov_known_focal_length():
    intr = c.Intrinsics.from_fov(160, 120, 60.0)
    assert intr.fx == pytest.approx(60.0 / math.tan(math.radians(30.0)))
    assert (intr.cx, intr.cy) == (79.5, 59.5)
    np.testing.assert_allclose(intr.K, [[intr.fx, 0, 79.5], [0, intr.fy, 59.5], [0, 0, 1]])


def test_intrinsics_validation():
    with pytest.raises(ValueError, match="image size"):
        c.Intrinsics(0, 10, 1, 1, 0, 0)
    with pytest.raises(ValueError, match="field of view"):
        c.Intrinsics.from_fov(10, 10, 180.0)
    with pytest.raises(ValueError, match="4x4"):
        c.Camera(c.Intrinsics.from_fov(10, 10, 60), np.eye(3))
    assert issubclass(ConfigError, ValueError)


def test_look_at_points_optical_axis_at_target_with_z_up():
    T = c.look_at([1.0, 0.0, 1.0], [0.0, 0.0, 0.0])
    forward, down = T[:3, 2], T[:3, 1]
    np.testing.assert_allclose(forward, np.array([-1, 0, -1]) / math.sqrt(2), atol=1e-12)
    assert down[2] < 0  # image-down points away from world +Z
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
    intr = c.Intrinsics.from_fov(64, 48, 60)
    uv, z = c.world_to_pixels(np.zeros((1, 3)), intr, T)
    np.testing.assert_allclose(uv[0], [intr.cx, intr.cy], atol=1e-9)
    assert z[0] == pytest.approx(math.sqrt(2))


def test_look_at_parallel_up_is_a_clear_error():
    with pytest.raises(ValueError, match="parallel to up"):
        c.look_at([0, 0, 1], [0, 0, 0])
    T = c.look_at([0, 0, 1], [0, 0, 0], up=(0, 1, 0))
    np.testing.assert_allclose(T[:3, 2], [0, 0, -1], atol=1e-12)


@pytest.mark.parametrize("eye,target,up", [([1, 0.5, 0.8], [0, 0, 0.1], [0, 0, 1]),
                                           ([-0.3, -0.9, 0.4], [0.2, 0.1, 0.0], [0, 0, 1]),
                                           ([0, 0, 1.2], [0, 0, 0], [0, 1, 0])])
def test_view_matrix_matches_pybullet(eye, target, up):
    ours = c.gl_view_matrix(c.look_at(eye, target, up))
    theirs = pybullet.computeViewMatrix(eye, target, up)
    np.testing.assert_allclose(ours, theirs, atol=1e-6)
    np.testing.assert_allclose(c.pose_from_gl_view(theirs), c.look_at(eye, target, up), atol=1e-6)


def test_projection_matrix_matches_pybullet_for_centred_intrinsics():
    intr = c.Intrinsics.from_fov(160, 120, 55.0)
    ours = c.gl_projection_matrix(intr, 0.05, 5.0)
    theirs = pybullet.computeProjectionMatrixFOV(55.0, 160 / 120, 0.05, 5.0)
    np.testing.assert_allclose(ours, theirs, atol=1e-6)


@given(st.integers(8, 640), st.integers(8, 480), st.floats(20, 2000), st.floats(20, 2000),
       st.floats(-50, 50), st.floats(-50, 50), st.sampled_from([(0.5, 0.5), (0.0, 0.0)]))
def test_projection_intrinsics_round_trip(w, h, fx, fy, dx, dy, offset):
    intr = c.Intrinsics(w, h, fx, fy, w / 2 + dx, h / 2 + dy)
    P = c.gl_projection_matrix(intr, 0.1, 4.0, offset)
    back = c.intrinsics_from_gl_projection(P, w, h, offset)
    for name in ("fx", "fy", "cx", "cy"):
        assert getattr(back, name) == pytest.approx(getattr(intr, name), abs=1e-6)
    near, far = c.near_far_from_gl_projection(P)
    assert (near, far) == (pytest.approx(0.1), pytest.approx(4.0))


def test_depth_buffer_to_metric_inverts_opengl_depth():
    near, far = 0.05, 5.0
    z = np.array([0.05, 0.3, 1.0, 4.99])
    # OpenGL window depth of eye-space distance z: d = (1/near - 1/z) / (1/near - 1/far)
    buffer = (1 / near - 1 / z) / (1 / near - 1 / far)
    np.testing.assert_allclose(c.depth_buffer_to_metric(buffer, near, far), z, rtol=1e-6)
    assert c.depth_buffer_to_metric(np.array([1.0]), near, far)[0] == 0.0


@given(st.floats(0.2, 3.0), st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1))
@settings(max_examples=50)
def test_unproject_project_round_trip(z0, roll, pitch, yaw):
    intr = c.Intrinsics(40, 30, 35.0, 37.0, 19.0, 15.5)
    T = make_transform(euler_to_matrix([roll, pitch, yaw]), [0.3, -0.2, 0.5])
    rng = np.random.default_rng(0)
    depth = (z0 + rng.uniform(0, 0.5, size=(30, 40))).astype(np.float32)
    depth[5, 7] = 0.0  # no surface: skipped
    pts, uv = c.depth_to_world_points(depth, intr, T)
    assert len(pts) == 30 * 40 - 1
    back, zz = c.world_to_pixels(pts, intr, T)
    np.testing.assert_allclose(back, uv, atol=1e-6)
    np.testing.assert_allclose(zz, depth[uv[:, 1].astype(int), uv[:, 0].astype(int)], rtol=1e-6)


def test_points_behind_camera_do_not_project():
    intr = c.Intrinsics.from_fov(32, 24, 60)
    uv, z = c.world_to_pixels(np.array([[0.0, 0.0, -1.0]]), intr, np.eye(4))
    assert np.isnan(uv).all() and z[0] < 0


def test_depth_shape_mismatch_is_an_error():
    with pytest.raises(ValueError, match="depth is"):
        c.depth_to_camera_points(np.ones((10, 10)), c.Intrinsics.from_fov(20, 10, 60))
