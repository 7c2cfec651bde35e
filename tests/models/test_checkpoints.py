"""Affordance checkpoints: weights, config, seeds and dataset identity round-trip."""

import pytest
import torch

from p2p_data.errors import UserError
from p2p_data.store.episodes import open_store
from p2p_models.checkpoints import DatasetIdentity, load_affordance, save_affordance
from p2p_models.pick2place.affordance import AffordanceConfig, AffordanceModel


def test_round_trip_keeps_weights_config_seeds_and_data(block_store, tmp_path):
    model = AffordanceModel(AffordanceConfig(view_channels=8, kernels=2))
    ident = DatasetIdentity.of(block_store)
    assert ident.config_sha256 == open_store(block_store, mode="r").attrs["config_sha256"]
    assert ident.episodes == 4
    path = tmp_path / "ckpt.pt"
    save_affordance(path, model, {"train": 3}, [ident], {"steps": 10}, {"loss": 0.5})
    back, ckpt = load_affordance(path)
    assert back.cfg == model.cfg and ckpt["seeds"] == {"train": 3}
    assert ckpt["datasets"] == [ident] and ckpt["training"] == {"steps": 10}
    depth, tsdf = torch.rand(1, 24, 32) + 0.5, torch.rand(2, 32, 32, 32)
    with torch.no_grad():
        assert torch.equal(model.eval().scores(depth, tsdf), back.scores(depth, tsdf))


def test_other_files_are_refused(tmp_path):
    with pytest.raises(UserError, match="no affordance checkpoint"):
        load_affordance(tmp_path / "none.pt")
    torch.save({"kind": "p2p-shell-unet"}, tmp_path / "shell.pt")
    with pytest.raises(UserError, match="holds no affordance checkpoint: its kind is "
                                        "'p2p-shell-unet'"):
        load_affordance(tmp_path / "shell.pt")
