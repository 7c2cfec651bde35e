"""The training skeleton every method shares: stores in, seeded model, progress, metrics.

Each trainer (Pick2Place, GT-State MLP, TransporterNet-SE(3)) does the same around its own
fitting loop: open the training stores and check their task (:func:`open_training_data`),
take the first N committed episodes of each (:func:`first_episodes`: the number of demos),
build its model under a seeded torch generator (:func:`seeded`), show a step bar with the
loss (:class:`StepBar`), and record the same metrics (:func:`loss_metrics`: first loss as
the mean of the first 20 steps, final loss as the mean of the last 50, seconds) and the
stores' identities (:attr:`TrainingData.identities`) in its checkpoint. Every step's loss
goes to a CSV beside the checkpoint (:func:`write_loss_log`: ``NAME.losses.csv`` for
``NAME.pt``), which ``p2p-bench report --figures`` plots.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import torch
from tqdm import tqdm

from p2p_data.errors import UserError
from p2p_data.store.episodes import Store, committed_episodes, open_store
from p2p_models.checkpoints import DatasetIdentity

M = TypeVar("M")


def first_episodes(store: Store, n: int) -> list[int]:
    """The first ``n`` committed episodes of ``store`` (all for -1); a one-line error if it
    holds fewer."""
    ids = sorted(committed_episodes(store))
    if n > len(ids):
        raise UserError(f"{store.path} holds {len(ids)} committed episodes, fewer than the "
                        f"{n} asked for; generate more with p2p-gen --resume")
    return ids if n == -1 else ids[:n]


@dataclass
class TrainingData:
    """The open training stores and, per store, the episodes used."""

    stores: list[Store] = field(default_factory=list)
    episodes: list[list[int]] = field(default_factory=list)

    @property
    def n_episodes(self) -> int:
        return sum(len(e) for e in self.episodes)

    @property
    def identities(self) -> list[DatasetIdentity]:
        return [DatasetIdentity(str(st.path), st.attrs["config_sha256"], len(ids))
                for st, ids in zip(self.stores, self.episodes, strict=True)]

    def __iter__(self):
        return iter(zip(self.stores, self.episodes, strict=True))


def open_training_data(paths: list[str] | tuple[str, ...], task: str, episodes: int
                       ) -> TrainingData:
    """Open each store, check that it holds ``task``'s episodes and enough of them."""
    data = TrainingData()
    for path in paths:
        store = open_store(path, mode="r")
        if store.attrs["task"] != task:
            raise UserError(f"{path} holds {store.attrs['task']} episodes, not {task}")
        data.stores.append(store)
        data.episodes.append(first_episodes(store, episodes))
    return data


def seeded(seed: int, make: Callable[[], M]) -> M:
    """``make()`` under torch's generator seeded with ``seed``, leaving the global one as
    it was."""
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        return make()


class StepBar:
    """A step progress bar with the latest loss (every 20 steps); call it as a trainer's
    step callback ``(step, loss)``."""

    def __init__(self, total: int, desc: str, progress: bool, digits: int = 3) -> None:
        self.bar = tqdm(total=total, desc=desc, unit="step", disable=not progress)
        self.digits = digits

    def __call__(self, i: int, loss: float) -> None:
        self.bar.update(1)
        if i % 20 == 0:
            self.bar.set_postfix(loss=f"{loss:.{self.digits}f}")

    def close(self) -> None:
        self.bar.close()


def loss_metrics(losses: list[float], start: float, **extra: Any) -> dict[str, Any]:
    """The metrics every checkpoint records: first loss (mean of the first 20 steps), final
    loss (mean of the last 50), seconds since ``start``; None losses without steps."""
    return {**extra, "first_loss": float(np.mean(losses[:20])) if losses else None,
            "final_loss": float(np.mean(losses[-50:])) if losses else None,
            "seconds": time.perf_counter() - start}


