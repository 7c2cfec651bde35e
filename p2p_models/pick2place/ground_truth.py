"""Ground truth choosing among the candidates: how near each placement comes to the goal.

For ``oracle-choice`` (:mod:`p2p_bench.methods.oracle`): the same coarse views, refinement
(:mod:`p2p_models.pick2place.refinement`), grasps and placement rule as Pick2Place, with the
model's scores replaced by the known goal. A placement ``(view, grasp, pixel)`` puts the
object's volume at a pose (:func:`p2p_models.object.conversion.place_from_pixel`); its
**error** is ``position error / pos_scale + rotation error / rot_scale`` (3 mm and 3 degrees
by default: what a 3 mm clearance and the steep slots allow), the position error taken
across the insertion direction (the pixel's ray to the goal's volume centre,
:func:`p2p_models.pick2place.labels.goal_pixel`; the scene's depth sets how deep the
placement goes). A view's score is minus its best placement's error: the goal's pixel with
the grasp whose rotation comes nearest the goal's in that view.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from p2p_data.geometry import invert_transform, rotation_angle_deg
from p2p_data.sim.gripper import insertion_rotation
from p2p_models.pick2place.candidates import Candidates
from p2p_models.pick2place.labels import goal_pixel


@dataclass(frozen=True, eq=False)
class GoalChoice:
    """One placement by ground truth: view index, grasp index, pixel (u, v), its error."""

    view: int
    grasp: int
    uv: tuple[int, int]
    error: float


class GoalScorer:
    """Placement errors against a goal pose of the object (module docstring)."""

    def __init__(self, c: Candidates, T_world_object0: np.ndarray, T_world_goal: np.ndarray,
                 pos_scale: float = 0.003, rot_scale: float = 3.0) -> None:
        self.c = c
        self.T_O0 = c.T_world_C @ c.tsdf.T_cam_O
        self.T_goal_O = T_world_goal @ invert_transform(T_world_object0) @ self.T_O0
        self.R_G_O = [g.T_world_G[:3, :3].T @ self.T_O0[:3, :3] for g in c.grasps]
        self.pos_scale, self.rot_scale = pos_scale, rot_scale

    def view_best(self, depth: np.ndarray, T_world_V: np.ndarray) -> GoalChoice | None:
        """The best placement of one view (``view`` -1: the caller's index), or None."""
        hit = goal_pixel(self.T_goal_O[:3, 3], depth, self.c.intrinsics, T_world_V)
        if hit is None:
            return None
        R_ins = insertion_rotation(T_world_V[:3, 2])
        rot = np.array([rotation_angle_deg(R_ins @ R, self.T_goal_O[:3, :3])
                        for R in self.R_G_O])
        k = int(np.argmin(rot))
        return GoalChoice(-1, k, hit[0], hit[1] / self.pos_scale + rot[k] / self.rot_scale)

    def view_scores(self, depths: np.ndarray, views: np.ndarray) -> np.ndarray:
        """(V,) minus each view's best error (-inf for a view that sees nothing)."""
        out = []
        for D, T in zip(depths, views, strict=True):
            b = self.view_best(D, T)
            out.append(-np.inf if b is None else -b.error)
        return np.array(out)

    def ranked(self, c: Candidates) -> list[GoalChoice]:
        """Every view's best placement, best first."""
        out = []
        for j, (D, T) in enumerate(zip(c.depths, c.views, strict=True)):
            b = self.view_best(D, T)
            if b is not None:
                out.append(GoalChoice(j, b.grasp, b.uv, b.error))
        return sorted(out, key=lambda g: g.error)
