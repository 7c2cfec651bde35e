"""The ranking of tried attempts against known orders."""

import math

import numpy as np
import torch

from p2p_models.pick2place.attempt_ranking import rank_attempts
from p2p_models.pick2place.training import MapSample


class DepthIsLogit(torch.nn.Module):
    """A stand-in model whose map is its view: an attempt's logit is its depth pixel."""

    def scores(self, depths: torch.Tensor, volumes: torch.Tensor) -> torch.Tensor:
        return depths[:, None].expand(-1, len(volumes), -1, -1)


def _attempt(logit: float, reward: float) -> MapSample:
    depth = torch.zeros(4, 5)
    depth[2, 3] = logit
    z = torch.zeros((0, 2, 2, 2))
    return MapSample(depth, torch.zeros(2, 2, 2), (3, 2), reward, False, z, torch.zeros(0, 4, 5))


def test_a_model_that_scores_the_successes_highest_ranks_every_scene_right():
    scenes = [[_attempt(0.9, 1.0), _attempt(0.1, 0.0), _attempt(0.2, 0.0)],
              [_attempt(-1.0, 0.0), _attempt(2.0, 1.0), _attempt(1.5, 1.0), _attempt(0.0, 0.0)]]
    got = rank_attempts(DepthIsLogit(), scenes)
    assert (got.scenes, got.top1, got.auc) == (2, 2, 1.0)
    assert math.isclose(got.chance, 1 / 3 + 2 / 4)


def test_a_reversed_model_ranks_none_right_and_one_sided_scenes_are_left_out():
    scenes = [[_attempt(0.1, 1.0), _attempt(0.9, 0.0)],
              [_attempt(0.3, 0.0), _attempt(0.5, 0.0)],  # no success: nothing to rank
              [_attempt(0.3, 1.0)]]  # no failure
    got = rank_attempts(DepthIsLogit(), scenes)
    assert (got.scenes, got.top1, got.auc) == (1, 0, 0.0)
    assert np.isnan(rank_attempts(DepthIsLogit(), scenes[1:]).auc)


def test_ties_count_half():
    got = rank_attempts(DepthIsLogit(), [[_attempt(0.5, 1.0), _attempt(0.5, 0.0)]])
    assert got.auc == 0.5
