"""The episode store: one zarr v3 group of arrays with a leading episode axis, plus commits.

Layout of a store folder (or object prefix: any fsspec URL, :mod:`p2p_data.store.location`)::

    DIR/episodes.zarr/   zarr v3 group; its attributes hold the format, schema version,
                         generation config, task config, package version and renderer
    DIR/episodes.zarr/<group>/<array>/c/...   chunk and shard files
    DIR/commits/shard-<k>.json                commit markers (p2p_data.store.commits)

Shard ``k`` holds episodes ``[k E, (k + 1) E)`` (``E`` = ``episodes_per_shard``) of every
array: images (schema ``image=True``) in one shard file of E one-episode chunks, small arrays
in one chunk of E episodes. Exactly one writer writes a shard, whole, in one call per array,
after deleting whatever an interrupted run left there; then it writes the shard's commit
marker. An episode is visible only through its shard's marker.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import zarr
from zarr.codecs import BloscCodec
from zarr.core.sync import sync

from p2p_data.config import from_dict, to_dict
from p2p_data.errors import UserError
from p2p_data.store.commits import array_crc, read_marker, remove_marker, write_marker
from p2p_data.store.location import Location
from p2p_data.store.schema import (
    BODY_KINDS,
    DEPTH_STEP_M,
    FORMAT,
    REASONS,
    SCHEMA_VERSION,
    ArraySpec,
    EpisodeRecord,
    StoreLayout,
    schema,
)

ZARR_DIR = "episodes.zarr"
COMPRESSOR = BloscCodec(cname="zstd", clevel=5, shuffle="shuffle")


def json_hash(doc: Any) -> str:
    """SHA-256 of a JSON document's canonical text (sorted keys, no spaces)."""
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True, eq=False)
class Store:
    """An open store: its location (a folder or URL), zarr group, layout, attributes and
    arrays. ``attrs["config"]`` is the generation config that made it (JSON; the
    generator's :class:`p2p_data.generation.config.GenConfig`), ``attrs["config_sha256"]``
    its identity."""

    path: Location
    root: zarr.Group
    layout: StoreLayout
    attrs: dict[str, Any]
    arrays: dict[str, zarr.Array]
    """Every schema array, by name."""

    @property
    def specs(self) -> list[ArraySpec]:
        return schema(self.layout)

    @property
    def config(self) -> dict[str, Any]:
        """The generation config that made the store, as stored (JSON)."""
        return self.attrs["config"]

    def array(self, name: str) -> zarr.Array:
        return self.arrays[name]


def _create_array(root: zarr.Group, spec: ArraySpec, layout: StoreLayout) -> None:
    e = layout.episodes_per_shard
    shape = (layout.n, *spec.shape)
    if spec.image:
        chunks, shards = (1, *spec.shape), (e, *spec.shape)
    else:
        chunks, shards = (e, *spec.shape), None
    fill = False if spec.dtype == "bool" else 0
    root.create_array(spec.name, shape=shape, dtype=spec.dtype, chunks=chunks, shards=shards,
                      compressors=COMPRESSOR, fill_value=fill,
                      dimension_names=("episode", *[f"d{i}" for i in range(len(spec.shape))]),
                      attributes={"unit": spec.unit, "description": spec.description})


def create_store(path: str | Path | Location, layout: StoreLayout, attrs: dict[str, Any]
                 ) -> Store:
    """Make an empty store of ``layout`` at ``path`` (which must not hold one). ``attrs``:
    the maker's description (JSON-ready), which must hold ``config`` (the generation config)
    and ``config_sha256`` (its identity, compared by every commit marker); the format,
    schema version, layout and code tables are added here."""
    missing = {"config", "config_sha256"} - set(attrs)
    if missing:
        raise ValueError(f"store attributes lack {sorted(missing)}")
    loc = Location.of(path)
    loc.mkdirs()
    zstore = loc.child(ZARR_DIR).zarr_store(read_only=False)
    full = {**attrs, "format": FORMAT, "schema_version": SCHEMA_VERSION,
            "layout": to_dict(layout), "n_episodes": layout.n,
            "episodes_per_shard": layout.episodes_per_shard, "depth_step_m": DEPTH_STEP_M,
            "body_kinds": list(BODY_KINDS), "reasons": list(REASONS)}
    root = zarr.open_group(zstore, mode="w-", attributes=full)
    for spec in schema(layout):
        _create_array(root, spec, layout)
    return open_store(loc)


