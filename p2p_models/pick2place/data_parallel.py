"""Training on several processes: torch DistributedDataParallel over the batch.

Launch any ``p2p-bench train`` of Pick2Place under ``torchrun``, for example
``torchrun --nproc-per-node 2 -m p2p_bench.cli.main train ...``; :func:`process_group` reads
torchrun's environment (``WORLD_SIZE``, ``RANK``, ``MASTER_ADDR``...) and joins the group
with gloo on CPU or nccl on a GPU. Without torchrun (``WORLD_SIZE`` unset or 1) training
runs in one process and nothing here is used.

How a step is split: every rank draws the same global batch of ``batch`` samples from the
same seeded Generator (and the same augmentations), then computes the loss of its own
``batch / world`` of them (samples ``rank, rank + world, ...``); DDP averages the gradients,
so each step equals one single-process step on the whole batch up to float rounding, and
the model is the same whatever the number of processes. ``batch`` must be a multiple of the
number of processes. Rank 0 alone writes the checkpoint and prints. Labelling the stored
episodes is repeated on every rank (it is deterministic); only the optimiser steps are
shared.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import torch
import torch.distributed as dist
from torch import nn
from torch.nn.parallel import DistributedDataParallel


@dataclass(frozen=True)
class World:
    """This process's place in the group: ``rank`` of ``size`` (1 without torchrun)."""

    rank: int = 0
    size: int = 1

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    def share(self, items: Sequence[Any]) -> list[Any]:
        """This rank's items of a global batch: ``rank, rank + size, ...``."""
        return list(items[self.rank::self.size])


SINGLE = World()


def current_world() -> World:
    """The joined group's rank and size, or :data:`SINGLE` when none is joined."""
    if dist.is_available() and dist.is_initialized():
        return World(dist.get_rank(), dist.get_world_size())
    return SINGLE


@contextmanager
def process_group() -> Iterator[World]:
    """Join torchrun's process group for the block (module docstring); yields the world."""
    if int(os.environ.get("WORLD_SIZE", "1")) <= 1 or current_world().size > 1:
        yield current_world()
        return
    dist.init_process_group("nccl" if torch.cuda.is_available() else "gloo")
    try:
        yield current_world()
    finally:
        dist.destroy_process_group()


class BatchLoss(nn.Module):
    """The mean of ``loss(model, sample)`` over a list of samples, as a module DDP can wrap."""

    def __init__(self, model: nn.Module, loss: Callable[[nn.Module, Any], torch.Tensor]
                 ) -> None:
        super().__init__()
        self.model, self.loss = model, loss

    def forward(self, samples: list[Any]) -> torch.Tensor:
        return torch.stack([self.loss(self.model, s) for s in samples]).mean()


def batch_loss(model: nn.Module, loss: Callable[[nn.Module, Any], torch.Tensor],
               world: World) -> nn.Module:
    """``BatchLoss`` of ``model``, wrapped in DDP when there are several processes."""
    module = BatchLoss(model, loss)
    if world.size == 1:
        return module
    return DistributedDataParallel(module, find_unused_parameters=True)


def mean_over_ranks(value: float, world: World) -> float:
    """The mean of a per-rank scalar over the group (the step's whole-batch loss)."""
    if world.size == 1:
        return value
    t = torch.tensor([value], dtype=torch.float64)
    dist.all_reduce(t)
    return float(t.item()) / world.size
