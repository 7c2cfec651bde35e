"""pick2place data: simulated pick-and-place tasks, episode stores and torch Datasets.

``from p2p_data import EpisodeDataset`` imports torch on first use only.
"""

from __future__ import annotations

from typing import Any

__all__ = ["EpisodeDataset"]


def __getattr__(name: str) -> Any:
    if name == "EpisodeDataset":
        from p2p_data.dataset import EpisodeDataset
        return EpisodeDataset
    raise AttributeError(f"module 'p2p_data' has no attribute {name!r}")
