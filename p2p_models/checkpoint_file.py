"""The checkpoint file every model uses: one ``torch.save`` dict of a ``kind``, with the
weights, the model config, seeds, training config and metrics, the package version and the
identity of each training store. Typed savers and loaders per model are in
:mod:`p2p_models.checkpoints`; this module knows no model, so any model module may use it.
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


def read_checkpoint(path: Path, kind: str | tuple[str, ...], what: str, hint: str = ""
                    ) -> dict[str, Any]:
    """A ``torch.save`` dict of ``kind`` (or of any of a tuple of kinds); a one-line
    :class:`UserError` naming ``path`` if it is missing, unreadable or of another kind
    (``hint``: how to make one)."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no {what} checkpoint there{hint}")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise UserError(f"{path} is not a readable checkpoint ({type(exc).__name__}: {exc})"
                        ) from exc
    found = ckpt.get("kind") if isinstance(ckpt, dict) else None
    kinds = (kind,) if isinstance(kind, str) else kind
    if found not in kinds:
        raise UserError(f"{path} holds no {what} checkpoint: its kind is {found!r}, not "
                        f"{' or '.join(repr(k) for k in kinds)}")
    return ckpt


def load_model(path: Path, kind: str, what: str, model_cls: type, cfg_cls: type
                ) -> tuple[Any, dict[str, Any]]:
    ckpt = read_checkpoint(path, kind, what)
    ckpt["datasets"] = [from_dict(DatasetIdentity, d) for d in ckpt["datasets"]]
    return build_model(ckpt, model_cls, cfg_cls), ckpt


def build_model(record: dict[str, Any], model_cls: type, cfg_cls: type) -> Any:
    """The model (eval mode) of a checkpoint's (or an ensemble member's) ``config`` and
    ``state_dict``."""
    model = model_cls(from_dict(cfg_cls, record["config"]))
    model.load_state_dict(record["state_dict"])
    return model.eval()
