"""Transforms, quaternions, Euler angles and rotation sampling against known answers."""

import math

import numpy as np
import pybullet
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from p2p_data import geometry as g

finite = st.floats(-10.0, 10.0, allow_nan=False)
quats = st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(
    lambda q: np.linalg.norm(q) > 0.1)
vec3 = st.lists(finite, min_size=3, max_size=3)
angles = st.lists(st.floats(-math.pi, math.pi), min_size=3, max_size=3)


def _same_up_to_sign(a, b, atol=1e-7):
    a, b = np.asarray(a) / np.linalg.norm(a), np.asarray(b) / np.linalg.norm(b)
    return min(np.abs(a - b).max(), np.abs(a + b).max()) < atol


@given(quats)
def test_quaternion_matrix_round_trip(q):
    R = g.quat_to_matrix(q)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
    assert np.linalg.det(R) == pytest.approx(1.0)
    back = g.matrix_to_quat(R)
    assert back[3] >= 0
    assert _same_up_to_sign(back, q)  # q and -q are the same rotation


@given(vec3, quats)
def test_pose_matrix_round_trip_and_inverse(p, q):
    T = g.pose_to_matrix(p, q)
    pos, quat = g.matrix_to_pose(T)
    np.testing.assert_allclose(pos, p, atol=1e-9)
    np.testing.assert_allclose(g.quat_to_matrix(quat), T[:3, :3], atol=1e-9)
    np.testing.assert_allclose(g.invert_transform(T) @ T, np.eye(4), atol=1e-9)
    np.testing.assert_allclose(g.invert_transform(T), np.linalg.inv(T), atol=1e-9)


@given(vec3, quats, vec3, quats)
@settings(max_examples=50)
def test_composition_maps_points_like_chained_transforms(p1, q1, p2, q2):
    T_ab, T_bc = g.pose_to_matrix(p1, q1), g.pose_to_matrix(p2, q2)
    pts = np.array([[0.1, -0.2, 0.3], [1.0, 2.0, -3.0]])
    chained = g.transform_points(T_ab, g.transform_points(T_bc, pts))
    np.testing.assert_allclose(g.transform_points(T_ab @ T_bc, pts), chained, atol=1e-9)


@given(angles)
def test_euler_convention_is_pybullets(euler):
    ours = g.euler_to_matrix(euler)
    theirs = np.array(pybullet.getMatrixFromQuaternion(pybullet.getQuaternionFromEuler(euler)))
    np.testing.assert_allclose(ours, theirs.reshape(3, 3), atol=1e-9)
    # pybullet's quaternion (xyzw) is ours
    np.testing.assert_allclose(g.quat_to_matrix(pybullet.getQuaternionFromEuler(euler)), ours,
                               atol=1e-9)


def test_euler_is_extrinsic_xyz():
    roll, pitch, yaw = 0.3, -0.4, 1.1
    Rx = np.array([[1, 0, 0], [0, math.cos(roll), -math.sin(roll)],
                   [0, math.sin(roll), math.cos(roll)]])
    Ry = np.array([[math.cos(pitch), 0, math.sin(pitch)], [0, 1, 0],
                   [-math.sin(pitch), 0, math.cos(pitch)]])
    Rz = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0],
                   [0, 0, 1]])
    np.testing.assert_allclose(g.euler_to_matrix([roll, pitch, yaw]), Rz @ Ry @ Rx, atol=1e-12)
    np.testing.assert_allclose(g.matrix_to_euler(Rz @ Ry @ Rx), [roll, pitch, yaw], atol=1e-12)


def test_rotation_angle_known_values():
    half_turn = g.euler_to_matrix([math.pi, 0, 0])
    assert g.rotation_angle_rad(np.eye(3), g.euler_to_matrix([0, 0, 0.7])) == pytest.approx(0.7)
    assert g.rotation_angle_rad(np.eye(3), half_turn) == pytest.approx(math.pi)
    assert g.rotation_angle_deg(np.eye(3), half_turn) == pytest.approx(180.0)


def test_random_rotation_is_haar_uniform():
    rng = np.random.default_rng(0)
    R = g.random_rotation(rng, 20000)
    np.testing.assert_allclose(np.einsum("nij,nkj->nik", R, R), np.broadcast_to(np.eye(3),
                               R.shape), atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-9)
    # Haar measure: E[R] = 0, and the rotation angle has density (1 - cos t) / pi on [0, pi],
    # whose mean is pi / 2 + 2 / pi.
    np.testing.assert_allclose(R.mean(axis=0), np.zeros((3, 3)), atol=0.02)
    t = np.arccos(np.clip((np.trace(R, axis1=1, axis2=2) - 1) / 2, -1, 1))
    assert t.mean() == pytest.approx(math.pi / 2 + 2 / math.pi, abs=0.02)


def test_random_rotation_is_seeded():
    a = g.random_rotation(np.random.default_rng(7), 3)
    b = g.random_rotation(np.random.default_rng(7), 3)
    assert np.array_equal(a, b)


def test_sample_in_intervals_is_flat_over_the_union():
    rng = np.random.default_rng(1)
    lo = (-2 * math.pi / 5, -math.pi / 5)
    hi = (math.pi / 5, 2 * math.pi / 5)
    x = np.array([g.sample_in_intervals(rng, [lo, hi]) for _ in range(4000)])
    inside = ((x >= lo[0]) & (x <= lo[1])) | ((x >= hi[0]) & (x <= hi[1]))
    assert inside.all()
    assert (x < 0).mean() == pytest.approx(0.5, abs=0.04)
    # unequal lengths: [0, 1] is chosen three times as often as [2, 2 + 1/3]
    two = [(0.0, 1.0), (2.0, 2.0 + 1 / 3)]
    y = np.array([g.sample_in_intervals(rng, two) for _ in range(4000)])
    assert (y <= 1.0).mean() == pytest.approx(0.75, abs=0.03)


def test_sample_in_intervals_rejects_bad_intervals():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="at least one"):
        g.sample_in_intervals(rng, [])
    with pytest.raises(ValueError, match="lo <= hi"):
        g.sample_in_intervals(rng, [(1.0, 0.0)])
    assert g.sample_in_intervals(rng, [(0.5, 0.5)]) == 0.5


def test_sample_euler_respects_ood_ranges():
    rng = np.random.default_rng(3)
    ood = [(-2 * math.pi / 5, -math.pi / 5), (math.pi / 5, 2 * math.pi / 5)]
    for _ in range(200):
        e = g.sample_euler(rng, ood, ood, [(-math.pi, math.pi)])
        assert math.pi / 5 <= abs(e[0]) <= 2 * math.pi / 5
        assert math.pi / 5 <= abs(e[1]) <= 2 * math.pi / 5
        assert -math.pi <= e[2] <= math.pi


def test_matrix_to_quat_remembered_is_scipys_bit_for_bit():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(3)
    for _ in range(50):
        R = g.random_rotation(rng)
        want = Rotation.from_matrix(R).as_quat(canonical=True)
        assert np.array_equal(g.matrix_to_quat(R), want)
        assert np.array_equal(g.matrix_to_quat(R), want)  # the remembered answer
    out = g.matrix_to_quat(R)
    out[0] = 5.0  # a caller's change does not reach the memory
    assert np.array_equal(g.matrix_to_quat(R), want)
    stack = np.stack([g.random_rotation(rng) for _ in range(3)])
    assert np.array_equal(g.matrix_to_quat(stack),
                          Rotation.from_matrix(stack).as_quat(canonical=True))
