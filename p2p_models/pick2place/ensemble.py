"""An ensemble of Pick2Place affordance models: the mean of its members' logits.

Members are checkpoints of one cell (the same demonstrations, candidates and model config)
that learnt different things: on block insertion's 100 ID test episodes, the two 100-demo
checkpoints `occupied.pt` and `fit-best.pt` succeed on 77 and 70, both on 54, either on 93
(``results/pick2place-suction-n100``). Averaging the logits of every (view, orientation,
pixel) keeps a placement high only where the members agree.

:class:`EnsembleModel` answers the calls the policy makes of an
:class:`~p2p_models.pick2place.affordance.AffordanceModel` (``cfg``, ``object``,
``scores``, ``upsample``), so :mod:`p2p_models.pick2place.policy` and the direction
refinement use it unchanged. Its encoded object kernels stack the members' along a new
second axis: (O, E, M, C, k, k) for E members, so slicing orientations (``kernels[i:j]``)
keeps every member's. Each member encodes each view itself, so a decision costs E times a
single model's scoring.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from p2p_data.config import require
from p2p_models.pick2place.affordance import AffordanceModel


class StackedObjectEncoder(nn.Module):
    """(O, R, R, R) TSDFs -> (O, E, M, C, k, k): every member's kernels."""

    def __init__(self, members: nn.ModuleList) -> None:
        super().__init__()
        self._members = list(members)  # not registered twice: the ensemble holds them

    def forward(self, tsdf: torch.Tensor) -> torch.Tensor:
        return torch.stack([m.object(tsdf) for m in self._members], dim=1)


class EnsembleModel(nn.Module):
    """The mean logits of two or more affordance models of one config (module docstring)."""

    def __init__(self, members: Sequence[AffordanceModel]) -> None:
        super().__init__()
        require(len(members) >= 2, f"an ensemble needs 2 or more members, got {len(members)}")
        cfgs = {m.cfg for m in members}
        require(len(cfgs) == 1, "ensemble members must share one model config (resolution, "
                "channels, focal length); give checkpoints of the same settings")
        self.members = nn.ModuleList(members)
        self.cfg = members[0].cfg
        self.object = StackedObjectEncoder(self.members)

    def scores(self, depth: torch.Tensor, tsdfs: torch.Tensor | None = None,
               kernels: torch.Tensor | None = None, upsample: bool = True) -> torch.Tensor:
        """As :meth:`AffordanceModel.scores`, the members' logits averaged: (V, O, H, W),
        or the (V, O, H/4, W/4) grid without ``upsample``; ``kernels`` (O, E, M, C, k, k)
        from :attr:`object`."""
        if kernels is None:
            kernels = self.object(tsdfs)
        require(kernels.dim() == 6 and kernels.shape[1] == len(self.members),
                f"ensemble kernels must be (O, {len(self.members)}, M, C, k, k) from its "
                f"object encoder, got {tuple(kernels.shape)}")
        maps = [m.scores(depth, kernels=kernels[:, e], upsample=upsample)
                for e, m in enumerate(self.members)]
        return torch.stack(maps).mean(dim=0)

    def upsample(self, grid: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
        """The members' bilinear upsampling (the mean of upsampled grids is the upsampled
        mean)."""
        return self.members[0].upsample(grid, size)


PlaceModel = AffordanceModel | EnsembleModel
"""What the policy scores placements with: one model or an ensemble of them."""
