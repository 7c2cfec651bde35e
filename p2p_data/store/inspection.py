"""What a store holds (``p2p-data info``) and whether it is sound (``p2p-data verify``)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from p2p_data.store.commits import array_crc, damaged_markers
from p2p_data.store.episodes import Store, committed_episodes, disk_bytes, open_store, read_arrays


def human_bytes(n: float) -> str:
    """``n`` bytes as B, KiB, MiB or GiB."""
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.1f} GiB"


def attempt_outcomes(store: Store) -> dict[str, int]:
    """Stored attempts of the committed episodes by outcome reason (``REASONS``), in code
    order; empty slots (reason -1: fewer attempts found than the store has room for) are
    left out. Empty for a store without attempts."""
    if "attempts/reason" not in store.arrays:
        return {}
    reasons = store.attrs["reasons"]
    counts = dict.fromkeys(reasons, 0)
    for i in committed_episodes(store):
        for code in read_arrays(store, i, ["attempts/reason"])["attempts/reason"]:
            if code >= 0:
                counts[reasons[int(code)]] += 1
    return {k: v for k, v in counts.items() if v}


def store_info(path: Path) -> dict[str, Any]:
    """A JSON-ready description: task, split, schema version, committed episodes, sizes,
    stored attempts by outcome, and per array its shape, dtype and stored bytes."""
    store = open_store(path, mode="r")
    cfg, episodes = store.config, committed_episodes(store)
    layout = store.layout
    size = disk_bytes(store.path)
    arrays = {}
    for spec in store.specs:
        arr = store.array(spec.name)
        arrays[spec.name] = {"shape": list(arr.shape), "dtype": str(arr.dtype),
                             "stored_bytes": int(arr.nbytes_stored()), "unit": spec.unit}
    return {"path": str(store.path), "task": cfg["task"], "split": cfg["split"],
            "setting": cfg["setting"], "schema_version": store.attrs["schema_version"],
            "package_version": store.attrs["package_version"],
            "renderer": store.attrs["renderer"], "episodes": len(episodes),
            "episodes_planned": layout.n, "seed": cfg["seed"], "size_on_disk": size,
            "bytes_per_episode": size // max(len(episodes), 1),
            "episodes_per_shard": layout.episodes_per_shard,
            "attempts": attempt_outcomes(store), "arrays": arrays}


@dataclass(frozen=True)
class VerifyReport:
    """Committed episodes checked, the bad ones with why, and shards left uncommitted."""

    checked: int
    bad: dict[int, list[str]]
    uncommitted: list[int]
    damaged_markers: list[str]

    @property
    def ok(self) -> bool:
        return not self.bad and not self.damaged_markers


def _check_episode(store: Store, entry: dict[str, Any]) -> list[str]:
    problems = []
    for spec in store.specs:
        try:
            a = read_arrays(store, entry["index"], [spec.name])[spec.name]
        except Exception as exc:  # a damaged chunk can fail in any codec
            problems.append(f"{spec.name}: cannot decode ({type(exc).__name__}: {exc})")
            continue
        want = entry["crc32"].get(spec.name)
        if want is None:
            problems.append(f"{spec.name}: no checksum in the commit marker")
        elif array_crc(a) != want:
            problems.append(f"{spec.name}: checksum mismatch")
    return problems


def verify_store(path: Path, progress: bool | None = None) -> VerifyReport:
    """Decode every committed episode and compare its checksums with its commit marker.
    ``progress``: a bar with the rate in episodes/s (None: only on a terminal)."""
    store = open_store(path, mode="r")
    episodes = committed_episodes(store)
    bad = {}
    for index in tqdm(sorted(episodes), desc="verify", unit="ep",
                      disable=None if progress is None else not progress):
        problems = _check_episode(store, episodes[index])
        if problems:
            bad[index] = problems
    missing = [i for i in range(store.layout.n) if i not in episodes]
    damaged = [str(p) for p in damaged_markers(store.path, store.layout.n_shards)]
    return VerifyReport(len(episodes), bad, missing, damaged)


def format_info(info: dict[str, Any]) -> str:
    """``store_info`` as text."""
    lines = [f"store {info['path']}",
             f"  task {info['task']} ({info['setting']}), split {info['split']}, base seed "
             f"{info['seed']}, schema v{info['schema_version']}, pick2place "
             f"{info['package_version']}, renderer {info['renderer']}",
             f"  {info['episodes']}/{info['episodes_planned']} episodes committed, "
             f"{human_bytes(info['size_on_disk'])} on disk, "
             f"{human_bytes(info['bytes_per_episode'])} per episode, "
             f"{info['episodes_per_shard']} episodes per shard"]
    if info["attempts"]:
        total = sum(info["attempts"].values())
        lines.append(f"  {total} stored attempts: " + ", ".join(
            f"{k} {v}" for k, v in info["attempts"].items()))
    width = max(len(n) for n in info["arrays"])
    for name, a in info["arrays"].items():
        shape = "x".join(map(str, a["shape"]))
        lines.append(f"  {name:<{width}}  {a['dtype']:<7} {shape:<22} "
                     f"{human_bytes(a['stored_bytes']):>10}  [{a['unit']}]")
    return "\n".join(lines)
