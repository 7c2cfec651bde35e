"""TransporterNet-SE(3)'s action space on a heightmap: labels, poses, crops and augmentation.

An action is a top-down pick and a 6DoF place (:mod:`p2p_models.baselines.heightmap` grid):

* pick: cell ``(i, j)`` of the gripper's TCP and a yaw bin ``k`` of ``pick_rotations`` over
  180 degrees (the jaws are symmetric); the gripper points straight down,
  ``R_pick = Rz(k * pi / pick_rotations) @ Rx(pi)``, its TCP ``pick_depth`` m below the
  heightmap's surface at the cell;
* place: the object's motion ``M = T_place @ inv(T_pick)``, a rotation about the TCP by
  ``R_M = Rx(roll) @ Ry(pitch) @ Rz(yaw)`` (a turn in the map's plane, then a tilt about the
  world's x and y axes; scipy's intrinsic ``"XYZ"``), then the TCP at cell ``(i', j')`` and
  height ``z``. ``yaw`` is a bin ``r`` of ``rotations`` over 360 degrees (the turn of the
  crop that matches); ``z``, ``roll`` and ``pitch`` are regressed. The tilt is about world
  axes, not the turned object's (as :mod:`p2p_data.geometry`'s Euler angles would be), so it
  is what the heightmap shows of the target whatever the yaw. ``a_insert`` is the place
  pose's palm normal (its +z).

A demonstration's pick that is not top-down is projected to the top-down pick with its yaw
(modulo 180 degrees), and its place is recomputed so the object makes the same motion
``M``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial.transform import Rotation

from p2p_data.geometry import euler_to_matrix, make_transform
from p2p_models.baselines.heightmap import HeightmapConfig

Z_UNIT = 0.01
"""Metres per regression unit of the place height (a 1 cm error costs a Huber loss of 0.5)."""
ANGLE_UNIT = 0.05
"""Radians per regression unit of the place roll and pitch (about 3 degrees)."""


@dataclass(frozen=True)
class ActionLabel:
    """A demonstration's action in the grid: pick cell (2,) and yaw bin; place cell (2,),
    yaw bin, height ``z`` (m, world), ``roll`` and ``pitch`` (rad); the pick's depth below the
    surface ``pick_depth`` (m)."""

    pick_ij: tuple[int, int]
    pick_bin: int
    place_ij: tuple[int, int]
    place_bin: int
    z: float
    roll: float
    pitch: float
    pick_depth: float


def top_down(yaw: float) -> np.ndarray:
    """(3, 3) rotation of a gripper pointing straight down, yawed by ``yaw`` (rad)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])  # Rz(yaw) @ Rx(pi)


def project_pick(T_pick: np.ndarray, T_place: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The top-down pick of the same yaw (mod 180 degrees) and the place that moves the object
    as before (module docstring)."""
    yaw = math.atan2(T_pick[1, 0], T_pick[0, 0]) % math.pi
    T_pick2 = make_transform(top_down(yaw), T_pick[:3, 3])
    return T_pick2, T_place @ np.linalg.inv(T_pick) @ T_pick2


def _inside(ij: np.ndarray, shape: tuple[int, int]) -> bool:
    return bool(0 <= ij[0] < shape[0] and 0 <= ij[1] < shape[1])


def label_of(T_pick: np.ndarray, T_place: np.ndarray, height: np.ndarray, hm: HeightmapConfig,
             pick_rotations: int, rotations: int) -> ActionLabel | None:
    """The label of an action on a heightmap ``height`` (H, W) (m), or None if the pick or
    the place falls outside the map."""
    T_pick, T_place = project_pick(T_pick, T_place)
    pick, place = hm.cell_of(T_pick[:3, 3])[0], hm.cell_of(T_place[:3, 3])[0]
    if not (_inside(pick, hm.shape) and _inside(place, hm.shape)):
        return None
    yaw = math.atan2(T_pick[1, 0], T_pick[0, 0]) % math.pi
    roll, pitch, yaw_m = Rotation.from_matrix(T_place[:3, :3] @ T_pick[:3, :3].T).as_euler(
        "XYZ")
    surface = float(height[pick[0], pick[1]]) + hm.z_range[0]
    return ActionLabel((int(pick[0]), int(pick[1])),
                       round(yaw / (math.pi / pick_rotations)) % pick_rotations,
                       (int(place[0]), int(place[1])),
                       round(yaw_m / (2 * math.pi / rotations)) % rotations,
                       float(T_place[2, 3]), float(roll), float(pitch),
                       surface - float(T_pick[2, 3]))


def poses_of(pick_ij: tuple[int, int], pick_bin: int, place_ij: tuple[int, int],
             place_bin: int, z: float, roll: float, pitch: float, height: np.ndarray,
             hm: HeightmapConfig, pick_rotations: int, rotations: int, pick_depth: float
             ) -> tuple[np.ndarray, np.ndarray]:
    """``(T_pick, T_place)`` (4, 4) of an action in the grid (module docstring)."""
    R_pick = top_down(pick_bin * math.pi / pick_rotations)
    xy = hm.centre_of(pick_ij)[0]
    z_pick = float(height[pick_ij[0], pick_ij[1]]) + hm.z_range[0] - pick_depth
    R_m = Rotation.from_euler("XYZ", (roll, pitch, place_bin * 2 * math.pi / rotations)
                              ).as_matrix()
    T_pick = make_transform(R_pick, (*xy, z_pick))
    return T_pick, make_transform(R_m @ R_pick, (*hm.centre_of(place_ij)[0], z))


def crop_at(image: np.ndarray, ij: tuple[int, int], size: int) -> np.ndarray:
    """(C, size, size) window of ``image`` (C, H, W) whose index ``size // 2`` is cell
    ``ij``; zero outside the image."""
    C, H, W = image.shape
    out = np.zeros((C, size, size), np.float32)
    i0, j0 = ij[0] - size // 2, ij[1] - size // 2
    a, b = max(i0, 0), min(i0 + size, H)
    c, d = max(j0, 0), min(j0 + size, W)
    out[:, a - i0:b - i0, c - j0:d - j0] = image[:, a:b, c:d]
    return out


def se2_transform(hm: HeightmapConfig, angle: float, shift: np.ndarray) -> np.ndarray:
    """(4, 4) world transform: a turn by ``angle`` (rad) about +Z through the map's centre,
    then a shift (2,) (m)."""
    c = np.array([np.mean(hm.x_range), np.mean(hm.y_range), 0.0])
    R = euler_to_matrix((0.0, 0.0, angle))
    return make_transform(R, c - R @ c + np.array([shift[0], shift[1], 0.0]))


def warp_image(image: np.ndarray, hm: HeightmapConfig, T: np.ndarray) -> np.ndarray:
    """(C, H, W) ``image`` moved by the planar world transform ``T`` (4, 4) (nearest cell;
    zero where nothing maps)."""
    rows, cols = hm.shape
    ii, jj = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    xy = hm.centre_of(np.stack([ii.ravel(), jj.ravel()], axis=1))
    T_inv = np.linalg.inv(T)
    src = xy @ T_inv[:2, :2].T + T_inv[:2, 3]
    lo = np.array([hm.x_range[0], hm.y_range[0]])
    sij = ((src - lo) / hm.cell - 0.5).T.reshape(2, rows, cols)
    return np.stack([ndimage.map_coordinates(ch, sij, order=0, cval=0.0) for ch in image])
