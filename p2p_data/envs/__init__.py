"""Gymnasium environments of the two tasks: ``pick2place/Shelf-v0`` and
``pick2place/BlockInsertion-v0``.

Importing this module registers both ids (or name the module in the id:
``gymnasium.make("p2p_data.envs:pick2place/Shelf-v0")``)::

    import gymnasium
    import p2p_data.envs  # noqa: F401

    env = gymnasium.make("pick2place/BlockInsertion-v0", distribution="ood")
    obs, info = env.reset(seed=3)        # test episode 3's scene: its captures and object view
    obs, reward, terminated, truncated, info = env.step(action)   # one attempt; always ends

An episode is one scene and one attempt (the benchmarks' protocol): :class:`Pick2PlaceEnv`
documents the spaces, seeding and what ``info`` holds.
"""

from __future__ import annotations

import gymnasium

from p2p_data.envs.pick_place import Pick2PlaceEnv

ENV_IDS = {"pick2place/Shelf-v0": "shelf", "pick2place/BlockInsertion-v0": "block-insertion"}
"""Gymnasium id -> task name (:data:`p2p_data.tasks.TASKS`)."""

__all__ = ["ENV_IDS", "Pick2PlaceEnv", "register_envs"]


def register_envs() -> None:
    """Register every id of :data:`ENV_IDS` with Gymnasium (again is harmless)."""
    for env_id, task in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id, entry_point=Pick2PlaceEnv, kwargs={"task": task})


register_envs()
