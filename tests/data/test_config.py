"""Config dataclasses: JSON round trips, unknown keys and validation."""

import dataclasses

import pytest

from p2p_data.config import from_dict, from_json, to_dict, to_json
from p2p_data.errors import ConfigError
from p2p_data.generation.config import GenConfig
from p2p_data.sim.captures import CaptureConfig
from p2p_data.sim.world import SimConfig
from p2p_data.tasks.shelf_scene import ShelfTaskConfig


def test_nested_config_round_trips_through_json():
    cfg = ShelfTaskConfig(n_objects_test=(2, 3),
                          capture=CaptureConfig(n_views=12, elevations_deg=(20.0, 50.0)),
                          sim=SimConfig(renderer="tiny"))
    back = from_json(ShelfTaskConfig, to_json(cfg))
    assert back == cfg
    assert isinstance(back.capture.elevations_deg, tuple)


def test_configs_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        GenConfig().n = 3  # type: ignore[misc]


def test_unknown_keys_are_named():
    data = to_dict(ShelfTaskConfig())
    data["capture"]["resolution"] = 3
    with pytest.raises(ConfigError, match=r"config\.capture: unknown keys \['resolution'\]"):
        from_dict(ShelfTaskConfig, data)


def test_validation_names_the_field():
    with pytest.raises(ConfigError, match="unknown task 'shelfs'"):
        GenConfig(task="shelfs")
    with pytest.raises(ConfigError, match="n must be >= 1"):
        GenConfig(n=0)
