"""``EpisodeDataset``: a torch Dataset over the committed episodes of an episode store.

Item ``i`` is the ``i``-th committed episode (in index order) as a dict of tensors, keyed by
the schema's array names (:mod:`p2p_data.store.schema`, ``datasets/README.md``), with one
episode's shapes, for a store of V views of H x W px and an object view of h x w px:

* ``captures/rgb`` (V, H, W, 3) uint8; ``captures/depth`` (V, H, W) float32 metres (0 = no
  surface); ``captures/seg`` (V, H, W) int16; ``captures/T_world_cam`` (V, 4, 4) float64;
  ``captures/K`` (3, 3) float64 intrinsics (pixels);
* ``object_view/rgb`` (h, w, 3) uint8, ``object_view/depth`` (h, w) float32 m,
  ``object_view/mask`` (h, w) bool, ``object_view/T_world_cam`` (4, 4), ``object_view/K``;
* ``bodies/*`` (B, ...) ground-truth bodies, ``target/*`` the task's target, ``attempts/*``
  (A, ...) where stored, ``episode/seed`` and ``episode/target_body`` () and
  ``episode/index`` () int64.

``keys`` picks a subset of the stored arrays (K matrices and the index are always included).
The store is opened lazily in each process that reads it, so the Dataset is fork-safe
and works with ``DataLoader(num_workers=...)``; nothing is read until an item is asked for.
``cache=True`` copies the store's compressed files into RAM (per process) on first use and
decodes from there: for training on stores that fit in memory compressed.

Every array read is checked against the CRC-32 its commit marker recorded (``verify=True``,
the default; about 3 ms per full episode): a damaged chunk raises a :class:`UserError`
naming the store, the episode and the array, never returns wrong values.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
import zarr
from torch.utils.data import Dataset
from zarr.core.buffer import default_buffer_prototype
from zarr.storage import MemoryStore

from p2p_data.errors import UserError
from p2p_data.store.commits import array_crc
from p2p_data.store.episodes import ZARR_DIR, committed_episodes, open_store
from p2p_data.store.location import Location
from p2p_data.store.schema import decode_depth


def _memory_copy(zarr_dir: Location) -> MemoryStore:
    """Every file of a zarr folder (or prefix), compressed as stored, in a MemoryStore."""
    proto = default_buffer_prototype()
    files = {rel: proto.buffer.from_bytes(zarr_dir.child(rel).read_bytes())
             for rel in zarr_dir.files()}
    return MemoryStore(files)


class EpisodeDataset(Dataset):
    """Committed episodes of the store at ``path``, a folder or an fsspec URL (module
    docstring for the item layout)."""

    def __init__(self, path: str | os.PathLike | Location, keys: Sequence[str] | None = None,
                 cache: bool = False, verify: bool = True) -> None:
        store = open_store(path, mode="r")
        names = [s.name for s in store.specs]
        self.keys = list(keys) if keys is not None else names
        unknown = sorted(set(self.keys) - set(names))
        if unknown:
            raise UserError(f"{path}: no arrays {unknown} in this store; it has {names}")
        self.path = store.path
        self.config = store.config
        """The generation config that made the store (JSON, as stored)."""
        self.layout = store.layout
        self.attrs = store.attrs
        self.episodes = committed_episodes(store)
        self.indices = sorted(self.episodes)
        self.cache = cache
        self.verify = verify
        self._K = {"captures/K": torch.tensor(store.attrs["captures_K"], dtype=torch.float64),
                   "object_view/K": torch.tensor(store.attrs["object_view_K"],
                                                 dtype=torch.float64)}
        self._arrays: dict[str, zarr.Array] | None = None
        self._pid: int | None = None

    def __len__(self) -> int:
        return len(self.indices)

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_arrays"], state["_pid"] = None, None  # reopened in the receiving process
        return state

    def _open(self) -> dict[str, zarr.Array]:
        if self._arrays is None or self._pid != os.getpid():
            source = self.path.child(ZARR_DIR)
            root = zarr.open_group(_memory_copy(source) if self.cache
                                   else source.zarr_store(read_only=True), mode="r")
            self._arrays = {k: root[k] for k in self.keys}  # type: ignore[misc]
            self._pid = os.getpid()
        return self._arrays

    def _read(self, arr: zarr.Array, name: str, index: int) -> np.ndarray:
        where = f"{self.path}: episode {index}, array {name}"
        try:
            a = np.asarray(arr[index])
        except Exception as exc:  # a damaged chunk can fail in any codec
            raise UserError(f"{where} cannot be read ({type(exc).__name__}: {exc}); the store "
                            f"is damaged: p2p-data verify {self.path} lists every bad "
                            f"episode") from exc
        want = self.episodes[index]["crc32"].get(name)
        if self.verify and want is not None and array_crc(a) != want:
            raise UserError(f"{where} does not match its commit checksum; the store is "
                            f"damaged: p2p-data verify {self.path} lists every bad episode")
        return a

    def episode_meta(self, i: int) -> dict[str, Any]:
        """Item ``i``'s commit entry: index, seed, checksums, body names, task state,
        attempt outcomes."""
        return self.episodes[self.indices[i]]

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        if not -len(self) <= i < len(self):
            raise IndexError(f"episode {i} out of range: {len(self)} committed episodes")
        index = self.indices[i]
        item = {"episode/index": torch.tensor(index, dtype=torch.int64), **self._K}
        for name, arr in self._open().items():
            a = self._read(arr, name, index)
            if name.endswith("/depth"):
                a = decode_depth(a)
            item[name] = torch.from_numpy(np.asarray(a))
        return item
