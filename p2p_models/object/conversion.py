"""Conversion between pick and place (paper, Sec. "Conversion between pick and place").

Frames (all 4x4 ``T_a_b``, metres; :mod:`p2p_data.geometry`):

* ``G``: the gripper (:mod:`p2p_data.sim.gripper`): +z palm normal, +y closing axis, +x camera side.
  ``T_pick`` is ``T_world_G`` at the grasp, ``T_place`` at release.
* ``C``: the object view's camera at capture (OpenCV frame), the frame the object's shell and
  TSDF are built in (:mod:`p2p_models.object.tsdf`). ``O``: the TSDF volume's frame, C's axes with
  its
  origin at the volume centre; ``T_world_O0`` its pose at capture, ``T_world_O`` once placed.
* ``V``: the insertion view for a direction ``d = a_insert``: a camera looking along ``d`` with
  world +Z up (image +y down). :func:`view_rotation` fixes it as ``R_world_V = R_insert M``
  with the constant ``M`` (:data:`M_GV`), so V's x is G's y, V's y is G's -x, V's z is G's z.

Conventions, as the paper:

* ``R_insert = insertion_rotation(a_insert)``: palm normal along ``a_insert``, camera side up.
* ``R_object = R_pick^-1 R_insert`` (:func:`object_rotation`): the object's rotation from its
  initial to its placed orientation, expressed in the pick-time gripper frame (in the world
  it is ``R_insert R_pick^-1``).
* The TSDF, seen in the insertion view, is rotated by ``R_VO = R_world_V^-1 R_insert
  R_pick^-1 R_world_C`` = ``M^-1 R_pick^-1 R_world_C`` (:func:`tsdf_rotation`): it depends on
  the grasp only, not on ``d``, because the gripper and the view turn together. This is the
  rotation :func:`p2p_models.object.tsdf.rotate_tsdf` applies.
* Placement from a pixel: the ray through pixel (u, v) of view V hits the scene at depth
  ``D(u, v)``; the insertion ends there: the volume centre goes to that point, backed off
  along ``-a_insert`` until the object's foremost point along ``a_insert`` is ``clearance``
  short of it (:func:`place_from_pixel`). Looking straight down, that rests the object
  ``clearance`` above the surface; into a tilted slot, it seats the object along the slot.
* ``f_p`` (:func:`pick_from_place`): ``T_pick = T_object^-1 T_place`` with ``T_object =
  T_world_O T_world_O0^-1``; its rotation is the one fixed by ``R_object`` and ``a_insert``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from p2p_data.camera import Intrinsics
from p2p_data.geometry import invert_transform, make_transform
from p2p_data.sim.gripper import insertion_rotation

M_GV = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
"""``R_G_V``: the insertion view's axes in the placing gripper's frame."""


def object_rotation(R_pick: np.ndarray, R_insert: np.ndarray) -> np.ndarray:
    """The paper's ``R_object = R_pick^-1 R_insert`` (3x3)."""
    return np.asarray(R_pick).T @ np.asarray(R_insert)


def insert_rotation_from(R_pick: np.ndarray, R_object: np.ndarray) -> np.ndarray:
    """Inverse of :func:`object_rotation`: ``R_insert = R_pick R_object``."""
    return np.asarray(R_pick) @ np.asarray(R_object)


def view_rotation(d: Sequence[float]) -> np.ndarray:
    """``R_world_V`` (3x3) of the insertion view looking along ``d``, world +Z up."""
    return insertion_rotation(d) @ M_GV


def tsdf_rotation(R_pick: np.ndarray, R_world_C: np.ndarray) -> np.ndarray:
    """``R_VO``: TSDF frame (object view camera at capture) into any insertion view, for a
    grasp with world rotation ``R_pick``."""
    return M_GV.T @ np.asarray(R_pick).T @ np.asarray(R_world_C)


def forward_extent(points_O: np.ndarray, R_world_O: np.ndarray, d: Sequence[float]) -> float:
    """How far (m) the foremost of ``points_O`` (N, 3) (object frame O, e.g. the TSDF's
    occupied voxels) lies ahead of the origin along the unit direction ``d`` (world), once
    the object has world rotation ``R_world_O``."""
    return float((np.asarray(points_O) @ np.asarray(R_world_O).T @ np.asarray(d)).max())


def place_from_pixel(uv: Sequence[float], depth: float, intr: Intrinsics,
                     T_world_V: np.ndarray, T_pick: np.ndarray, T_world_O0: np.ndarray,
                     points_O: np.ndarray, clearance: float = 0.005
                     ) -> tuple[np.ndarray, np.ndarray]:
    """``(T_place, T_world_O)`` for placing at pixel ``uv`` = (u, v) of view ``T_world_V``,
    whose rendered depth there is ``depth`` (m), with the grasp ``T_pick`` on the object
    whose volume frame was ``T_world_O0`` at the grasp; ``points_O`` (N, 3) the object's
    occupied points in O, for the back-off. The view's z axis is the insertion direction."""
    u, v = float(uv[0]), float(uv[1])
    ray = np.array([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, 1.0])
    hit = T_world_V[:3, :3] @ (depth * ray) + T_world_V[:3, 3]
    R_insert = T_world_V[:3, :3] @ M_GV.T
    T_G_O = invert_transform(T_pick) @ T_world_O0
    R_world_O = R_insert @ T_G_O[:3, :3]
    d = T_world_V[:3, 2]
    centre = hit - (forward_extent(points_O, R_world_O, d) + clearance) * d
    T_world_O = make_transform(R_world_O, centre)
    return T_world_O @ invert_transform(T_G_O), T_world_O


def pick_from_place(T_world_O: np.ndarray, T_place: np.ndarray, T_world_O0: np.ndarray
                    ) -> np.ndarray:
    """``f_p``: the grasp ``T_pick`` that a placement (object volume at ``T_world_O``, gripper
    at ``T_place``) implies, for the object whose volume frame is ``T_world_O0`` now."""
    T_object = T_world_O @ invert_transform(T_world_O0)
    return invert_transform(T_object) @ T_place


def pick_rotation_for(R_world_O: np.ndarray, R_world_O0: np.ndarray,
                      a_insert: Sequence[float]) -> np.ndarray:
    """``R_pick`` fixed by a placed object orientation and ``a_insert``: ``R_world_O0
    R_world_O^-1 R_insert`` (the grip, ``R_G_O``, is the same at pick and at place)."""
    return np.asarray(R_world_O0) @ np.asarray(R_world_O).T @ insertion_rotation(a_insert)
