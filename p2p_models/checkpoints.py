"""Checkpoints of trained models: weights, config, seeds and the data's identity.

One ``torch.save`` file holding ``kind`` ("p2p-affordance", "p2p-gt-state",
"p2p-transporter"), the weights,
the model config, the training seeds and any training config (JSON-ready dicts), the package
version, and the identity of each dataset trained on: its path, ``config_sha256`` (the
store's identity, :mod:`p2p_data.store.episodes`) and the number of committed episodes used, so a
result can be traced to exactly the data that made it. Loading checks the kind and
rebuilds the model from its config. An ensemble of affordance checkpoints
("p2p-affordance-ensemble", :func:`save_ensemble`) holds ``members`` instead of one set of
weights: each member's weights, config, seeds, training record, metrics, path and SHA-256;
:func:`load_placer` reads either kind.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import torch

from p2p_data.config import from_dict, to_dict
from p2p_data.errors import UserError
from p2p_data.version import package_version
from p2p_models.baselines.gt_state import GTStateConfig, GTStateMLP
from p2p_models.baselines.transporter import TransporterConfig, TransporterSE3
from p2p_models.checkpoint_file import (
    DatasetIdentity,
    build_model,
    load_model,
    read_checkpoint,
    save_model,
)
from p2p_models.pick2place.affordance import AffordanceConfig, AffordanceModel
from p2p_models.pick2place.candidates import CandidateConfig
from p2p_models.pick2place.ensemble import EnsembleModel

__all__ = ["DatasetIdentity", "load_affordance", "load_gt_state", "load_placer",
           "load_transporter", "read_checkpoint", "save_affordance", "save_ensemble",
           "save_gt_state", "save_model", "save_transporter"]

KIND = "p2p-affordance"
GT_STATE_KIND = "p2p-gt-state"
TRANSPORTER_KIND = "p2p-transporter"
ENSEMBLE_KIND = "p2p-affordance-ensemble"
ENSEMBLE_SHARED = ("task", "episodes", "candidates", "shell_sha256")
"""The ``training`` entries every ensemble member must share: one cell's demonstrations,
candidates and the shell its labels came from."""


def save_affordance(path: Path, model: AffordanceModel, seeds: dict[str, int],
                    datasets: list[DatasetIdentity], training: dict[str, Any] | None = None,
                    metrics: dict[str, Any] | None = None) -> None:
    """Write an affordance checkpoint (module docstring); an ensemble of them:
    :func:`save_ensemble`."""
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


def save_ensemble(path: Path, members: list[Path]) -> None:
    """Write an ensemble checkpoint (:mod:`p2p_models.pick2place.ensemble`): every member's
    weights and record, its path and SHA-256; ``training``, ``config``, ``seeds`` and
    ``datasets`` are the first member's (all must share :data:`ENSEMBLE_SHARED` and their
    stores). A one-line :class:`UserError` where they do not."""
    if len(members) < 2:
        raise UserError(f"an ensemble needs 2 or more --members, got {len(members)}")
    loaded = [(p, *load_affordance(Path(p))) for p in members]
    _, model0, first = loaded[0]
    for p, model, ckpt in loaded[1:]:
        if model.cfg != model0.cfg:
            raise UserError(f"{p}: another model config than {members[0]}; an ensemble's "
                            f"members share one")
        bad = [k for k in ENSEMBLE_SHARED
               if _shared(k, ckpt["training"]) != _shared(k, first["training"])]
        if bad or ckpt["datasets"] != first["datasets"]:
            raise UserError(f"{p} was trained on other {', '.join(bad) or 'stores'} than "
                            f"{members[0]}; an ensemble's members come from one cell")
    record = [{"path": str(p), "sha256": file_sha256(p), "state_dict": m.state_dict(),
               "config": to_dict(m.cfg), "seeds": c["seeds"], "training": c["training"],
               "metrics": c["metrics"]} for p, m, c in loaded]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"kind": ENSEMBLE_KIND, "members": record, "config": to_dict(model0.cfg),
                "seeds": first["seeds"], "datasets": [to_dict(d) for d in first["datasets"]],
                "training": {**first["training"], "ensemble": [str(p) for p in members]},
                "metrics": {}, "package_version": package_version()}, path)


def _shared(key: str, training: dict[str, Any]) -> Any:
    """A ``training`` entry of :data:`ENSEMBLE_SHARED` as it decides: the candidates as
    the config they build (a field added since, absent from an older record, takes its
    default, which is what that checkpoint was trained with)."""
    value = training.get(key)
    if key == "candidates" and isinstance(value, dict):
        return from_dict(CandidateConfig, value, "training.candidates")
    return value


def load_placer(path: Path) -> tuple[AffordanceModel | EnsembleModel, dict[str, Any]]:
    """The place model of an affordance or ensemble checkpoint (eval mode) and the
    checkpoint's other contents (an ensemble's ``training`` is its first member's, with
    ``ensemble`` listing the members' paths)."""
    ckpt = read_checkpoint(path, (KIND, ENSEMBLE_KIND), "affordance")
    ckpt["datasets"] = [from_dict(DatasetIdentity, d) for d in ckpt["datasets"]]
    if ckpt["kind"] == KIND:
        return build_model(ckpt, AffordanceModel, AffordanceConfig), ckpt
    members = [build_model(m, AffordanceModel, AffordanceConfig) for m in ckpt["members"]]
    return EnsembleModel(members).eval(), ckpt


def file_sha256(path: Path | str) -> str:
    """The hex SHA-256 of a file's bytes (a checkpoint's identity, whatever its path)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
