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

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from p2p_data.config import from_dict, to_dict
from p2p_data.errors import UserError
from p2p_data.store.episodes import committed_episodes, open_store
from p2p_data.version import package_version
from p2p_models.baselines.gt_state import GTStateConfig, GTStateMLP
from p2p_models.baselines.transporter import TransporterConfig, TransporterSE3
from p2p_models.pick2place.affordance import AffordanceConfig, AffordanceModel

KIND = "p2p-affordance"
GT_STATE_KIND = "p2p-gt-state"
TRANSPORTER_KIND = "p2p-transporter"


@dataclass(frozen=True)
class DatasetIdentity:
    """Which store, made with which config, and how many of its episodes."""

    path: str
    config_sha256: str
    episodes: int

    @classmethod
    def of(cls, path: Path) -> DatasetIdentity:
        store = open_store(path, mode="r")
        return cls(str(store.path), store.attrs["config_sha256"],
                   len(committed_episodes(store)))


def save_model(path: Path, kind: str, model: torch.nn.Module, config: Any,
               seeds: dict[str, int], datasets: list[DatasetIdentity],
               training: dict[str, Any] | None = None,
               metrics: dict[str, Any] | None = None) -> None:
    """Write a checkpoint of ``kind`` (module docstring); ``config`` a config dataclass."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"kind": kind, "state_dict": model.state_dict(), "config": to_dict(config),
                "seeds": dict(seeds), "datasets": [to_dict(d) for d in datasets],
                "training": training or {}, "metrics": metrics or {},
                "package_version": package_version()}, path)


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
    return _load_model(path, GT_STATE_KIND, "GT-State MLP", GTStateMLP, GTStateConfig)


def save_transporter(path: Path, model: TransporterSE3, seeds: dict[str, int],
                     datasets: list[DatasetIdentity], training: dict[str, Any] | None = None,
                     metrics: dict[str, Any] | None = None) -> None:
    """Write a TransporterNet-SE(3) checkpoint (its pick depth is in the weights)."""
    save_model(path, TRANSPORTER_KIND, model, model.cfg, seeds, datasets, training, metrics)


def load_transporter(path: Path) -> tuple[TransporterSE3, dict[str, Any]]:
    """TransporterNet-SE(3) (eval mode) and the checkpoint's other contents."""
    return _load_model(path, TRANSPORTER_KIND, "TransporterNet-SE(3)", TransporterSE3,
                       TransporterConfig)


def read_checkpoint(path: Path, kind: str, what: str, hint: str = "") -> dict[str, Any]:
    """A ``torch.save`` dict of ``kind``; a one-line :class:`UserError` naming ``path`` if it
    is missing, unreadable or of another kind (``hint``: how to make one)."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no {what} checkpoint there{hint}")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise UserError(f"{path} is not a readable checkpoint ({type(exc).__name__}: {exc})"
                        ) from exc
    found = ckpt.get("kind") if isinstance(ckpt, dict) else None
    if found != kind:
        raise UserError(f"{path} holds no {what} checkpoint: its kind is {found!r}, not "
                        f"{kind!r}")
    return ckpt


def _load_model(path: Path, kind: str, what: str, model_cls: type, cfg_cls: type
                ) -> tuple[Any, dict[str, Any]]:
    ckpt = read_checkpoint(path, kind, what)
    model = model_cls(from_dict(cfg_cls, ckpt["config"]))
    model.load_state_dict(ckpt["state_dict"])
    ckpt["datasets"] = [from_dict(DatasetIdentity, d) for d in ckpt["datasets"]]
    return model.eval(), ckpt


def load_affordance(path: Path) -> tuple[AffordanceModel, dict[str, Any]]:
    """The model (eval mode) and the checkpoint's other contents."""
    return _load_model(path, KIND, "affordance", AffordanceModel, AffordanceConfig)
