"""Dataset generation: episodes from seeds, written to a folder with their config.

For now each episode is one compressed ``.npz`` (captures and ground truth) and a preview PNG,
in a folder holding ``config.json`` (the generation config, the package version and the
renderer). Episode i is made from ``episode_seed(seed, task, split, i)`` alone, and that seed is
stored with it, so any episode can be rebuilt on its own.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import json
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from p2p_data.captures import CaptureConfig, CaptureSet, capture
from p2p_data.config import require, to_dict
from p2p_data.errors import UserError
from p2p_data.preview import save_capture_sheet
from p2p_data.seeding import SPLITS, episode_rng, episode_seed
from p2p_data.sim import SimConfig, SimEnv
from p2p_data.tabletop import BodyState, TabletopConfig, build_scene

TASKS = ("primitives",)
CONFIG_FILE = "config.json"
FORMAT = "p2p-npz-episodes"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class GenConfig:
    """What ``p2p-gen`` makes: task, split, count, seed, output folder, capture settings."""

    task: str = "primitives"
    """Task to generate (one of TASKS)."""
    n: int = 2
    """Number of episodes."""
    split: str = "train"
    """``train`` or ``test``; their seeds never overlap."""
    seed: int = 0
    """Base seed; episode i's seed derives from (seed, task, split, i)."""
    out: Path = Path("datasets/primitives-train")
    """Output folder."""
    overwrite: bool = False
    """Replace an existing output folder."""
    capture: CaptureConfig = field(default_factory=CaptureConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    scene: TabletopConfig = field(default_factory=TabletopConfig)

    def __post_init__(self) -> None:
        require(self.task in TASKS, f"unknown task {self.task!r}; available: {', '.join(TASKS)}")
        require(self.split in SPLITS, f"split must be one of {SPLITS}, got {self.split!r}")
        require(self.n >= 1, f"n must be >= 1, got {self.n}")
        require(self.seed >= 0, f"seed must be >= 0, got {self.seed}")
        object.__setattr__(self, "out", Path(self.out))


@dataclass(frozen=True)
class GenSummary:
    """What a generation run made."""

    out: Path
    episodes: int
    settled: int
    bytes_on_disk: int
    seconds: float


def package_version() -> str:
    try:
        return importlib.metadata.version("pick2place")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def make_episode(cfg: GenConfig, index: int) -> tuple[int, CaptureSet, list[BodyState], bool]:
    """Build and capture episode ``index``; returns its seed, captures, state, settled flag."""
    seed = episode_seed(cfg.seed, cfg.task, cfg.split, index)
    rng = episode_rng(seed)
    with SimEnv(cfg.sim) as env:
        states, settled = build_scene(env, rng, cfg.scene)
        captures = capture(env, (0.0, 0.0, 0.05), cfg.capture)
    return seed, captures, states, settled


def _write_episode(path: Path, seed: int, cap: CaptureSet, states: list[BodyState],
                   settled: bool) -> None:
    state_json = json.dumps([dataclasses.asdict(s) for s in states])
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, rgb=cap.rgb, depth=cap.depth, seg=cap.seg, K=cap.intrinsics.K,
                        T_world_cam=cap.T_world_cam, seed=np.int64(seed),
                        settled=np.bool_(settled), state_json=np.array(state_json))
    tmp.replace(path)  # an episode appears whole or not at all


def _prepare_out(cfg: GenConfig) -> None:
    out = cfg.out
    if out.exists() and any(out.iterdir()):
        if not cfg.overwrite:
            raise UserError(f"{out} already exists and is not empty; pass --overwrite to replace "
                            f"it or choose another --out")
        if not (out / CONFIG_FILE).is_file():
            raise UserError(f"{out} is not a pick2place dataset (no {CONFIG_FILE}); refusing to "
                            f"delete it even with --overwrite")
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)


def episode_name(index: int) -> str:
    return f"episode_{index:06d}"


def generate(cfg: GenConfig) -> GenSummary:
    """Generate ``cfg.n`` episodes into ``cfg.out``, with a progress bar."""
    _prepare_out(cfg)
    meta = {"format": FORMAT, "format_version": FORMAT_VERSION,
            "package_version": package_version(), "config": to_dict(cfg)}
    start = time.perf_counter()
    settled_count = 0
    renderer = None
    for i in tqdm(range(cfg.n), desc=f"{cfg.task}/{cfg.split}", unit="ep"):
        seed, cap, states, settled = make_episode(cfg, i)
        renderer = cap.renderer
        _write_episode(cfg.out / f"{episode_name(i)}.npz", seed, cap, states, settled)
        save_capture_sheet(cap, cfg.out / f"{episode_name(i)}.png",
                           title=f"{cfg.task} {cfg.split} episode {i} (seed {seed})")
        settled_count += settled
    meta["renderer"] = renderer
    (cfg.out / CONFIG_FILE).write_text(json.dumps(meta, indent=2, sort_keys=True))
    size = sum(p.stat().st_size for p in cfg.out.iterdir() if p.is_file())
    return GenSummary(cfg.out, cfg.n, settled_count, size, time.perf_counter() - start)