def is_store(path: str | Path | Location) -> bool:
    try:
        return Location.of(path).child(ZARR_DIR, "zarr.json").is_file()
    except OSError:  # an unreachable object store
        return False


def open_store(path: str | Path | Location, mode: str = "r+") -> Store:
    """Open the store at ``path`` (a folder or URL); a clear error if it is not one this
    version reads."""
    loc = Location.of(path)
    if not is_store(loc):
        what = "does not exist" if not loc.exists() else f"has no {ZARR_DIR}/zarr.json"
        raise UserError(f"{loc} is not a pick2place episode store ({what}); make one with "
                        f"p2p-gen")
    try:
        root = zarr.open_group(loc.child(ZARR_DIR).zarr_store(read_only=mode == "r"),
                               mode=mode)
        attrs = dict(root.attrs)
    except Exception as exc:  # zarr raises many kinds on damaged metadata
        raise UserError(f"{loc.child(ZARR_DIR)}: cannot open ({type(exc).__name__}: {exc}); the "
                        f"store's metadata is damaged, regenerate it") from exc
    if attrs.get("format") != FORMAT:
        raise UserError(f"{loc}: not a {FORMAT} store (format {attrs.get('format')!r})")
    if attrs.get("schema_version") != SCHEMA_VERSION:
        raise UserError(f"{loc}: schema version {attrs.get('schema_version')}, this package "
                        f"reads version {SCHEMA_VERSION}; regenerate it with this version")
    layout = from_dict(StoreLayout, attrs["layout"], "layout")
    arrays = {}
    for spec in schema(layout):
        try:
            arrays[spec.name] = root[spec.name]
        except Exception as exc:
            raise UserError(f"{loc.child(ZARR_DIR)}: array {spec.name} is missing or damaged "
                            f"({type(exc).__name__}); regenerate the store") from exc
    return Store(loc, root, layout, attrs, arrays)


def _delete_shard_data(store: Store, shard: int) -> None:
    for spec in store.specs:
        arr = store.array(spec.name)
        key = arr.metadata.encode_chunk_key((shard,) + (0,) * len(spec.shape))
        sync(arr.store_path.store.delete(f"{arr.path}/{key}"))


def write_shard(store: Store, shard: int, records: list[EpisodeRecord]) -> None:
    """Write shard ``shard`` whole from its episodes' records, then commit it."""
    rng = store.layout.shard_range(shard)
    if [r.index for r in records] != list(rng):
        raise ValueError(f"shard {shard} holds episodes {list(rng)}, got "
                         f"{[r.index for r in records]}")
    remove_marker(store.path, shard)
    _delete_shard_data(store, shard)
    for spec in store.specs:
        store.array(spec.name)[rng.start:rng.stop] = np.stack([r.arrays[spec.name]
                                                               for r in records])
    episodes = [{"index": r.index, "seed": r.seed, "meta": r.meta,
                 "crc32": {k: array_crc(v) for k, v in r.arrays.items()}} for r in records]
    write_marker(store.path, shard, {"config_sha256": store.attrs["config_sha256"],
                                     "package_version": store.attrs["package_version"],
                                     "episodes": episodes})


def committed_shards(store: Store) -> dict[int, dict[str, Any]]:
    """Valid markers by shard index (markers of another config count as absent)."""
    out = {}
    for k in range(store.layout.n_shards):
        marker = read_marker(store.path, k)
        if marker is not None and marker.get("config_sha256") == store.attrs["config_sha256"]:
            out[k] = marker
    return out


def committed_episodes(store: Store) -> dict[int, dict[str, Any]]:
    """Each committed episode's marker entry (index, seed, crc32, meta), by index."""
    return {e["index"]: e for m in committed_shards(store).values() for e in m["episodes"]}


def read_arrays(store: Store, index: int, names: list[str] | None = None
                ) -> dict[str, np.ndarray]:
    """Episode ``index``'s stored arrays (stored dtypes: depth in uint16 steps)."""
    names = names if names is not None else [s.name for s in store.specs]
    return {name: store.array(name)[index] for name in names}


def disk_bytes(path: str | Path | Location) -> int:
    """Bytes of every file under ``path``."""
    return Location.of(path).tree_bytes()


def remove_store(path: str | Path | Location) -> None:
    """Delete a store folder; refuses anything that is not a store."""
    loc = Location.of(path)
    if not is_store(loc):
        raise UserError(f"{loc} is not a pick2place episode store; refusing to delete it "
                        f"(choose another --out)")
    loc.remove_tree()
