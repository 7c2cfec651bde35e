"""The zarr store: layout, shards and chunks, commits, and episodes regenerated exactly."""

import numpy as np
import pytest
import zarr

from p2p_data.generation.config import stored_config
from p2p_data.generation.episode import record_episode
from p2p_data.seeding import episode_seed
from p2p_data.store.commits import remove_marker
from p2p_data.store.episodes import (
    ZARR_DIR,
    committed_episodes,
    open_store,
    read_arrays,
    write_shard,
)
from p2p_data.store.schema import FORMAT, SCHEMA_VERSION


def test_layout_is_a_plain_zarr_v3_group(block_store):
    root = zarr.open_group(block_store / ZARR_DIR, mode="r")
    assert root.metadata.zarr_format == 3
    assert root.attrs["format"] == FORMAT and root.attrs["schema_version"] == SCHEMA_VERSION
    assert root.attrs["config"]["task"] == "block-insertion"
    rgb = root["captures/rgb"]
    assert rgb.shape == (4, 3, 24, 32, 3) and rgb.shards == (2, 3, 24, 32, 3)
    assert rgb.chunks == (1, 3, 24, 32, 3)
    assert root["bodies/T_world_body"].chunks == (2, 16, 4, 4)  # small: one chunk per shard
    # one file per array per shard, never one per episode
    files = list((block_store / ZARR_DIR / "captures" / "rgb" / "c").rglob("*"))
    assert sorted(f.relative_to(block_store / ZARR_DIR).as_posix() for f in files
                  if f.is_file()) == ["captures/rgb/c/0/0/0/0/0", "captures/rgb/c/1/0/0/0/0"]


def test_stored_episodes_regenerate_exactly(block_store):
    store = open_store(block_store, mode="r")
    entry = committed_episodes(store)[3]
    assert entry["seed"] == episode_seed(0, "block-insertion", "train", 3)
    again = record_episode(stored_config(store), 3)  # from the stored config and the index alone
    stored = read_arrays(store, 3)
    assert set(stored) == set(again.arrays)
    for name, a in again.arrays.items():
        assert stored[name].dtype == a.dtype and stored[name].tobytes() == a.tobytes(), name
    assert again.meta == entry["meta"]
    assert entry["meta"]["attempts"][0]["reason"] == "success"  # the oracle's demo
    assert stored["attempts/reward"][0] == 1.0


def test_an_episode_is_visible_only_through_its_marker(block_store, tmp_path):
    import shutil
    copy = tmp_path / "s"
    shutil.copytree(block_store, copy)
    store = open_store(copy)
    assert sorted(committed_episodes(store)) == [0, 1, 2, 3]
    remove_marker(copy, 1)
    assert sorted(committed_episodes(store)) == [0, 1]


def test_write_shard_takes_exactly_the_shards_episodes(block_store, tmp_path):
    import shutil
    copy = tmp_path / "s"
    shutil.copytree(block_store, copy)
    store = open_store(copy)
    rec = record_episode(stored_config(store), 2)
    with pytest.raises(ValueError, match=r"shard 1 holds episodes \[2, 3\]"):
        write_shard(store, 1, [rec])
    assert np.array_equal(read_arrays(store, 2)["captures/rgb"], rec.arrays["captures/rgb"])
