"""pick2place data: simulated pick-and-place tasks, episode stores and torch Datasets.

Subpackages, lowest first: ``store`` (the episode store and :class:`EpisodeDataset`, a leaf
that imports no simulator), ``assets`` (meshes, object sets, task bodies), ``sim`` (the
pybullet world, gripper, cameras, attempts), ``tasks`` (the task registry: scenes, success,
demonstrators, explorers), ``generation`` (datasets from configs), ``viz`` and ``interop``
(pictures, transforms.json) and ``cli`` (``p2p-gen``, ``p2p-data``). Shared conventions:
``geometry`` (frames and units), ``camera``, ``config``, ``errors``, ``seeding``,
``version``.

``from p2p_data import EpisodeDataset`` imports torch on first use only.
"""

from __future__ import annotations

from typing import Any

__all__ = ["EpisodeDataset"]


def __getattr__(name: str) -> Any:
    if name == "EpisodeDataset":
        from p2p_data.store.dataset import EpisodeDataset
        return EpisodeDataset
    raise AttributeError(f"module 'p2p_data' has no attribute {name!r}")
