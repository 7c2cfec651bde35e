"""The tasks by name, and what every task scene offers: observation and attempts.

``TASKS`` maps each task name to its config class. A scene (:class:`ShelfScene` or
:class:`BlockScene`) is a pure function of its config and seed; :func:`observe` renders its
captures, object view and ground truth from the saved initial state, and :func:`run_attempt`
executes one attempt in a fresh world rebuilt from the scene's snapshot, so any number of
attempts can be tried on one scene and each result is the same whatever ran before it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from p2p_data.attempt import Attempt, Outcome, execute
from p2p_data.captures import CaptureSet, capture
from p2p_data.gripper import Gripper
from p2p_data.insertion_task import BlockScene, BlockTaskConfig, build_block_scene
from p2p_data.object_library import ObjectLibrary
from p2p_data.object_view import ObjectView, object_view
from p2p_data.shelf_task import ShelfScene, ShelfTaskConfig, build_shelf_scene
from p2p_data.sim import SimEnv
from p2p_data.state import BodyRecord

TASKS: dict[str, type] = {"shelf": ShelfTaskConfig, "block-insertion": BlockTaskConfig}
Scene = ShelfScene | BlockScene
TaskConfig = ShelfTaskConfig | BlockTaskConfig


@dataclass(frozen=True, eq=False)
class Observation:
    """What an agent may see (captures, object view) and the ground truth beside it."""

    captures: CaptureSet
    object_view: ObjectView
    bodies: list[BodyRecord]
    task_state: dict[str, Any]


def task_name(config: TaskConfig) -> str:
    return "shelf" if isinstance(config, ShelfTaskConfig) else "block-insertion"


def build_scene(env: SimEnv, config: TaskConfig, seed: int,
                library: ObjectLibrary | None = None) -> Scene:
    """Build the task's scene for ``seed`` in the empty ``env``."""
    if isinstance(config, ShelfTaskConfig):
        return build_shelf_scene(env, config, seed, library)
    if isinstance(config, BlockTaskConfig):
        return build_block_scene(env, config, seed)
    raise TypeError(f"not a task config: {type(config).__name__}; one of {list(TASKS)}")


def scene_centre(scene: Scene) -> np.ndarray:
    """The point the captures look at (m): the target region's centre, or the task's."""
    if isinstance(scene, ShelfScene):
        return scene.region.T_world_box[:3, 3].copy()
    return np.asarray(scene.config.scene_centre, dtype=float)


def observe(scene: Scene) -> Observation:
    """Captures, object view and ground truth of the scene's initial state."""
    env = scene.env
    env.client.restoreState(scene.saved)
    cap = capture(env, scene_centre(scene), scene.config.capture)
    view = object_view(env, scene.target, env.pose(scene.target)[:3, 3],
                       scene.config.object_view)
    return Observation(cap, view, list(scene.records), scene.task_state())


def run_attempt(scene: Scene, attempt: Attempt) -> Outcome:
    """Execute ``attempt`` on the scene's initial state, in a world rebuilt from its snapshot
    (never in ``scene.env``, whose contact bookkeeping remembers earlier attempts)."""
    with SimEnv.from_snapshot(scene.snapshot) as env:
        gripper = Gripper(env, scene.gripper.config, bodies=scene.gripper.bodies)
        ex = execute(env, gripper, scene.target, attempt, scene.config.attempt,
                     scene.workspace)
        return scene.evaluate(ex, env)
