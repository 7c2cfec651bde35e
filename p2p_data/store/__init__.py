"""The episode store, a leaf: zarr v3 arrays with a leading episode axis, commits, Dataset.

``schema`` (every array, its dtype, shape, unit and frame; the store's layout; outcome codes;
the episode record), ``episodes`` (create, open, write shards, read), ``commits`` (checksummed
markers), ``location`` (folders and fsspec URLs), ``locks`` (the writer lock), ``dataset``
(:class:`EpisodeDataset`, torch) and ``inspection`` (``p2p-data info`` / ``verify``).
Nothing here imports the simulator or a task: reading a dataset needs numpy, zarr and torch.
"""

from __future__ import annotations

from typing import Any

from p2p_data.store.episodes import (
    Store,
    committed_episodes,
    create_store,
    is_store,
    open_store,
    read_arrays,
    write_shard,
)
from p2p_data.store.location import Location
from p2p_data.store.schema import (
    BODY_KINDS,
    REASONS,
    ArraySpec,
    EpisodeRecord,
    StoreLayout,
    schema,
)

__all__ = ["BODY_KINDS", "REASONS", "ArraySpec", "EpisodeDataset", "EpisodeRecord", "Location",
           "Store", "StoreLayout", "committed_episodes", "create_store", "is_store",
           "open_store", "read_arrays", "schema", "write_shard"]


def __getattr__(name: str) -> Any:
    if name == "EpisodeDataset":  # torch: imported on first use only
        from p2p_data.store.dataset import EpisodeDataset
        return EpisodeDataset
    raise AttributeError(f"module 'p2p_data.store' has no attribute {name!r}")
