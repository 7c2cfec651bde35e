"""One episode, made from its config and index alone, as the arrays of the store's schema.

:func:`record_episode` builds the task scene for ``episode_seed(seed, task, split, index)``,
renders its captures and object view, and runs the episode's attempts: the oracle's
demonstration for block insertion, random exploration (:mod:`p2p_data.tasks.explorer`, from a
Generator seeded with ``[seed, EXPLORER_STREAM]``) for shelf placing. Nothing else enters,
so an episode is the same in any process, at any worker count, in any order.

A caller may pass another :class:`AttemptSource` (a policy's trial and error: ``p2p-bench
trials``); it gets the same Generator, and the store records its ``name``.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.errors import UserError
from p2p_data.generation.config import GenConfig
from p2p_data.geometry import pose_to_matrix
from p2p_data.seeding import episode_seed
from p2p_data.sim.attempt import Attempt, Outcome
from p2p_data.sim.state import BodyRecord
from p2p_data.sim.world import SimEnv
from p2p_data.store.schema import (
    BODY_KINDS,
    MAX_BODIES,
    REASONS,
    EpisodeRecord,
    encode_depth,
    schema,
)
from p2p_data.tasks import Observation, Scene, observe

EXPLORER_STREAM = 0x65787031
"""Second word of the explorer Generator's seed, so its draws never repeat the scene's."""
EXPLORER = "explorer"
"""The name of the default attempt source, the task's own (:meth:`Task.stored_attempts`)."""


class AttemptSource(Protocol):
    """Chooses up to ``n`` attempts in a built scene and runs each (from the scene's
    snapshot); picklable where generation runs in worker processes."""

    name: str
    """What chose the attempts, recorded in the store (``attempts_by``)."""

    def __call__(self, scene: Scene, n: int, rng: np.random.Generator
                 ) -> list[tuple[Attempt, Outcome]]: ...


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


def _attempts(scene: Scene, cfg: GenConfig, seed: int, source: AttemptSource | None
              ) -> list[tuple[Attempt, Outcome]]:
    if cfg.attempts == 0:
        return []
    rng = np.random.default_rng([seed, EXPLORER_STREAM])
    if source is None:
        return cfg.task_spec.stored_attempts(scene, cfg.attempts, rng)
    return source(scene, cfg.attempts, rng)[:cfg.attempts]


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


def record_episode(cfg: GenConfig, index: int, library: ObjectLibrary | None = None,
                   source: AttemptSource | None = None) -> EpisodeRecord:
    """Make episode ``index`` of the dataset ``cfg`` (``library``: objects, memoised;
    ``source``: who chooses the attempts, the task's explorer by default)."""
    seed = episode_seed(cfg.seed, cfg.task, cfg.split, index)
    task_cfg = cfg.task_config()
    with SimEnv(task_cfg.sim) as env:
        scene = cfg.task_spec.build_scene(env, task_cfg, seed, library)
        obs = observe(scene)
        results = _attempts(scene, cfg, seed, source)
        arrays = {**_observation_arrays(obs), **_body_arrays(obs.bodies),
                  "episode/target_body": np.int32(scene.target), "episode/seed": np.int64(seed),
                  **scene.target_arrays(), **_attempt_arrays(results, cfg.attempts)}
        meta = _meta(obs, results, env.renderer)
    return EpisodeRecord(index, seed, _conform(cfg, arrays), meta)


def _conform(cfg: GenConfig, arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The arrays in schema order, cast to the schema's dtypes; shapes checked."""
    out = {}
    for spec in schema(cfg.layout()):
        a = np.array(arrays[spec.name], dtype=spec.dtype, order="C")
        if a.shape != spec.shape:
            raise ValueError(f"{spec.name}: made shape {a.shape}, schema says {spec.shape}")
        out[spec.name] = a
    return out


class EpisodeFailed(UserError):
    """An episode could not be made; the message names it and its seed."""


def make_unit(cfg: GenConfig, indices: list[int], source: AttemptSource | None = None
              ) -> list[EpisodeRecord]:
    """Make the episodes ``indices`` of ``cfg``, sharing one object library."""
    library = cfg.task_spec.library(cfg.task_config())
    records = []
    for i in indices:
        try:
            records.append(record_episode(cfg, i, library, source))
        except Exception as exc:
            seed = episode_seed(cfg.seed, cfg.task, cfg.split, i)
            raise EpisodeFailed(f"episode {i} (seed {seed}) could not be made: "
                                f"{type(exc).__name__}: {exc}. Committed shards are kept; "
                                f"reproduce with p2p_data.generation.episode."
                                f"record_episode(config, {i}) and report it") from exc
    return records
