"""Stopping on a plateau of a held-out loss, and keeping the best weights.

Every trainer of the package trains "to convergence" the same way: every ``eval_every``
optimiser steps it computes the loss on held-out samples (never trained on), averaged with
the ``smooth - 1`` evaluations before; when ``patience`` evaluations in a row fail to
improve that average's best by more than ``min_delta`` (relative), training stops and the
weights of the best evaluation (the lowest average) are restored.
``max_steps`` bounds the run (stated, so a run that never plateaus is seen to have hit it).
With no held-out samples (one demonstration), training runs the stated ``max_steps``.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np
from torch import nn

from p2p_data.config import require


@dataclass(frozen=True)
class PlateauConfig:
    """When to stop (module docstring)."""

    max_steps: int = 3000
    eval_every: int = 50
    patience: int = 6
    min_delta: float = 0.01
    """Relative improvement over the best held-out loss that counts as progress."""
    smooth: int = 3
    """Evaluations averaged (the latest ones) into the loss that is compared: a held-out set
    of a few demonstrations swings by half its value between evaluations."""

    def __post_init__(self) -> None:
        require(self.max_steps >= 0 and self.eval_every >= 1 and self.patience >= 1,
                "max_steps must be >= 0, eval_every and patience >= 1")
        require(0 <= self.min_delta < 1, f"min_delta must be in [0, 1), got {self.min_delta}")
        require(self.smooth >= 1, f"smooth must be >= 1, got {self.smooth}")


@dataclass
class Plateau:
    """The held-out curve so far and the best weights (module docstring)."""

    config: PlateauConfig
    curve: list[tuple[int, float]] = field(default_factory=list)
    """``(step, held-out loss)`` at every evaluation; ``step`` counts the steps taken."""
    best_step: int = 0
    best_loss: float = float("inf")
    """The lowest smoothed held-out loss so far."""
    stale: int = 0
    _best_state: dict | None = None

    def due(self, steps_taken: int) -> bool:
        """Whether an evaluation is due after ``steps_taken`` steps."""
        return steps_taken % self.config.eval_every == 0

    def update(self, steps_taken: int, loss: float, model: nn.Module) -> bool:
        """Record an evaluation; True when training should stop (a plateau)."""
        self.curve.append((steps_taken, float(loss)))
        loss = float(np.mean([x for _, x in self.curve[-self.config.smooth:]]))
        progress = loss < self.best_loss * (1 - self.config.min_delta)
        if loss < self.best_loss:
            self.best_loss, self.best_step = loss, steps_taken
            self._best_state = copy.deepcopy(model.state_dict())
        self.stale = 0 if progress else self.stale + 1
        return self.stale >= self.config.patience

    def restore(self, model: nn.Module) -> None:
        """Load the best evaluation's weights into ``model`` (nothing without one)."""
        if self._best_state is not None:
            model.load_state_dict(self._best_state)

    def summary(self, steps_taken: int) -> dict:
        """What a checkpoint records of the stop."""
        plateaued = bool(self.curve) and self.stale >= self.config.patience
        return {"steps": steps_taken, "max_steps": self.config.max_steps,
                "stopped": "plateau" if plateaued else "max_steps",
                "best_step": self.best_step if self.curve else None,
                "best_heldout_loss": self.best_loss if self.curve else None,
                "heldout_evaluations": len(self.curve)}
