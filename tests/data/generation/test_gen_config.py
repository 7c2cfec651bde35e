"""The generation config: task defaults, settings, shards, and the task config it implies."""

import pytest

from p2p_data.config import from_json, to_json
from p2p_data.errors import ConfigError
from p2p_data.generation.config import GenConfig
from p2p_data.tasks.block_insertion import BlockTaskConfig
from p2p_data.tasks.shelf_scene import SHELF_CAPTURE, ShelfTaskConfig


def test_task_defaults():
    shelf, block = GenConfig(task="shelf"), GenConfig(task="block-insertion")
    assert (shelf.setting, shelf.attempts) == ("full", 0)
    assert (block.setting, block.attempts) == ("id", 1)


def test_settings_map_onto_the_task_config():
    limited = GenConfig(task="shelf", setting="limited").task_config()
    assert isinstance(limited, ShelfTaskConfig) and limited.limited_workspace
    ood = GenConfig(task="block-insertion", setting="ood").task_config()
    assert isinstance(ood, BlockTaskConfig) and ood.distribution == "ood"


def test_capture_options_resize_the_task_rig():
    cap = GenConfig(task="shelf", views=6, width=64, height=48).task_config().capture
    assert (cap.n_views, cap.width, cap.height) == (6, 64, 48)
    assert cap.elevations_deg == SHELF_CAPTURE.elevations_deg  # the shelf's rig is kept


def test_shards_cover_the_episodes_once():
    cfg = GenConfig(n=70, episodes_per_shard=32)
    assert cfg.n_shards == 3
    covered = [i for k in range(cfg.n_shards) for i in cfg.shard_range(k)]
    assert covered == list(range(70))


def test_round_trip_and_validation():
    cfg = GenConfig(task="block-insertion", setting="ood", n=5, seed=3, views=3)
    assert from_json(GenConfig, to_json(cfg)) == cfg
    with pytest.raises(ConfigError, match="setting 'ood' is not one of shelf's"):
        GenConfig(task="shelf", setting="ood")
    with pytest.raises(ConfigError, match="multiple of the number of elevation rings"):
        GenConfig(views=7)
    with pytest.raises(ConfigError, match="renderer must be resolved"):
        GenConfig(renderer="auto")
    with pytest.raises(ConfigError, match="stores at most 1 attempt"):
        GenConfig(task="block-insertion", attempts=3)
