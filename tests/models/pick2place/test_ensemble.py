"""The ensemble's logits are its members' mean, and the policy ranks with it unchanged."""

import numpy as np
import pytest
import torch
from test_policy import INTR, _episode

from p2p_data.errors import UserError
from p2p_models.pick2place.affordance import AffordanceConfig, AffordanceModel
from p2p_models.pick2place.ensemble import EnsembleModel
from p2p_models.pick2place.policy import rank_placements

CFG = AffordanceConfig(tsdf_resolution=16, view_channels=4, kernels=2)


def _model(seed: int) -> AffordanceModel:
    torch.manual_seed(seed)
    return AffordanceModel(CFG).eval()


@torch.no_grad()
def test_logits_are_the_members_mean_on_maps_and_grids():
    a, b = _model(0), _model(1)
    ens = EnsembleModel([a, b]).eval()
    depth, tsdf = torch.rand(2, 24, 32) + 0.5, torch.rand(3, 16, 16, 16) * 2 - 1
    for up in (True, False):
        want = (a.scores(depth, tsdf, upsample=up) + b.scores(depth, tsdf, upsample=up)) / 2
        assert torch.allclose(ens.scores(depth, tsdf, upsample=up), want, atol=1e-6)
    kernels = ens.object(tsdf)
    assert kernels.shape[:2] == (3, 2)
    # a slice of orientations keeps every member's kernels
    assert torch.allclose(ens.scores(depth, kernels=kernels[1:2]),
                          ens.scores(depth, tsdf[1:2]), atol=1e-6)
    grid = ens.scores(depth, kernels=kernels, upsample=False)
    assert torch.allclose(ens.upsample(grid, (24, 32)), ens.scores(depth, kernels=kernels),
                          atol=1e-6)


@torch.no_grad()
def test_an_ensemble_of_one_model_twice_ranks_as_the_model():
    model = _model(0)
    ens = EnsembleModel([model, model]).eval()
    tsdf, grasps, cam, views, _ = _episode()
    depths = (0.5 + 0.1 * np.random.default_rng(0).random((3, 32, 40))).astype(np.float32)
    vols = torch.rand(len(grasps), 16, 16, 16) * 2 - 1
    one = rank_placements(model, depths, views, INTR, grasps, tsdf, cam, top=5,
                          volumes=vols, chunk=2)
    two = rank_placements(ens, depths, views, INTR, grasps, tsdf, cam, top=5,
                          volumes=vols, chunk=2)
    assert [(p.view, p.grasp, p.uv) for p in one] == [(p.view, p.grasp, p.uv) for p in two]
    for p, q in zip(one, two, strict=True):
        assert p.score == pytest.approx(q.score, abs=1e-5)
        assert np.allclose(p.T_place, q.T_place, atol=1e-6)


def test_members_of_other_configs_or_too_few_are_refused():
    with pytest.raises(UserError, match="2 or more members"):
        EnsembleModel([_model(0)])
    other = AffordanceModel(AffordanceConfig(tsdf_resolution=16, view_channels=8, kernels=2))
    with pytest.raises(UserError, match="share one model config"):
        EnsembleModel([_model(0), other])
