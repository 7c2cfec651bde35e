"""Affordance checkpoints: weights, config, seeds and dataset identity round-trip."""

import pytest
import torch

from p2p_data.config import to_dict
from p2p_data.errors import UserError
from p2p_data.store.episodes import open_store
from p2p_models.checkpoints import (
    DatasetIdentity,
    file_sha256,
    load_affordance,
    load_placer,
    save_affordance,
    save_ensemble,
)
from p2p_models.pick2place.affordance import AffordanceConfig, AffordanceModel
from p2p_models.pick2place.candidates import CandidateConfig
from p2p_models.pick2place.ensemble import EnsembleModel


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


def _member(path, ident, seed, training):
    torch.manual_seed(seed)
    model = AffordanceModel(AffordanceConfig(view_channels=8, kernels=2))
    save_affordance(path, model, {"train": seed}, [ident], training)
    return model.eval()


def test_an_ensemble_checkpoint_scores_as_its_members_mean(block_store, tmp_path):
    ident = DatasetIdentity.of(block_store)
    cell = {"episodes": 10, "candidates": to_dict(CandidateConfig.for_task("shelf")),
            "shell_sha256": None}
    a = _member(tmp_path / "a.pt", ident, 0, cell)
    b = _member(tmp_path / "b.pt", ident, 1, cell)
    save_ensemble(tmp_path / "e.pt", [tmp_path / "a.pt", tmp_path / "b.pt"])
    ens, ckpt = load_placer(tmp_path / "e.pt")
    assert isinstance(ens, EnsembleModel) and ckpt["datasets"] == [ident]
    assert ckpt["training"]["ensemble"] == [str(tmp_path / "a.pt"), str(tmp_path / "b.pt")]
    assert [m["sha256"] for m in ckpt["members"]] == [
        file_sha256(tmp_path / "a.pt"), file_sha256(tmp_path / "b.pt")]
    depth, tsdf = torch.rand(1, 24, 32) + 0.5, torch.rand(2, 32, 32, 32)
    with torch.no_grad():
        want = (a.scores(depth, tsdf) + b.scores(depth, tsdf)) / 2
        assert torch.allclose(ens.scores(depth, tsdf), want, atol=1e-6)
    single, _ = load_placer(tmp_path / "a.pt")
    assert type(single) is AffordanceModel


def test_an_ensemble_of_two_cells_is_refused(block_store, tmp_path):
    ident = DatasetIdentity.of(block_store)
    _member(tmp_path / "a.pt", ident, 0, {"episodes": 10})
    _member(tmp_path / "b.pt", ident, 1, {"episodes": 100})
    with pytest.raises(UserError, match="trained on other episodes"):
        save_ensemble(tmp_path / "e.pt", [tmp_path / "a.pt", tmp_path / "b.pt"])
    with pytest.raises(UserError, match="2 or more"):
        save_ensemble(tmp_path / "e.pt", [tmp_path / "a.pt"])
    with pytest.raises(UserError, match="no affordance checkpoint"):
        load_placer(tmp_path / "none.pt")


def test_members_whose_candidates_differ_only_by_a_later_default_make_one_cell(
        block_store, tmp_path):
    """A checkpoint recorded before a candidates field existed was built with its default
    (the seed-0 shelf retrain has no ``seat_search``; seed 2, trained later, has None)."""
    ident = DatasetIdentity.of(block_store)
    now = to_dict(CandidateConfig.for_task("shelf"))
    older = {k: v for k, v in now.items() if k != "seat_search"}
    _member(tmp_path / "a.pt", ident, 0, {"episodes": 10, "candidates": older})
    _member(tmp_path / "b.pt", ident, 1, {"episodes": 10, "candidates": now})
    save_ensemble(tmp_path / "e.pt", [tmp_path / "a.pt", tmp_path / "b.pt"])
    other = {**now, "press": now["press"] + 0.004}
    _member(tmp_path / "c.pt", ident, 2, {"episodes": 10, "candidates": other})
    with pytest.raises(UserError, match="trained on other candidates"):
        save_ensemble(tmp_path / "e.pt", [tmp_path / "a.pt", tmp_path / "c.pt"])


def test_load_placer_refuses_other_kinds_naming_both_it_reads(tmp_path):
    torch.save({"kind": "p2p-shell-unet"}, tmp_path / "shell.pt")
    with pytest.raises(UserError, match="its kind is 'p2p-shell-unet', not 'p2p-affordance' "
                                        "or 'p2p-affordance-ensemble'"):
        load_placer(tmp_path / "shell.pt")
