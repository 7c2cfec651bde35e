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
  ``D(u, v)``; the volume centre goes on the line through that point along ``a_insert``
  (:func:`place_from_pixel`, first backed off until the object's foremost point is
  ``clearance`` short of it). The pixel fixes the placement across the insertion direction;
  how deep it goes is then the first contact of the object slid along that line
  (:func:`seat_along`: every object point against a narrow, nearly parallel render along
  ``a_insert``, :func:`contact_depth`): looking straight down, the object rests
  ``clearance`` above the surface; into a tilted slot, it goes in until its front is
  ``clearance`` short of the slot's floor, wherever the centre's own line lands (for an
  L-block, the volume centre lies outside the L).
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


def pixel_ray(uv: Sequence[float], intr: Intrinsics) -> np.ndarray:
    """(3,) the view-frame ray through pixel ``uv`` = (u, v), scaled to z = 1."""
    return np.array([(float(uv[0]) - intr.cx) / intr.fx, (float(uv[1]) - intr.cy) / intr.fy,
                     1.0])


def contact_depth(ray: np.ndarray, q_V: np.ndarray, depth: np.ndarray, intr: Intrinsics,
                  clearance: float, iterations: int = 4) -> float:
    """The z (m, view frame) of the object's centre on ``ray`` (3,) when, slid along the
    ray, it comes ``clearance`` m short of the scene: ``q_V`` (N, 3) the object's points
    about its centre (view axes), ``depth`` (H, W) the view's rendered z-depth (0: nothing
    there). Each point bounds the centre's z by the scene's depth at its own pixel; the
    points' pixels are re-found at the new z ``iterations`` times (perspective moves them a
    little). With nothing under the object, the ray's own pixel's depth is used."""
    h, w = depth.shape
    u0 = int(np.clip(np.rint(ray[0] * intr.fx + intr.cx), 0, w - 1))
    v0 = int(np.clip(np.rint(ray[1] * intr.fy + intr.cy), 0, h - 1))
    z = float(depth[v0, u0]) if depth[v0, u0] > 0 else float(depth.max())
    for _ in range(iterations):
        P = ray * z + q_V
        ok = P[:, 2] > 1e-3
        u = np.rint(intr.fx * P[ok, 0] / P[ok, 2] + intr.cx).astype(int)
        v = np.rint(intr.fy * P[ok, 1] / P[ok, 2] + intr.cy).astype(int)
        inside = (u >= 0) & (u < w) & (v >= 0) & (v < h)
        D = depth[v[inside], u[inside]]
        seen = D > 0
        if not seen.any():
            break
        z = float((D[seen] - clearance - q_V[ok][inside][seen, 2]).min())
    return z


def place_from_pixel(uv: Sequence[float], depth: float, intr: Intrinsics,
                     T_world_V: np.ndarray, T_pick: np.ndarray, T_world_O0: np.ndarray,
                     points_O: np.ndarray, clearance: float = 0.005
                     ) -> tuple[np.ndarray, np.ndarray]:
    """``(T_place, T_world_O)`` for placing at pixel ``uv`` = (u, v) of view ``T_world_V``,
    whose rendered depth there is ``depth`` (m), with the grasp ``T_pick`` on the object
    whose volume frame was ``T_world_O0`` at the grasp; ``points_O`` (N, 3) the object's
    occupied points in O, for the back-off. The view's z axis is the insertion direction.
    :func:`seat_along` then sets how deep the placement goes."""
    hit = T_world_V[:3, :3] @ (depth * pixel_ray(uv, intr)) + T_world_V[:3, 3]
    R_insert = T_world_V[:3, :3] @ M_GV.T
    T_G_O = invert_transform(T_pick) @ T_world_O0
    R_world_O = R_insert @ T_G_O[:3, :3]
    d = T_world_V[:3, 2]
    centre = hit - (forward_extent(points_O, R_world_O, d) + clearance) * d
    T_world_O = make_transform(R_world_O, centre)
    return T_world_O @ invert_transform(T_G_O), T_world_O


def seat_along(T_world_O: np.ndarray, points_O: np.ndarray, patch: np.ndarray,
               patch_intr: Intrinsics, T_world_P: np.ndarray, clearance: float = 0.005
               ) -> np.ndarray:
    """``T_world_O`` moved along the insertion direction until the object comes
    ``clearance`` short of the scene: ``patch`` (H, W) z-depth rendered by a narrow camera
    ``T_world_P`` looking along the direction with the volume centre on its optical axis
    (nearly parallel rays, so the slot's walls hide little of its floor, as a view's
    diverging rays do); ``points_O`` (N, 3) the object's occupied points in O."""
    q_P = np.asarray(points_O) @ (T_world_P[:3, :3].T @ T_world_O[:3, :3]).T
    z = contact_depth(np.array([0.0, 0.0, 1.0]), q_P, patch, patch_intr, clearance)
    out = T_world_O.copy()
    out[:3, 3] = T_world_P[:3, :3] @ np.array([0.0, 0.0, z]) + T_world_P[:3, 3]
    return out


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
