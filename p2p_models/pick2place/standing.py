"""Whether a pick's placement stands: the modelled object set down along an insertion
direction under the placing convention.

Placing puts the palm normal along ``a_insert`` with the camera side up
(:func:`p2p_data.sim.gripper.insertion_rotation`), so a pick ``R_world_G`` (3, 3) turns the
object by ``insertion_rotation(a_insert) @ R_world_G.T`` between pick and place. The
object as the agent models it (the points of its shell, world frame at the pick) stands
when its centre of mass, estimated as the centroid of the points' convex hull (the tasks
simulate objects by their convex hulls, of uniform density), projects inside its base:
:func:`p2p_data.tasks.shelf_planner.support_margin`, the ground-truth planner's own test,
on the modelled points. Where the task asks for it (the shelf), picks whose placement
stands along none of the views' directions are left out before the diverse ones are
chosen (:attr:`p2p_models.pick2place.candidates.CandidateConfig.placed_support`): the
``oracle-choice`` rung found that with the grasps chosen without it, 17 of the first 45
test scenes offered no placement that passed ground truth (30 of those 45 succeeded with
it, 27 without). A grasp that stands along some direction may still tip along the one a
decision takes: :func:`placement_margin` checks the chosen (pick, place) itself
(:func:`p2p_bench.methods.rollout.settles`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import trimesh

from p2p_data.sim.gripper import insertion_rotation
from p2p_data.tasks.shelf_planner import support_margin
from p2p_models.object.grasps import Grasp

BASE_TOL = 0.003
"""Metres above its lowest point within which a point of the placed model is in its base
(the planner's ``support_tol``)."""


def centred_hull(points: np.ndarray) -> np.ndarray:
    """(M, 3) the vertices of the convex hull of ``points`` (N, 3), less the hull's
    centroid (the centre of mass of a uniform solid hull, m)."""
    hull = trimesh.convex.convex_hull(points)
    return np.asarray(hull.vertices) - np.asarray(hull.center_mass)


def placed_margins(hull: np.ndarray, R_world_G: np.ndarray, directions: np.ndarray
                   ) -> np.ndarray:
    """(V,) m: how far inside its base the centred ``hull`` (M, 3, world axes at the pick)
    stands when placed by a pick ``R_world_G`` (3, 3) along each of ``directions`` (V, 3);
    negative where it tips over (module docstring)."""
    return np.array([support_margin(hull @ (insertion_rotation(d) @ R_world_G.T).T, BASE_TOL)
                     for d in directions])


def placement_margin(hull: np.ndarray, R_pick: np.ndarray, R_place: np.ndarray) -> float:
    """m: how far inside its base the centred ``hull`` (M, 3, world axes at the pick)
    stands once a gripper at rotation ``R_pick`` (3, 3, world) has carried it to rotation
    ``R_place``: the object turns by ``R_place R_pick^T``; negative where it tips over."""
    return support_margin(hull @ (R_place @ R_pick.T).T, BASE_TOL)


def stands(hull: np.ndarray, directions: np.ndarray, min_support: float
           ) -> Callable[[Grasp], bool]:
    """Whether a grasp's placement stands ``min_support`` m inside its base along at least
    one of ``directions`` (V, 3) (:func:`placed_margins`)."""
    def ok(g: Grasp) -> bool:
        return bool(placed_margins(hull, g.T_world_G[:3, :3], directions).max() >= min_support)
    return ok
