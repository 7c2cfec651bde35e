"""Frames, units and conventions of the whole project, written down once.

Units
    Lengths in metres, angles in radians (a name ending in ``_deg`` says otherwise), mass in kg,
    time in seconds.

World frame
    Right-handed, +Z up (against gravity), the floor or table top at z = 0. Each task states
    where its furniture stands in this frame.

Rotations and poses
    * Quaternions are ``(x, y, z, w)``, scalar last, as pybullet and scipy use them.
    * Euler angles are pybullet's: ``(roll, pitch, yaw) = (theta_x, theta_y, theta_z)`` applied
      about the fixed world axes X, then Y, then Z, so ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``
      (scipy's extrinsic ``"xyz"``).
    * A pose is a 4x4 homogeneous transform ``T_a_b`` (float64): the pose of frame b in frame a.
      It maps points written in b to a: ``p_a = T_a_b @ p_b``; ``T_a_c = T_a_b @ T_b_c``.
      ``T_world_cam`` is a camera's pose (camera-to-world).
    * Point arrays are ``(N, 3)``; images are ``(H, W)`` or ``(H, W, C)``, row 0 at the top.

Camera frames
    * Our camera frame is OpenCV's: +x right in the image, +y down, +z forward along the optical
      axis. Intrinsics ``K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` in pixels.
    * Pixel ``(u, v)`` is column u, row v; the centre of the pixel in row v, column u lies at
      the continuous image coordinates ``(u, v)`` (the OpenCV convention), so an image spans
      ``[-0.5, W - 0.5] x [-0.5, H - 0.5]`` and a centred principal point is
      ``((W - 1) / 2, (H - 1) / 2)``. A pixel index ``(row, col) = (v, u)``.
    * A world point ``p`` projects to ``(u, v) = (fx x / z + cx, fy y / z + cy)`` with
      ``(x, y, z) = T_cam_world @ p``.
    * Depth images hold metric z-depth (distance along the optical axis, not along the ray),
      float32 metres; 0 means "no surface" (background beyond the far plane).
    * pybullet (OpenGL) cameras use +x right, +y up, -z forward; ``p2p_data.camera`` converts
      between the two, and between OpenGL projection matrices and intrinsics.

Rotation sampling
    ``random_rotation`` is uniform (Haar) on SO(3). ``sample_euler`` draws each Euler angle
    uniformly from a union of intervals (as the block-insertion ranges are written).

Randomness
    Every function that draws takes an explicit ``numpy.random.Generator``; nothing here reads
    or seeds a global random state.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.spatial.transform import Rotation

Interval = tuple[float, float]


def make_transform(rotation: np.ndarray | None = None, translation: Sequence[float] | None = None
                   ) -> np.ndarray:
    """A 4x4 transform from a 3x3 rotation matrix (default identity) and a translation (m)."""
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = np.asarray(rotation, dtype=float)
    if translation is not None:
        T[:3, 3] = np.asarray(translation, dtype=float)
    return T


def box_between(lo: Sequence[float], hi: Sequence[float]
                ) -> tuple[tuple[float, float, float], np.ndarray]:
    """The axis-aligned box spanning corners ``lo`` to ``hi`` (m): ``(half_extents, T)``."""
    lo_a, hi_a = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    half = (hi_a - lo_a) / 2
    return (float(half[0]), float(half[1]), float(half[2])), make_transform(
        translation=(lo_a + hi_a) / 2)


def invert_transform(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform (or a ``(..., 4, 4)`` stack), using R^T, not ``inv``."""
    T = np.asarray(T, dtype=float)
    R = T[..., :3, :3]
    t = T[..., :3, 3]
    out = np.zeros_like(T)
    Rt = np.swapaxes(R, -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, t)
    out[..., 3, 3] = 1.0
    return out


