"""One Gymnasium environment for every task of the registry (:mod:`p2p_data.tasks`).

Episode
    ``reset(seed=i)`` builds the scene of episode ``i`` of the ``split``: the seed
    ``episode_seed(base_seed, task, split, i)`` (:mod:`p2p_data.seeding`), the same scene a
    stored dataset's episode ``i`` has; without a seed, ``i`` is drawn from the env's
    Generator. ``step(action)`` executes one attempt in a world rebuilt from the scene's
    snapshot (:func:`p2p_data.tasks.run_attempt`) and always ends the episode
    (``terminated=True``): the benchmarks' protocol of one decision per scene. Stepping
    again before ``reset`` tries another attempt on the same initial scene.

Observation (``Dict``; V views of H x W px, an object view of h x w px; frames and units of
:mod:`p2p_data.geometry`, cameras in the OpenCV frame)
    ``captures/rgb`` (V, H, W, 3) uint8, ``captures/depth`` (V, H, W) float32 m (0 = no
    surface), ``captures/T_world_cam`` (V, 4, 4), ``captures/K`` (3, 3);
    ``object_view/depth`` (h, w) float32 m, ``object_view/mask`` (h, w) uint8 0/1,
    ``object_view/T_world_cam`` (4, 4), ``object_view/K`` (3, 3). No ground truth.

Action (``Dict``)
    ``T_pick`` and ``T_place`` (4, 4): gripper poses ``T_world_G`` (:mod:`p2p_data.sim.gripper`)
    at the grasp and at release; ``a_insert`` (3,): the insertion direction (world),
    normalised here. An action that is not a pair of rigid transforms and a non-zero
    direction ends the episode with reward 0 and reason ``invalid_action``.

Reward and info
    The sparse reward (1 on success); ``info`` holds ``reason`` (:data:`p2p_data.store.schema.
    REASONS`, or ``invalid_action``), ``details`` (the outcome's measurements), and from
    ``reset`` on, ``episode``, ``episode_seed`` and ``task_state``.
"""

from __future__ import annotations

import copy
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces

from p2p_data.generation.config import GenConfig
from p2p_data.seeding import episode_seed
from p2p_data.sim.attempt import Attempt
from p2p_data.sim.object_view import OBJECT_VIEW_FAR
from p2p_data.sim.world import SimEnv
from p2p_data.tasks import get_task, observe, run_attempt

INVALID_ACTION = "invalid_action"


POSE_BOUND = 10.0
"""Bound of every pose entry (m for translations; rotation entries lie in [-1, 1])."""


def _pose_box(*lead: int) -> spaces.Box:
    return spaces.Box(-POSE_BOUND, POSE_BOUND, (*lead, 4, 4), np.float64)


def _intrinsics_box() -> spaces.Box:
    return spaces.Box(0.0, 1e5, (3, 3), np.float64)


class Pick2PlaceEnv(gymnasium.Env):
    """A task's scenes as a Gymnasium environment (module docstring). ``setting``: one of
    the task's settings (default its first); ``limited_workspace`` (shelf) and
    ``distribution`` (block insertion) are the same choice by the paper's names."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"]}

    def __init__(self, task: str, setting: str = "", split: str = "train", base_seed: int = 0,
                 views: int = 24, width: int = 160, height: int = 120,
                 limited_workspace: bool | None = None, distribution: str | None = None,
                 render_mode: str | None = None) -> None:
        if limited_workspace is not None:
            setting = "limited" if limited_workspace else "full"
        setting = distribution or setting
        self.gen = GenConfig(task=get_task(task).name, split=split, setting=setting,
                             seed=base_seed, views=views, width=width, height=height)
        self.task_config = self.gen.task_config()
        self.library = get_task(task).library(self.task_config)
        self.render_mode = render_mode
        self.observation_space = self._observation_space()
        self.action_space = spaces.Dict({"T_pick": _pose_box(),
                                         "a_insert": spaces.Box(-1.0, 1.0, (3,), np.float64),
                                         "T_place": _pose_box()})
        self._sim: SimEnv | None = None
        self._scene: Any = None
        self._obs: dict[str, np.ndarray] | None = None

    def _observation_space(self) -> spaces.Dict:
        cap, ov = self.gen.capture, self.task_config.object_view
        v, h, w, oh, ow = cap.n_views, cap.height, cap.width, ov.height, ov.width
        return spaces.Dict({
            "captures/rgb": spaces.Box(0, 255, (v, h, w, 3), np.uint8),
            "captures/depth": spaces.Box(0.0, cap.far, (v, h, w), np.float32),
            "captures/T_world_cam": _pose_box(v),
            "captures/K": _intrinsics_box(),
            "object_view/depth": spaces.Box(0.0, OBJECT_VIEW_FAR, (oh, ow), np.float32),
            "object_view/mask": spaces.Box(0, 1, (oh, ow), np.uint8),
            "object_view/T_world_cam": _pose_box(),
            "object_view/K": _intrinsics_box()})

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        index = seed if seed is not None else int(self.np_random.integers(2**31))
        ep_seed = episode_seed(self.gen.seed, self.gen.task, self.gen.split, index)
        self.close()
        self._sim = SimEnv(self.task_config.sim)
        self._scene = get_task(self.gen.task).build_scene(self._sim, self.task_config, ep_seed,
                                                          self.library)
        o = observe(self._scene)
        cap, ov = o.captures, o.object_view
        self._obs = {"captures/rgb": cap.rgb, "captures/depth": cap.depth.astype(np.float32),
                     "captures/T_world_cam": cap.T_world_cam.astype(np.float64),
                     "captures/K": cap.intrinsics.K.astype(np.float64),
                     "object_view/depth": ov.depth.astype(np.float32),
                     "object_view/mask": ov.mask.astype(np.uint8),
                     "object_view/T_world_cam": ov.camera.T_world_cam.astype(np.float64),
                     "object_view/K": ov.camera.intrinsics.K.astype(np.float64)}
        self._info = {"episode": index, "episode_seed": ep_seed, "task_state": o.task_state}
        return self._observation(), copy.deepcopy(self._info)

    def _observation(self) -> dict[str, np.ndarray]:
        """A fresh copy: what a caller keeps must not change with later calls."""
        assert self._obs is not None
        return {k: v.copy() for k, v in self._obs.items()}

    def step(self, action: dict[str, np.ndarray]
             ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        if self._scene is None or self._obs is None:
            raise RuntimeError("call reset() before step()")
        try:
            d = np.asarray(action["a_insert"], dtype=float).reshape(3)
            with np.errstate(divide="ignore", invalid="ignore"):
                d = d / np.linalg.norm(d)
            attempt = Attempt(np.asarray(action["T_pick"], dtype=float), d,
                              np.asarray(action["T_place"], dtype=float))
        except (ValueError, KeyError, FloatingPointError) as exc:
            info = {**copy.deepcopy(self._info), "reason": INVALID_ACTION,
                    "details": {"error": str(exc)}}
            return self._observation(), 0.0, True, False, info
        outcome = run_attempt(self._scene, attempt)
        info = {**copy.deepcopy(self._info), "reason": outcome.reason,
                "details": dict(outcome.details)}
        return self._observation(), float(outcome.reward), True, False, info

    def render(self) -> np.ndarray | None:
        """The first capture (``rgb_array``), or None without a render mode."""
        if self.render_mode != "rgb_array" or self._obs is None:
            return None
        return self._obs["captures/rgb"][0].copy()

    def close(self) -> None:
        if self._sim is not None:
            self._sim.close()
        self._sim, self._scene = None, None
