"""Checkpoints of trained models: weights, config, seeds and the data's identity.

One ``torch.save`` file holding ``kind`` ("p2p-affordance", "p2p-gt-state",
"p2p-transporter"), the weights,
the model config, the training seeds and any training config (JSON-ready dicts), the package
version, and the identity of each dataset trained on: its path, ``config_sha256`` (the
store's identity, :mod:`p2p_data.store.episodes`) and the number of committed episodes used, so a
result can be traced to exactly the data that made it. Loading checks the kind and
rebuilds the model from its config.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

from p2p_models.baselines.gt_state import GTStateConfig, GTStateMLP
from p2p_models.baselines.transporter import TransporterConfig, TransporterSE3
from p2p_models.checkpoint_file import DatasetIdentity, load_model, read_checkpoint, save_model
from p2p_models.pick2place.affordance import AffordanceConfig, AffordanceModel

__all__ = ["DatasetIdentity", "load_affordance", "load_gt_state", "load_transporter",
           "read_checkpoint", "save_affordance", "save_gt_state", "save_model",
           "save_transporter"]

KIND = "p2p-affordance"
GT_STATE_KIND = "p2p-gt-state"
TRANSPORTER_KIND = "p2p-transporter"


def save_affordance(path: Path, model: AffordanceModel, seeds: dict[str, int],
                    datasets: list[DatasetIdentity], training: dict[str, Any] | None = None,
                    metrics: dict[str, Any] | None = None) -> None:
    """Write an affordance checkpoint (module docstring)."""
    save_model(path, KIND, model, model.cfg, seeds, datasets, training, metrics)


def save_gt_state(path: Path, model: GTStateMLP, seeds: dict[str, int],
                  datasets: list[DatasetIdentity], training: dict[str, Any] | None = None,
                  metrics: dict[str, Any] | None = None) -> None:
    """Write a GT-State MLP checkpoint (its action mean and deviation are in the weights)."""
    save_model(path, GT_STATE_KIND, model, model.cfg, seeds, datasets, training, metrics)


def load_gt_state(path: Path) -> tuple[GTStateMLP, dict[str, Any]]:
    """The GT-State MLP (eval mode) and the checkpoint's other contents."""
    return load_model(path, GT_STATE_KIND, "GT-State MLP", GTStateMLP, GTStateConfig)


def save_transporter(path: Path, model: TransporterSE3, seeds: dict[str, int],
                     datasets: list[DatasetIdentity], training: dict[str, Any] | None = None,
                     metrics: dict[str, Any] | None = None) -> None:
    """Write a TransporterNet-SE(3) checkpoint (its pick depth is in the weights)."""
    save_model(path, TRANSPORTER_KIND, model, model.cfg, seeds, datasets, training, metrics)


def load_transporter(path: Path) -> tuple[TransporterSE3, dict[str, Any]]:
    """TransporterNet-SE(3) (eval mode) and the checkpoint's other contents."""
    return load_model(path, TRANSPORTER_KIND, "TransporterNet-SE(3)", TransporterSE3,
                       TransporterConfig)


def load_affordance(path: Path) -> tuple[AffordanceModel, dict[str, Any]]:
    """The model (eval mode) and the checkpoint's other contents."""
    return load_model(path, KIND, "affordance", AffordanceModel, AffordanceConfig)


def file_sha256(path: Path | str) -> str:
    """The hex SHA-256 of a file's bytes (a checkpoint's identity, whatever its path)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
