"""Trial-and-error data for shelf placing: random attempts, each from the saved initial state.

Each attempt (:class:`p2p_data.sim.attempt.Attempt`) is drawn, in this order, from the explorer's
Generator:

* a grasp: uniform among the antipodal grasps of the object to place
  (:mod:`p2p_data.sim.grasp_sampling`, on its true mesh) whose open gripper is collision-free
  at the pick pose;
* an insertion direction ``a_insert``: uniform on the lower half (z <= 0) of the cone of
  half angle ``max_insert_angle_deg`` around +y (into the shelf): moving up, the object would
  come through the board it is placed on;
* the gripper's placing orientation from ``a_insert`` by the Pick2Place convention (palm
  normal along ``a_insert``, camera side up: :func:`p2p_data.sim.gripper.insertion_rotation`),
  which with the grasp fixes the object's placed orientation
  (``R_object = R_pick^-1 R_insert``);
* the place position: x, y uniform over the target region's floor; z so that the object's
  lowest point is ``clearance`` above the board (redrawn, up to 20 times, if its top would be
  within 5 mm of the roof).

Every attempt starts from the scene's saved state, so one scene yields many labelled attempts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from p2p_data.config import require
from p2p_data.geometry import invert_transform, make_transform, transform_points
from p2p_data.sim.attempt import Attempt, Outcome, gripper_free
from p2p_data.sim.grasp_sampling import antipodal_grasps, cone_directions
from p2p_data.sim.gripper import MAX_OPENING, insertion_rotation
from p2p_data.tasks.base import run_attempt
from p2p_data.tasks.shelf_scene import ShelfScene


@dataclass(frozen=True)
class ExplorerConfig:
    """Sampling ranges of the explorer."""

    max_insert_angle_deg: float = 40.0
    clearance: float = 0.004
    """Gap (m) between the object's lowest point and the board at release."""
    grasp_samples: int = 512

    def __post_init__(self) -> None:
        require(0.0 <= self.max_insert_angle_deg < 90.0, "max_insert_angle_deg must be in "
                "[0, 90)")
        require(0.0 <= self.clearance <= 0.05, "clearance must be in [0, 0.05] m")
        require(self.grasp_samples >= 1, "grasp_samples must be >= 1")


def feasible_grasps(scene: ShelfScene, rng: np.random.Generator, cfg: ExplorerConfig
                    ) -> list[np.ndarray]:
    """Antipodal grasps on the object to place whose open gripper touches nothing."""
    scene.env.client.restoreState(scene.saved)
    T_obj = scene.env.pose(scene.target)
    mesh = scene.target_object.mesh.copy().apply_transform(T_obj)
    g, tol = scene.gripper, scene.config.attempt.contact_tol
    return [T for T in antipodal_grasps(mesh, rng, cfg.grasp_samples, friction=g.config.friction)
            if gripper_free(scene.env, g, T, MAX_OPENING, (), tol)]


def sample_attempt(scene: ShelfScene, grasps: list[np.ndarray], rng: np.random.Generator,
                   cfg: ExplorerConfig) -> Attempt | None:
    """One random attempt (module docstring); None if no placement fits under the roof."""
    T_pick = grasps[int(rng.integers(len(grasps)))]
    a_insert = cone_directions(np.array([[0.0, 1.0, 0.0]]),
                               np.radians(cfg.max_insert_angle_deg), rng)[0]
    a_insert[2] = -abs(a_insert[2])
    T_G_obj = invert_transform(T_pick) @ scene.T_world_target0
    R_obj = insertion_rotation(a_insert) @ T_G_obj[:3, :3]
    v = scene.target_object.mesh.vertices @ R_obj.T
    region = scene.region
    centre, half = region.T_world_box[:3, 3], region.half_extents
    roof = centre[2] + half[2]
    z = scene.board_top + cfg.clearance - v[:, 2].min()
    if z + v[:, 2].max() > roof - 0.005:
        return None
    for _ in range(20):
        x = rng.uniform(centre[0] - half[0], centre[0] + half[0])
        y = rng.uniform(centre[1] - half[1], centre[1] + half[1])
        T_obj_place = make_transform(R_obj, (x, y, z))
        if region.contains(transform_points(T_obj_place, scene.target_object.mesh.vertices)
                           ).all():
            T_place = T_obj_place @ invert_transform(T_G_obj)
            return Attempt(T_pick, a_insert, T_place)
    return None


def explore(scene: ShelfScene, rng: np.random.Generator, n_attempts: int,
            cfg: ExplorerConfig | None = None, progress: bool = False
            ) -> list[tuple[Attempt, Outcome]]:
    """Run ``n_attempts`` random attempts on ``scene``, each from its initial state."""
    cfg = cfg or ExplorerConfig()
    grasps = feasible_grasps(scene, rng, cfg)
    results: list[tuple[Attempt, Outcome]] = []
    if not grasps:
        return results
    bar = tqdm(total=n_attempts, desc="explore", unit="attempt", disable=not progress)
    tries = 0
    while len(results) < n_attempts and tries < 20 * n_attempts:
        tries += 1
        attempt = sample_attempt(scene, grasps, rng, cfg)
        if attempt is None:
            continue
        results.append((attempt, run_attempt(scene, attempt)))
        bar.update()
    bar.close()
    return results
