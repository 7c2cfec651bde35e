"""The method interface: train from stores, load a checkpoint as a decider, describe a run.

A :class:`Method` is a stateless description, one instance per method, found by name in the
registry (:data:`p2p_bench.methods.METHODS`, as Ravens' ``agents.names``). ``p2p-bench
train``, ``evaluate`` and ``run`` dispatch through it; adding a method is one module with
its :class:`Method` subclass and one registry line.

A :class:`TrainRequest` says what to train on, in the same words for every method; a value
left ``None`` takes the method's own default (:meth:`Method.defaults` lists them).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from p2p_bench.methods.rollout import Decider
from p2p_bench.methods.trainer import loss_log_path, read_loss_log, write_tensorboard
from p2p_data.errors import UserError


@dataclass(frozen=True)
class TrainRequest:
    """What to train on: the task, stores (made by p2p-gen), the first ``episodes`` of each
    (-1: all; the number of demos), the training seed, and optional overrides."""

    task: str
    data: tuple[str, ...]
    episodes: int = -1
    seed: int = 0
    steps: int | None = None
    lr: float | None = None
    batch: int | None = None
    augment: bool = True
    """TransporterNet-SE(3): SE(2) augmentation (off to check that it overfits)."""
    refit: bool = True
    """Pick2Place: after the held-out plateau, train afresh on every episode (False: keep the
    best held-out weights)."""
    online_episodes: int = 0
    """Pick2Place: episodes of online trial and error after the stored data."""
    online_setting: str = "full"
    epsilon: float = 0.3
    updates_per_episode: int = 10
    init: str = ""
    """A checkpoint to continue training from (a method with ``continues``); empty: fresh
    weights."""
    refit_of: str = ""
    """Pick2Place: an earlier ``--no-refit`` checkpoint whose held-out search gives the step
    count; only the refit on every episode runs (empty: search here)."""
    attempt_map: float | None = None
    """Pick2Place: the weight of a trial-and-error attempt's untried pixels as negatives
    (:attr:`p2p_models.pick2place.training.AffordanceTrainConfig.attempt_map`); None: its
    default."""
    shell_checkpoint: str = ""
    """Pick2Place: train on the learned shell of this UNet (``p2p-bench train-shell``), the
    one it decides on, not the true mesh's (empty)."""
    label_cache: str = ""
    """Pick2Place: a folder keeping each store's labelled samples
    (:mod:`p2p_bench.methods.label_cache`); empty: none."""
    tensorboard: str = ""
    """A folder to write the loss curve to as TensorBoard scalars (empty: none); the CSV
    beside the checkpoint is always written."""


class Method(ABC):
    """One method (module docstring)."""

    name: str
    """Registry key, as ``--method`` takes it."""
    trains: bool = True
    """False: nothing to train (an oracle); evaluated without a checkpoint."""
    learns_online: bool = False
    """Whether it can learn by trial and error in the simulator (``--online``)."""
    continues: bool = False
    """Whether a training can start from an earlier checkpoint's weights (``--init``)."""
    loss_name: str = "loss"
    """What its training loss is called in :meth:`describe`."""
    shell: str = ""
    """The object shell it decides on (Pick2Place's candidates): ``learned``, the UNet of a
    ``p2p-bench train-shell`` checkpoint given at evaluation (``--shell-checkpoint``), or
    ``oracle``, the true mesh; empty: a method that builds no shell."""
    checkpoint_of: str = ""
    """Another method whose checkpoints this one evaluates (an ablation of it at test time):
    it trains nothing of its own, and ``p2p-bench run`` shares that method's checkpoint."""

    def train(self, req: TrainRequest, out: Path, progress: bool = True) -> dict[str, Any]:
        """Train on ``req`` and write the checkpoint to ``out``; the run's metrics."""
        if not self.trains:
            raise UserError(f"{self.name} needs no training; evaluate it directly")
        if self.checkpoint_of:
            raise UserError(f"{self.name} evaluates {self.checkpoint_of}'s checkpoints: train "
                            f"--method {self.checkpoint_of}")
        if req.init and not self.continues:
            raise UserError(f"{self.name} trains from fresh weights only; drop --init")
        if req.refit_of and not self.continues:
            raise UserError(f"{self.name} has no held-out search to refit from; drop "
                            f"--refit-of")
        if req.shell_checkpoint and self.shell != "learned":
            raise UserError(f"{self.name} builds no object shell; drop --shell-checkpoint")
        if req.online_episodes and not self.learns_online:
            raise UserError(f"{self.name} learns from stored attempts only; drop --online")
        if not req.data and not req.online_episodes:
            raise UserError(f"{self.name}: nothing to train on: give --data STORE (p2p-gen "
                            f"makes one)" + (" or --online N" if self.learns_online else ""))
        metrics = self._train(req, out, progress)
        if req.tensorboard and metrics.get("is_main", True):
            write_tensorboard(Path(req.tensorboard), Path(out).stem,
                              read_loss_log(loss_log_path(out)))
        return metrics

    @abstractmethod
    def _train(self, req: TrainRequest, out: Path, progress: bool) -> dict[str, Any]:
        """:meth:`train` once the request is checked."""

    @abstractmethod
    def decider(self, task: str, checkpoint: Path | None, shell_checkpoint: Path | None = None
                ) -> tuple[Decider, dict[str, Any]]:
        """The method's decider for ``task`` and the checkpoint's record (``training``,
        ``seeds``; empty for a method without one); ``shell_checkpoint`` for a method whose
        :attr:`shell` is ``learned`` (:meth:`check_shell_checkpoint`)."""

    def check_shell_checkpoint(self, shell_checkpoint: Path | str | None) -> None:
        """A one-line error unless a shell checkpoint is given exactly where the method's
        :attr:`shell` is ``learned``, and exists."""
        if self.shell != "learned":
            if shell_checkpoint:
                raise UserError(f"{self.name} decides on no learned shell; drop "
                                f"--shell-checkpoint")
            return
        if not shell_checkpoint:
            raise UserError(f"{self.name} decides on the learned shell: give --shell-checkpoint "
                            f"(p2p-bench train-shell makes one), or evaluate --method "
                            f"{self.name}-oracle-shell for the true shell")
        if not Path(shell_checkpoint).is_file():
            raise UserError(f"--shell-checkpoint {shell_checkpoint}: no such file (p2p-bench "
                            f"train-shell makes one)")

    def defaults(self) -> dict[str, Any]:
        """The method's defaults for the overridable :class:`TrainRequest` values."""
        return {}

    def describe(self, metrics: dict[str, Any], out: Path) -> str:
        """One line on a finished training run (a baseline's samples are the stores'
        successful attempts)."""
        m = metrics
        return (f"{self.name}: {m['samples']} successful attempts from {m['episodes']} stored "
                f"episodes; {self.loss_name} {m['first_loss']:.3f} -> {m['final_loss']:.3f}; "
                f"{m['seconds']:.0f} s; checkpoint {out}")

    def check_task(self, task: str) -> None:
        """Raise a :class:`p2p_data.errors.ConfigError` if the method cannot act on
        ``task`` (every task, unless a method says otherwise)."""
        return None


def need_checkpoint(method: str, checkpoint: Path | None) -> Path:
    if checkpoint is None:
        raise UserError(f"{method} needs --checkpoint (p2p-bench train makes one)")
    return checkpoint