LOSS_COLUMNS = ("phase", "step", "loss", "heldout")
"""``phase``: ``fit`` (training, and the held-out search where there is one) or ``refit``
(a fresh model on every episode for the best step count) or ``refit-rejected`` (such a refit
that ended worse than the fit's best weights, which were kept); ``step`` from 0 within a phase;
``heldout``: the held-out loss after ``step + 1`` steps of the fit (empty where none was
computed; step -1 is the loss before any step)."""


def loss_log_path(checkpoint: Path) -> Path:
    """``NAME.losses.csv`` beside ``NAME.pt`` (or ``NAME.part``, renamed alongside)."""
    return Path(checkpoint).with_suffix(".losses.csv")


def write_loss_log(checkpoint: Path, losses: list[float],
                   heldout: dict[int, float] | None = None,
                   refit: list[float] | None = None, refit_kept: bool = True,
                   before: Path | None = None) -> Path:
    """Every optimiser step's loss beside the checkpoint (:data:`LOSS_COLUMNS`):
    ``losses`` of the fit, ``heldout`` (steps taken -> held-out loss) and the ``refit``'s
    losses, if any (phase ``refit-rejected`` unless ``refit_kept``). A fit continued from
    another checkpoint (``before``: that checkpoint's log) is written after that log's fit
    rows, its steps counted on from theirs, so the file holds the whole curve; the
    continuation's evaluation before its first step re-measures the last one and is left
    out."""
    heldout = heldout or {}
    prior = _fit_rows(before) if before is not None else []
    offset = len([r for r in prior if int(r[1]) >= 0])
    path = loss_log_path(checkpoint)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(LOSS_COLUMNS)
        w.writerows(prior)
        if 0 in heldout and not prior:
            w.writerow(("fit", -1, "", repr(float(heldout[0]))))
        w.writerows(("fit", offset + i, repr(float(x)), repr(float(heldout[i + 1]))
                     if i + 1 in heldout else "") for i, x in enumerate(losses))
        phase = "refit" if refit_kept else "refit-rejected"
        w.writerows((phase, i, repr(float(x)), "") for i, x in enumerate(refit or []))
    return path


def _fit_rows(log: Path) -> list[tuple[str, str, str, str]]:
    """The ``fit`` rows of a loss log (:func:`write_loss_log`), as written."""
    if not log.is_file():
        raise UserError(f"{log}: no loss log beside the checkpoint to continue; it was "
                        f"written by p2p-bench train")
    with open(log, newline="") as f:
        return [(r["phase"], r["step"], r["loss"], r["heldout"]) for r in csv.DictReader(f)
                if r["phase"] == "fit"]


def read_loss_log(path: Path) -> list[float]:
    """The train losses of the final model's training (the refit's where there was one),
    in step order, from a log written by :func:`write_loss_log`."""
    with open(path, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["loss"]]
    phase = "refit" if any(r["phase"] == "refit" for r in rows) else "fit"
    return [float(r["loss"]) for r in rows if r["phase"] == phase]


def read_heldout_log(path: Path) -> list[tuple[int, float]]:
    """``(steps taken, held-out loss)`` of the fit, from :func:`write_loss_log`'s log."""
    with open(path, newline="") as f:
        return [(int(r["step"]) + 1, float(r["heldout"])) for r in csv.DictReader(f)
                if r["phase"] == "fit" and r["heldout"]]


def write_tensorboard(log_dir: Path, run: str, losses: list[float]) -> None:
    """The losses as TensorBoard scalars ``loss/train`` of run ``run`` under ``log_dir``
    (``tensorboard --logdir DIR`` shows them); needs the optional ``tensorboard`` package."""
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        raise UserError("--tensorboard needs the tensorboard package: pip install "
                        "'pick2place[tensorboard]'") from None
    with SummaryWriter(log_dir=str(Path(log_dir) / run)) as w:
        for i, x in enumerate(losses):
            w.add_scalar("loss/train", x, i)
