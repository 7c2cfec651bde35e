"""Labels for the affordance model: which map, which pixel, from a demo or an attempt.

A label names a placement in the policy's own action space
(:mod:`p2p_models.object.conversion`):
a grasp ``T_pick``, an insertion direction ``d`` (whose view renders the scene), and the
pixel ``(u, v)`` of that view whose placement
(:func:`p2p_models.object.conversion.place_from_pixel`)
comes nearest the labelled one, with a ``reward`` (1: a placement to score high; 0: one to
score low).

* **Demonstrations** (block insertion) give the object's goal pose, not a Pick2Place action:
  the demonstrator's place orientation need not have the camera side up. For each of the
  policy's grasps, the goal fixes the gripper's place rotation, whose palm normal is the only
  possible ``d``; the grasp is usable when the camera-side-up rotation along that ``d`` is
  within ``max_error_deg`` of it (:func:`direction_for`). The best ``max_labels`` usable
  grasps each give a positive label in a view along their own ``d``.
* **Attempts** (trial and error, or a dataset's stored attempts) are already Pick2Place
  actions: the view is along ``a_insert``, the grasp is ``T_pick``, and the reward is the
  attempt's.

The label pixel is the one whose ray passes nearest the labelled placement's volume centre
(:func:`goal_pixel`): the pixel fixes the placement across the insertion direction, the
scene's depth how deep it goes. ``miss`` records how far (m) that ray passes from the
labelled centre (the pixel grid limits it); labels missing by more than ``max_miss`` are
dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from p2p_data.camera import Intrinsics
from p2p_data.geometry import invert_transform, rotation_angle_deg
from p2p_data.sim.gripper import insertion_rotation
from p2p_models.object.conversion import tsdf_rotation
from p2p_models.object.tsdf import rotate_tsdf
from p2p_models.pick2place.candidates import Candidates

CLEARANCE = 0.005
"""Gap (m) along the insertion direction between the object and the pixel's scene point
(as :func:`p2p_models.pick2place.policy.rank_placements`' default)."""


@dataclass(frozen=True, eq=False)
class PlaceLabel:
    """One labelled map: view ``T_world_V`` and its ``depth`` (H, W) (m), the object
    ``volume`` (R, R, R) as ``T_pick`` makes it look there, the pixel ``uv``, the ``reward``."""

    T_pick: np.ndarray
    d: np.ndarray
    T_world_V: np.ndarray
    depth: np.ndarray
    volume: torch.Tensor
    uv: tuple[int, int]
    reward: float
    miss: float
    rot_error_deg: float


def goal_pixel(c_target: np.ndarray, depth: np.ndarray, intr: Intrinsics,
               T_world_V: np.ndarray) -> tuple[tuple[int, int], float] | None:
    """The pixel whose scene point's line along the view's axis (the insertion direction)
    passes nearest the volume centre ``c_target`` (3,) (m, world), and how far from it (m,
    across the direction); None when the view sees nothing. The placement rule
    (:func:`p2p_models.object.conversion.place_from_pixel`) puts the centre on that line,
    as deep as the scene lets the object go (:func:`p2p_models.object.conversion.seat_along`)."""
    v, u = np.nonzero(depth > 0)
    if len(u) == 0:
        return None
    z = depth[v, u]
    rays = np.stack([(u - intr.cx) / intr.fx * z, (v - intr.cy) / intr.fy * z, z], axis=1)
    off = c_target - (rays @ T_world_V[:3, :3].T + T_world_V[:3, 3])
    d = T_world_V[:3, 2]
    across = np.linalg.norm(off - (off @ d)[:, None] * d, axis=1)
    i = int(np.argmin(across))
    return (int(u[i]), int(v[i])), float(across[i])


def direction_for(R_pick: np.ndarray, R_world_O0: np.ndarray, R_world_O_goal: np.ndarray
                  ) -> tuple[np.ndarray, float]:
    """The insertion direction (3,) a grasp ``R_pick`` needs to reach the goal orientation,
    and the error (degrees) of the camera-side-up rotation along it."""
    R_G_O = R_pick.T @ R_world_O0
    R_place = R_world_O_goal @ R_G_O.T
    d = R_place[:, 2]
    return d, rotation_angle_deg(insertion_rotation(d), R_place)


def orientation_error(d: np.ndarray, R_pick: np.ndarray, R_world_O0: np.ndarray,
                      R_world_O_goal: np.ndarray) -> float:
    """Degrees between the goal and the object's orientation placed along ``d``."""
    R = insertion_rotation(d) @ R_pick.T @ R_world_O0
    return rotation_angle_deg(R, R_world_O_goal)


def _label(c: Candidates, T_pick: np.ndarray, d: np.ndarray, T_world_O_goal: np.ndarray,
           reward: float, rot_err: float, view: tuple[np.ndarray, np.ndarray] | None = None
           ) -> PlaceLabel | None:
    T_world_V, depth = view if view is not None else c.render(d)
    hit = goal_pixel(T_world_O_goal[:3, 3], depth, c.intrinsics, T_world_V)
    if hit is None:
        return None
    rot = tsdf_rotation(T_pick[:3, :3], c.T_world_C[:3, :3])
    volume = rotate_tsdf(torch.from_numpy(c.tsdf.values), torch.from_numpy(rot[None]).float())
    return PlaceLabel(T_pick, d, T_world_V, depth, volume[0], hit[0], reward, hit[1], rot_err)


def demo_labels(c: Candidates, T_world_object0: np.ndarray, T_world_goal: np.ndarray,
                max_error_deg: float = 10.0, max_labels: int = 4, max_miss: float = 0.01
                ) -> list[PlaceLabel]:
    """Positive labels for a demonstration that moved the object from ``T_world_object0``
    to ``T_world_goal`` (module docstring)."""
    T_world_O0 = c.T_world_C @ c.tsdf.T_cam_O
    T_goal_O = T_world_goal @ invert_transform(T_world_object0) @ T_world_O0
    usable = []
    for g in c.grasps:
        d, err = direction_for(g.T_world_G[:3, :3], T_world_O0[:3, :3], T_goal_O[:3, :3])
        if err <= max_error_deg:
            usable.append((err, g, d))
    out = []
    for err, g, d in sorted(usable, key=lambda t: t[0]):
        lab = _label(c, g.T_world_G, d, T_goal_O, 1.0, err)
        if lab is not None and lab.miss <= max_miss:
            out.append(lab)
        if len(out) == max_labels:
            break
    return out


def attempt_label(c: Candidates, T_pick: np.ndarray, a_insert: np.ndarray,
                  T_place: np.ndarray, reward: float, max_miss: float = 0.01
                  ) -> PlaceLabel | None:
    """The label of an executed attempt (module docstring), or None if no pixel of the view
    along ``a_insert`` places the object within ``max_miss`` of where the attempt did."""
    T_world_O0 = c.T_world_C @ c.tsdf.T_cam_O
    T_placed_O = T_place @ invert_transform(T_pick) @ T_world_O0
    lab = _label(c, T_pick, np.asarray(a_insert, float), T_placed_O, float(reward), 0.0)
    return lab if lab is not None and lab.miss <= max_miss else None

