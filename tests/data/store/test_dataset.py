"""EpisodeDataset: committed episodes as tensors, through DataLoader workers and the cache."""

import shutil

import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

from p2p_data import EpisodeDataset
from p2p_data.errors import UserError
from p2p_data.store.commits import remove_marker
from p2p_data.store.episodes import open_store, read_arrays
from p2p_data.store.schema import decode_depth


def test_items_hold_the_stored_episode(block_store):
    ds = EpisodeDataset(block_store)
    assert len(ds) == 4
    item = ds[2]
    raw = read_arrays(open_store(block_store, mode="r"), 2)
    assert item["captures/rgb"].shape == (3, 24, 32, 3) and item["captures/rgb"].dtype == \
        torch.uint8
    assert item["captures/depth"].dtype == torch.float32
    assert np.array_equal(item["captures/depth"].numpy(), decode_depth(raw["captures/depth"]))
    assert np.array_equal(item["bodies/T_world_body"].numpy(), raw["bodies/T_world_body"])
    assert item["captures/K"].shape == (3, 3) and int(item["episode/index"]) == 2
    assert int(item["episode/seed"]) == ds.episode_meta(2)["seed"]
    with pytest.raises(IndexError):
        ds[4]


def test_dataloader_workers_and_cache_give_the_same_items(block_store):
    ds = EpisodeDataset(block_store, keys=["captures/depth", "attempts/T_place"])
    direct = [ds[i] for i in range(len(ds))]
    assert set(direct[0]) == {"captures/depth", "attempts/T_place", "captures/K",
                              "object_view/K", "episode/index"}
    for source in (ds, EpisodeDataset(block_store, keys=ds.keys, cache=True)):
        loader = DataLoader(source, batch_size=2, num_workers=2)
        batches = list(loader)
        depth = torch.cat([b["captures/depth"] for b in batches])
        assert torch.equal(depth, torch.stack([d["captures/depth"] for d in direct]))


def test_only_committed_episodes_are_items(block_store, tmp_path):
    copy = tmp_path / "s"
    shutil.copytree(block_store, copy)
    remove_marker(copy, 0)
    ds = EpisodeDataset(copy)
    assert len(ds) == 2 and int(ds[0]["episode/index"]) == 2


def test_unknown_keys_are_named(block_store):
    with pytest.raises(UserError, match="no arrays \\['captures/normals'\\]"):
        EpisodeDataset(block_store, keys=["captures/normals"])
