"""Benchmark: one Pick2Place training sample's forward and backward pass, per object encoder.

A block-insertion demonstration's loss touches about 17 object volumes (its own, 2 other
picks, 6 rolls, 8 mined pairs) and 9 views (its own and 8 mined pairs') of the real sizes
(48^3 volumes, 120 x 160 views). This times the model's scoring of them, forward and
backward, for the object encoder's in-plane stride 1 (the first design) and 2
(:attr:`p2p_models.pick2place.affordance.AffordanceConfig.object_stride`), best of
``repeats``, in one run, and prints the ratio.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from p2p_bench.micro.timing import best_of
from p2p_models.pick2place.affordance import AffordanceConfig, AffordanceModel


@dataclass(frozen=True)
class TrainStepResult:
    seconds: dict[int, float]
    """Object stride -> seconds per sample (forward and backward)."""
    volumes: int
    views: int
    resolution: int


def _sample_pass(model: AffordanceModel, depth: torch.Tensor, vols: torch.Tensor,
                 own: int) -> None:
    """Scores of the label's view with ``own`` volumes and of the other views paired with
    the other volumes, then their gradients."""
    model.zero_grad()
    loss = model.scores(depth[:1], vols[:own]).mean()
    loss = loss + model.pair_scores(depth[1:], vols[own:own + len(depth) - 1]).mean()
    loss.backward()


def run_train_step_bench(volumes: int = 17, views: int = 9, resolution: int = 48,
                         height: int = 120, width: int = 160, repeats: int = 3,
                         seed: int = 0) -> TrainStepResult:
    """Seconds per sample for object strides 1 and 2 (module docstring)."""
    gen = torch.Generator().manual_seed(seed)
    depth = torch.rand(views, height, width, generator=gen) + 0.3
    vols = torch.rand(volumes, resolution, resolution, resolution, generator=gen) * 2 - 1
    own = volumes - (views - 1)
    if own < 1:
        raise ValueError(f"need more volumes ({volumes}) than views ({views}) - 1")
    out = {}
    for stride in (1, 2):
        with torch.random.fork_rng():
            torch.manual_seed(seed)
            model = AffordanceModel(AffordanceConfig(tsdf_resolution=resolution,
                                                     object_stride=stride))
        _sample_pass(model, depth, vols, own)  # warm-up
        out[stride], _ = best_of(lambda m=model: _sample_pass(m, depth, vols, own), repeats)
    return TrainStepResult(out, volumes, views, resolution)


def format_train_step(r: TrainStepResult) -> str:
    lines = [f"one training sample ({r.volumes} volumes of {r.resolution}^3, {r.views} views), "
             "forward and backward:"]
    lines += [f"  object stride {s}: {t:.3f} s" for s, t in r.seconds.items()]
    lines.append(f"  stride 1 / stride 2: {r.seconds[1] / r.seconds[2]:.2f}x")
    return "\n".join(lines)
