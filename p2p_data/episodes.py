"""Reading a generated dataset folder back: its metadata, its episodes, a summary."""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from p2p_data.errors import UserError
from p2p_data.generate import CONFIG_FILE, FORMAT, FORMAT_VERSION


@dataclass(frozen=True, eq=False)
class Episode:
    """One stored episode; arrays as written by :func:`p2p_data.generate.generate`.

    ``rgb`` (V, H, W, 3) uint8, ``depth`` (V, H, W) float32 m, ``seg`` (V, H, W) int32,
    ``K`` (3, 3), ``T_world_cam`` (V, 4, 4), ``state`` a list of body dicts.
    """

    seed: int
    settled: bool
    rgb: np.ndarray
    depth: np.ndarray
    seg: np.ndarray
    K: np.ndarray
    T_world_cam: np.ndarray
    state: list[dict[str, Any]]


def read_meta(path: Path) -> dict[str, Any]:
    """The dataset's ``config.json``; a clear error if ``path`` is not a dataset folder."""
    path = Path(path)
    meta_path = path / CONFIG_FILE
    if not path.is_dir():
        raise UserError(f"{path}: no such dataset folder; make one with p2p-gen")
    if not meta_path.is_file():
        raise UserError(f"{path} is not a pick2place dataset (no {CONFIG_FILE}); make one "
                        f"with p2p-gen")
    try:
        meta = json.loads(meta_path.read_text())
    except json.JSONDecodeError as exc:
        raise UserError(f"{meta_path} is not valid JSON ({exc}); regenerate the dataset") from exc
    if meta.get("format") != FORMAT or meta.get("format_version") != FORMAT_VERSION:
        raise UserError(f"{path}: format {meta.get('format')!r} v{meta.get('format_version')}, "
                        f"this version reads {FORMAT!r} v{FORMAT_VERSION}")
    return meta


def episode_paths(path: Path) -> list[Path]:
    """The dataset's episode files, in index order."""
    return sorted(Path(path).glob("episode_*[0-9].npz"))


def load_episode(path: Path, index: int) -> Episode:
    """Episode ``index`` of the dataset at ``path``."""
    read_meta(path)
    paths = episode_paths(path)
    if not 0 <= index < len(paths):
        raise UserError(f"{path}: episode {index} out of range (the dataset has {len(paths)})")
    try:
        with np.load(paths[index]) as z:
            return Episode(seed=int(z["seed"]), settled=bool(z["settled"]), rgb=z["rgb"],
                           depth=z["depth"], seg=z["seg"], K=z["K"],
                           T_world_cam=z["T_world_cam"],
                           state=json.loads(str(z["state_json"])))
    except (zipfile.BadZipFile, KeyError, ValueError, OSError) as exc:
        raise UserError(f"{paths[index]} is damaged ({exc}); regenerate the dataset") from exc


def summarise(path: Path) -> str:
    """A few lines describing the dataset at ``path``."""
    meta = read_meta(path)
    cfg = meta["config"]
    paths = episode_paths(path)
    lines = [f"dataset {path}",
             f"  task {cfg['task']}, split {cfg['split']}, base seed {cfg['seed']}, "
             f"{len(paths)} episodes (package {meta['package_version']}, "
             f"renderer {meta.get('renderer')})"]
    cap = cfg["capture"]
    lines.append(f"  captures: {cap['n_views']} views of {cap['width']}x{cap['height']} px, "
                 f"radius {cap['radius']} m")
    for i in range(len(paths)):
        ep = load_episode(path, i)
        valid = ep.depth[ep.depth > 0]
        kinds = ", ".join(s["kind"] for s in ep.state)
        lines.append(f"  episode {i}: seed {ep.seed}, settled {ep.settled}, {len(ep.state)} "
                     f"objects ({kinds}), depth {valid.min():.3f}-{valid.max():.3f} m, "
                     f"{100 * valid.size / ep.depth.size:.0f}% pixels with depth")
    return "\n".join(lines)
