"""Labelled samples of a store kept on disk, so that a second training on the same store skips
the labelling (minutes: every episode's candidates are rebuilt to map its attempts to
pixels). Trial and error (:mod:`p2p_bench.methods.trials`) retrains on every earlier round's
store after each round; without this each round would relabel all of them.

A store's entry is one ``torch.save`` file in the cache folder, named by the SHA-256 of
everything the labels depend on (:func:`label_key`): the store's generation config and
committed episode count, what chose its attempts, the episodes used, the candidates, the
labelling settings, the training seed where demonstrations draw negatives from it (not for
trial-and-error attempts) and the shell UNet's SHA-256. Any change gives
another name, so an entry is never read for other labels; entries are written aside, then
renamed. The samples hold tensors (the view depths and object volumes), hundreds of MB
for a round of 32 scenes: the folder is a cache, never committed.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import torch

from p2p_data.store.episodes import Store, committed_episodes

LABELS_VERSION = 2
"""Bumped when the labelling itself changes (a new entry name for every store): 2 since
the scene TSDF renders by casting rays on its zero-level mesh (every view's depth
changed)."""

T = TypeVar("T")


def label_key(store: Store, settings: dict[str, Any]) -> str:
    """The SHA-256 naming ``store``'s entry for labels made with ``settings`` (a JSON-able
    dict: candidates, seed, episodes, labelling settings, shell UNet digest)."""
    ident = {"config_sha256": store.attrs["config_sha256"],
             "committed": sorted(committed_episodes(store)),
             "attempts_by": store.attrs.get("attempts_by", ""),
             "settings": settings, "version": LABELS_VERSION}
    return hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()


def cached(folder: str | Path, store: Store, settings: dict[str, Any], make: Callable[[], T]
           ) -> T:
    """``make()``'s labels for ``store``, read from ``folder`` when an entry of the same
    :func:`label_key` is there, else made and written there."""
    path = Path(folder) / f"{label_key(store, settings)[:32]}.pt"
    if path.is_file():
        return torch.load(path, weights_only=False)
    got = make()
    path.parent.mkdir(parents=True, exist_ok=True)
    part = path.with_suffix(".part")
    torch.save(got, part)
    os.replace(part, path)
    return got
