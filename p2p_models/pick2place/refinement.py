"""Coarse-to-fine insertion directions: score a coarse set of views, then look closer.

A steep slot must be entered within a few degrees of its normal (block insertion: 5 degrees
off fails on out-of-distribution tilts), and an even set of directions that fine would need
about a thousand views. Instead, after the coarse views of
:func:`p2p_models.pick2place.candidates.make_candidates` are scored, ``rounds`` rounds each
take the ``keep`` best-scoring directions so far and render ``ring`` new views on a ring
``step_deg`` around each (the scene representation renders any view); the ring's radius
halves every round (6, 3, 1.5, 0.75 degrees by default), so the best direction ends within
about a degree of the best one the scorer can tell.

A **view scorer** maps views to one number each, higher better: for Pick2Place the best logit
of any (grasp, pixel) in the view (:func:`model_view_scores`); for ``oracle-choice`` ground
truth's closeness of the view's best placement to the goal
(:mod:`p2p_bench.methods.oracle`). Both refine the same way, from the same coarse views.

Views rendered and scored per decision: ``V + rounds * keep * ring`` (block insertion: 128
coarse + 4 x 3 x 6 = 200).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
import torch

from p2p_models.pick2place.affordance import AffordanceModel
from p2p_models.pick2place.candidates import Candidates, RefineConfig
from p2p_models.scene.views import ring_directions, view_pose

ViewScorer = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""``(depths (V, H, W) m, views (V, 4, 4) T_world_V) -> (V,)`` scores, higher better."""


def refine(c: Candidates, scorer: ViewScorer, cfg: RefineConfig
           ) -> tuple[Candidates, np.ndarray]:
    """The candidates with the refined views appended, and every view's score (V',)."""
    dirs, views, depths = [c.directions], [c.views], [c.depths]
    scores = [np.asarray(scorer(c.depths, c.views), float)]
    step = cfg.step_deg
    for _ in range(cfg.rounds):
        all_dirs, all_scores = np.concatenate(dirs), np.concatenate(scores)
        best = np.argsort(-all_scores, kind="stable")[: cfg.keep]
        new = np.concatenate([ring_directions(all_dirs[i], step, cfg.ring, cfg.max_z)
                              for i in best])
        if len(new) == 0:
            break
        T = np.stack([view_pose(c.view_target, d, c.view_distance) for d in new])
        D = np.stack([c.view_depth(t) for t in T])
        dirs.append(new), views.append(T), depths.append(D)
        scores.append(np.asarray(scorer(D, T), float))
        step /= 2
    out = replace(c, directions=np.concatenate(dirs), views=np.concatenate(views),
                  depths=np.concatenate(depths))
    return out, np.concatenate(scores)


def model_view_scores(model: AffordanceModel, kernels: torch.Tensor, chunk: int = 16
                      ) -> ViewScorer:
    """Pick2Place's view scorer: each view's best logit over grasps and pixels with depth."""
    @torch.no_grad()
    def score(depths: np.ndarray, views: np.ndarray) -> np.ndarray:
        out = []
        for v0 in range(0, len(depths), chunk):
            d = torch.as_tensor(depths[v0:v0 + chunk], dtype=torch.float32)
            s = model.scores(d, kernels=kernels)
            s = torch.where((d > 0)[:, None], s, torch.full_like(s, -torch.inf))
            out.append(s.flatten(1).max(dim=1).values.numpy())
        return np.concatenate(out) if out else np.zeros(0)
    return score


def top_views(c: Candidates, scores: np.ndarray, n: int) -> Candidates:
    """The candidates restricted to their ``n`` best-scoring views, best first."""
    keep = np.argsort(-scores, kind="stable")[:n]
    return replace(c, directions=c.directions[keep], views=c.views[keep],
                   depths=c.depths[keep])