def transform_points(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 4x4 transform to ``(N, 3)`` points; returns ``(N, 3)``."""
    points = np.asarray(points, dtype=float)
    return points @ T[:3, :3].T + T[:3, 3]


def quat_to_matrix(quat_xyzw: Sequence[float]) -> np.ndarray:
    """3x3 rotation matrix of an ``(x, y, z, w)`` quaternion (normalised first)."""
    return Rotation.from_quat(np.asarray(quat_xyzw, dtype=float)).as_matrix()


def matrix_to_quat(rotation: np.ndarray) -> np.ndarray:
    """``(x, y, z, w)`` quaternion of a 3x3 rotation matrix, with w >= 0 (an (N, 3, 3)
    stack gives (N, 4))."""
    R = np.ascontiguousarray(rotation, dtype=float)
    if R.shape != (3, 3):
        return Rotation.from_matrix(R).as_quat(canonical=True)
    return np.array(_quat_of(R.tobytes()))


@lru_cache(maxsize=256)
def _quat_of(matrix_bytes: bytes) -> tuple[float, float, float, float]:
    """scipy's conversion of one 3x3 matrix, remembered: a gripper's palm and fingers share
    their rotation, and every teleport of the gripper converts it once per part (about 30%
    of a shelf scene's build time before)."""
    R = np.frombuffer(matrix_bytes, dtype=float).reshape(3, 3)
    return tuple(Rotation.from_matrix(R).as_quat(canonical=True).tolist())


def pose_to_matrix(position: Sequence[float], quat_xyzw: Sequence[float]) -> np.ndarray:
    """4x4 transform from a position (m) and an ``(x, y, z, w)`` quaternion (pybullet's pose)."""
    return make_transform(quat_to_matrix(quat_xyzw), position)


def matrix_to_pose(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position (m) and ``(x, y, z, w)`` quaternion (w >= 0) of a 4x4 transform."""
    T = np.asarray(T, dtype=float)
    return T[:3, 3].copy(), matrix_to_quat(T[:3, :3])


def euler_to_matrix(euler_xyz: Sequence[float]) -> np.ndarray:
    """3x3 rotation of pybullet Euler angles ``(roll, pitch, yaw)``: ``Rz @ Ry @ Rx``."""
    return Rotation.from_euler("xyz", np.asarray(euler_xyz, dtype=float)).as_matrix()


def matrix_to_euler(rotation: np.ndarray) -> np.ndarray:
    """pybullet Euler angles ``(roll, pitch, yaw)`` of a 3x3 rotation matrix."""
    return Rotation.from_matrix(np.asarray(rotation, dtype=float)).as_euler("xyz")


def rotation_angle_rad(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Geodesic angle (radians, in [0, pi]) between two 3x3 rotations."""
    cos = (np.trace(np.asarray(R_a).T @ np.asarray(R_b)) - 1.0) / 2.0
    return float(np.arccos(np.clip(cos, -1.0, 1.0)))


def rotation_angle_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Geodesic angle (degrees, in [0, 180]) between two 3x3 rotations."""
    return float(np.degrees(rotation_angle_rad(R_a, R_b)))


def random_rotation(rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    """Uniform (Haar) random rotation(s): ``(3, 3)``, or ``(n, 3, 3)`` when n is given."""
    return Rotation.random(n, rng=rng).as_matrix()


def sample_in_intervals(rng: np.random.Generator, intervals: Sequence[Interval]) -> float:
    """One value uniform over a union of disjoint closed intervals ``[(lo, hi), ...]``.

    Each interval is chosen with probability proportional to its length, so the density is
    flat over the union. Zero-length intervals are allowed when all are zero-length (a point).
    """
    spans = np.array([(float(lo), float(hi)) for lo, hi in intervals])
    if spans.size == 0:
        raise ValueError("sample_in_intervals needs at least one (lo, hi) interval")
    if np.any(spans[:, 1] < spans[:, 0]):
        raise ValueError(f"every interval needs lo <= hi, got {spans.tolist()}")
    lengths = spans[:, 1] - spans[:, 0]
    total = lengths.sum()
    probs = lengths / total if total > 0 else np.full(len(spans), 1.0 / len(spans))
    k = rng.choice(len(spans), p=probs)
    return float(rng.uniform(spans[k, 0], spans[k, 1]))


def sample_euler(rng: np.random.Generator, x: Sequence[Interval], y: Sequence[Interval],
                 z: Sequence[Interval]) -> np.ndarray:
    """pybullet Euler angles ``(roll, pitch, yaw)``, each uniform over its union of intervals."""
    return np.array([sample_in_intervals(rng, axis) for axis in (x, y, z)])


@dataclass(frozen=True, eq=False)
class OrientedBox:
    """A box of ``half_extents`` (m) whose centre and axes are the frame ``T_world_box``."""

    T_world_box: np.ndarray
    half_extents: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "T_world_box", np.asarray(self.T_world_box, dtype=float))
        object.__setattr__(self, "half_extents", np.asarray(self.half_extents, dtype=float))
        if self.T_world_box.shape != (4, 4) or self.half_extents.shape != (3,):
            raise ValueError("OrientedBox needs a 4x4 pose and 3 half extents")
        if np.any(self.half_extents <= 0):
            raise ValueError(f"half extents must be positive, got {self.half_extents}")

    def contains(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """``(N,)`` bool: which ``(N, 3)`` world points lie inside, shrunk by ``margin`` (m)."""
        local = transform_points(invert_transform(self.T_world_box), np.atleast_2d(points))
        return np.all(np.abs(local) <= self.half_extents - margin, axis=1)

    def corners(self) -> np.ndarray:
        """``(8, 3)`` world corners, in the order of the sign pattern of (x, y, z)."""
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return transform_points(self.T_world_box, signs * self.half_extents)

    def to_dict(self) -> dict[str, list]:
        return {"T_world_box": self.T_world_box.tolist(),
                "half_extents": self.half_extents.tolist()}
