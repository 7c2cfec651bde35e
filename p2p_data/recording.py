"""One episode, made from its config and index alone, as the arrays of the store's schema.

:func:`record_episode` builds the task scene for ``episode_seed(seed, task, split, index)``,
renders its captures and object view, and runs the episode's attempts: the oracle's
demonstration for block insertion, random exploration (:mod:`p2p_data.explorer`, from a
Generator seeded with ``[seed, EXPLORER_STREAM]``) for shelf placing. Nothing else enters,
so an episode is the same in any process, at any worker count, in any order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from p2p_data.attempt import REASONS, Attempt, Outcome
from p2p_data.explorer import explore
from p2p_data.gen_config import GenConfig
from p2p_data.geometry import pose_to_matrix
from p2p_data.insertion_task import BlockScene, oracle_attempt
from p2p_data.object_library import ObjectLibrary
from p2p_data.schema import BODY_KINDS, MAX_BODIES, encode_depth, schema
from p2p_data.seeding import episode_seed
from p2p_data.sim import SimEnv
from p2p_data.state import BodyRecord
from p2p_data.tasks import Observation, Scene, build_scene, observe, run_attempt

EXPLORER_STREAM = 0x65787031
"""Second word of the explorer Generator's seed, so its draws never repeat the scene's."""


@dataclass(frozen=True, eq=False)
class EpisodeRecord:
    """Episode ``index``: ``arrays`` by schema name (one episode's shapes), and ``meta``
    (JSON-ready: seed, body names, task state, attempt outcomes)."""

    index: int
    seed: int
    arrays: dict[str, np.ndarray]
    meta: dict[str, Any]


def _body_arrays(bodies: list[BodyRecord]) -> dict[str, np.ndarray]:
    if len(bodies) > MAX_BODIES:
        raise ValueError(f"{len(bodies)} bodies do not fit the schema's {MAX_BODIES} slots")
    ids = np.full(MAX_BODIES, -1, np.int32)
    kinds = np.full(MAX_BODIES, -1, np.int8)
    poses = np.zeros((MAX_BODIES, 4, 4))
    half, centre = np.zeros((MAX_BODIES, 3)), np.zeros((MAX_BODIES, 3))
    for i, b in enumerate(bodies):
        ids[i], kinds[i] = b.body, BODY_KINDS.index(b.kind)
        poses[i] = pose_to_matrix(b.position, b.quat_xyzw)
        half[i], centre[i] = b.half_extents, b.centre
    return {"bodies/body_id": ids, "bodies/kind": kinds, "bodies/T_world_body": poses,
            "bodies/half_extents": half, "bodies/centre": centre}


def _observation_arrays(obs: Observation) -> dict[str, np.ndarray]:
    cap, ov = obs.captures, obs.object_view
    return {"captures/rgb": cap.rgb, "captures/depth": encode_depth(cap.depth),
            "captures/seg": cap.seg.astype(np.int16), "captures/T_world_cam": cap.T_world_cam,
            "object_view/rgb": ov.rgb, "object_view/depth": encode_depth(ov.depth),
            "object_view/mask": ov.mask, "object_view/T_world_cam": ov.camera.T_world_cam}


def _target_arrays(scene: Scene) -> dict[str, np.ndarray]:
    if isinstance(scene, BlockScene):
        return {"target/T_world_fixture": scene.T_world_fixture,
                "target/T_world_goal": scene.T_world_seated}
    return {"target/T_world_region": scene.region.T_world_box,
            "target/region_half_extents": np.asarray(scene.region.half_extents, float)}


def _attempts(scene: Scene, cfg: GenConfig, seed: int) -> list[tuple[Attempt, Outcome]]:
    if cfg.attempts == 0:
        return []
    if isinstance(scene, BlockScene):
        attempt = oracle_attempt(scene)
        return [(attempt, run_attempt(scene, attempt))]
    return explore(scene, np.random.default_rng([seed, EXPLORER_STREAM]), cfg.attempts)


def _attempt_arrays(results: list[tuple[Attempt, Outcome]], n: int) -> dict[str, np.ndarray]:
    if n == 0:
        return {}
    out = {"attempts/T_pick": np.zeros((n, 4, 4)), "attempts/a_insert": np.zeros((n, 3)),
           "attempts/T_place": np.zeros((n, 4, 4)), "attempts/reward": np.zeros(n, np.float32),
           "attempts/reason": np.full(n, -1, np.int8)}
    for i, (a, o) in enumerate(results):
        out["attempts/T_pick"][i], out["attempts/a_insert"][i] = a.T_pick, a.a_insert
        out["attempts/T_place"][i], out["attempts/reward"][i] = a.T_place, o.reward
        out["attempts/reason"][i] = REASONS.index(o.reason)
    return out


def _meta(obs: Observation, results: list[tuple[Attempt, Outcome]], renderer: str
          ) -> dict[str, Any]:
    return {"bodies": [{"body": b.body, "kind": b.kind, "name": b.name} for b in obs.bodies],
            "task_state": obs.task_state, "renderer": renderer,
            "attempts": [{"reason": o.reason, "details": o.details} for _, o in results]}


def record_episode(cfg: GenConfig, index: int, library: ObjectLibrary | None = None
                   ) -> EpisodeRecord:
    """Make episode ``index`` of the dataset ``cfg`` (``library``: objects, memoised)."""
    seed = episode_seed(cfg.seed, cfg.task, cfg.split, index)
    task_cfg = cfg.task_config()
    with SimEnv(task_cfg.sim) as env:
        scene = build_scene(env, task_cfg, seed, library)
        obs = observe(scene)
        results = _attempts(scene, cfg, seed)
        arrays = {**_observation_arrays(obs), **_body_arrays(obs.bodies),
                  "episode/target_body": np.int32(scene.target), "episode/seed": np.int64(seed),
                  **_target_arrays(scene), **_attempt_arrays(results, cfg.attempts)}
        meta = _meta(obs, results, env.renderer)
    return EpisodeRecord(index, seed, _conform(cfg, arrays), meta)


def _conform(cfg: GenConfig, arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The arrays in schema order, cast to the schema's dtypes; shapes checked."""
    out = {}
    for spec in schema(cfg):
        a = np.array(arrays[spec.name], dtype=spec.dtype, order="C")
        if a.shape != spec.shape:
            raise ValueError(f"{spec.name}: made shape {a.shape}, schema says {spec.shape}")
        out[spec.name] = a
    return out
