"""How a model ranks the attempts that were tried in a scene: a check of choosing that
needs no simulator.

For each scene with at least one successful and one failed stored attempt, the model
scores every attempt's chosen pixel (its map for the attempt's view and object volume);
``top1`` counts the scenes whose highest-scored attempt succeeded, ``chance`` what picking
an attempt at random would give (the sum of the scenes' success shares), and ``auc`` is the
mean over scenes of the share of (success, failure) pairs the model orders correctly. A
model can rank tried attempts well and still fail when it decides: the policy's argmax runs
over every candidate placement, most of them never tried.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from p2p_models.pick2place.training import MapSample


@dataclass(frozen=True)
class AttemptRanking:
    """The measure (module docstring) over ``scenes`` scenes with a success and a failure."""

    scenes: int
    top1: int
    chance: float
    auc: float
    """NaN when no scene has both a success and a failure."""


@torch.no_grad()
def attempt_logits(model: torch.nn.Module, samples: Sequence[MapSample]) -> np.ndarray:
    """(N,) each attempt's logit at its chosen pixel, in eval mode."""
    was = model.training
    model.eval()
    out = np.array([float(model.scores(s.depth[None], s.volume[None])[0, 0, s.uv[1], s.uv[0]])
                    for s in samples])
    model.train(was)
    return out


def rank_attempts(model: torch.nn.Module, episodes: Sequence[Sequence[MapSample]]
                  ) -> AttemptRanking:
    """The measure (module docstring) over ``episodes`` (each a scene's attempt samples)."""
    top1, chance, aucs = 0, 0.0, []
    for ep in episodes:
        reward = np.array([s.reward for s in ep])
        if not (reward.max() >= 1.0 > reward.min()):
            continue
        logit = attempt_logits(model, ep)
        top1 += int(reward[int(np.argmax(logit))] >= 1.0)
        chance += float((reward >= 1.0).mean())
        pos, neg = logit[reward >= 1.0], logit[reward < 1.0]
        aucs.append(float((pos[:, None] > neg[None]).mean()
                          + 0.5 * (pos[:, None] == neg[None]).mean()))
    return AttemptRanking(len(aucs), top1, chance, float(np.mean(aucs)) if aucs else np.nan)
