"""Commit markers: a shard's episodes exist only once its marker is written, after its data.

One JSON file per shard, ``<store>/commits/shard-<k>.json``, written by the shard's only writer
after every array of the shard: its episodes' indices, seeds, per-array CRC-32 checksums of
the stored bytes, and metadata (body names, task state, attempt outcomes). The marker carries
its own CRC-32, so a marker torn by a crash reads as absent, and it is written atomically
(:meth:`p2p_data.store.location.Location.write_atomic`), so readers never see half of one.
Readers trust only valid markers.
"""

from __future__ import annotations

import json
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from p2p_data.store.location import Location

COMMITS = "commits"


def jsonable(value: Any) -> Any:
    """``value`` with numpy scalars and arrays turned into plain Python (for JSON)."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def array_crc(a: np.ndarray) -> int:
    """CRC-32 of an array's C-order bytes."""
    return zlib.crc32(np.ascontiguousarray(a).tobytes())


def _body_crc(body: dict[str, Any]) -> int:
    return zlib.crc32(json.dumps(body, sort_keys=True, separators=(",", ":")).encode())


def marker_path(store: Path, shard: int) -> Path:
    """A local store's marker file for ``shard``."""
    return Path(store) / COMMITS / f"shard-{shard:06d}.json"


def marker_location(store: str | Path | Location, shard: int) -> Location:
    """The marker of ``shard`` in a local or remote store (:mod:`p2p_data.store.location`)."""
    return Location.of(store).child(COMMITS, f"shard-{shard:06d}.json")


def write_marker(store: str | Path | Location, shard: int, body: dict[str, Any]) -> None:
    """Commit ``shard``: write its marker atomically (locally a temporary file, fsync and
    rename; on an object store one PUT)."""
    body = jsonable({**body, "shard": shard})
    text = json.dumps({**body, "crc32": _body_crc(body)}, sort_keys=True, indent=1)
    marker_location(store, shard).write_atomic(text.encode())


def read_marker(store: str | Path | Location, shard: int) -> dict[str, Any] | None:
    """The shard's marker, or None if it is missing, torn or fails its checksum."""
    try:
        data = json.loads(marker_location(store, shard).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or "crc32" not in data:
        return None
    crc = data.pop("crc32")
    return data if crc == _body_crc(data) and data.get("shard") == shard else None


def remove_temporaries(store: str | Path | Location) -> None:
    """Delete the temporaries left by a writer that died between writing and renaming: marker
    temporaries and zarr's chunk temporaries (``<chunk>.<hex>.partial``, which a local zarr
    store renames onto the chunk once written). Local stores only: an object store writes
    each object in one PUT. Call it only while no writer runs (on resume)."""
    local = Location.of(store).local
    if local is not None:
        for tmp in [*(local / COMMITS).glob(".shard-*.tmp"), *local.rglob("*.partial")]:
            tmp.unlink(missing_ok=True)


def remove_marker(store: str | Path | Location, shard: int) -> None:
    marker_location(store, shard).delete()


def damaged_markers(store: str | Path | Location, n_shards: int) -> list[str]:
    """Marker files that exist but do not read as valid (shards to regenerate)."""
    return [str(marker_location(store, k)) for k in range(n_shards)
            if marker_location(store, k).exists() and read_marker(store, k) is None]
