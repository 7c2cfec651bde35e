"""Config dataclasses: JSON round trips, unknown keys and validation."""

import dataclasses
from pathlib import Path

import pytest

from p2p_data.captures import CaptureConfig
from p2p_data.config import from_dict, from_json, to_dict, to_json
from p2p_data.errors import ConfigError
from p2p_data.generate import GenConfig
from p2p_data.sim import SimConfig


def test_nested_config_round_trips_through_json():
    cfg = GenConfig(n=7, split="test", seed=11, out=Path("/tmp/x"),
                    capture=CaptureConfig(n_views=12, elevations_deg=(20.0, 50.0)),
                    sim=SimConfig(renderer="tiny"))
    back = from_json(GenConfig, to_json(cfg))
    assert back == cfg
    assert isinstance(back.capture.elevations_deg, tuple) and isinstance(back.out, Path)


def test_configs_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        GenConfig().n = 3  # type: ignore[misc]


def test_unknown_keys_are_named():
    data = to_dict(GenConfig())
    data["capture"]["resolution"] = 3
    with pytest.raises(ConfigError, match=r"config\.capture: unknown keys \['resolution'\]"):
        from_dict(GenConfig, data)


def test_validation_names_the_field():
    with pytest.raises(ConfigError, match="unknown task 'shelfs'"):
        GenConfig(task="shelfs")
    with pytest.raises(ConfigError, match="n must be >= 1"):
        GenConfig(n=0)
