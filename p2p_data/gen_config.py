"""What a dataset is made of: the generation config, and the task config it resolves to.

A :class:`GenConfig` is a dataset's identity: two runs with equal configs make identical
arrays, whatever the worker count and however often they were interrupted and resumed. How a
run is carried out (output path, workers, resume or overwrite) lives in
:class:`p2p_data.generate.RunOptions` and never changes the data.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from p2p_data.captures import CaptureConfig
from p2p_data.config import require
from p2p_data.insertion_task import BlockTaskConfig
from p2p_data.seeding import SPLITS
from p2p_data.shelf_task import SHELF_CAPTURE, ShelfTaskConfig
from p2p_data.sim import SimConfig

TASK_NAMES = ("shelf", "block-insertion")
SETTINGS = {"shelf": ("full", "limited"), "block-insertion": ("id", "ood")}
"""Per task, its settings; the first is the default. Shelf: fully accessible or the limited
workspace ball (attempts only; the scenes are the same). Block insertion: the fixture tilts
in (ID) or out of (OOD) the training distribution."""
DEFAULT_ATTEMPTS = {"shelf": 0, "block-insertion": 1}


@dataclass(frozen=True)
class GenConfig:
    """A dataset: task, setting, split, episode count, base seed, capture size, attempts."""

    task: str = "shelf"
    """``shelf`` or ``block-insertion``."""
    n: int = 20
    """Number of episodes."""
    split: str = "train"
    """``train`` or ``test``; their seeds never overlap."""
    setting: str = ""
    """A setting of the task (:data:`SETTINGS`); empty means the task's default."""
    seed: int = 0
    """Base seed; episode i's seed derives from (seed, task, split, i)."""
    views: int = 24
    """Capture views per episode."""
    width: int = 160
    """Capture width (px)."""
    height: int = 120
    """Capture height (px)."""
    attempts: int = -1
    """Attempts stored per episode; -1 means the task's default: block insertion stores the
    oracle's demonstration (1), shelf none (0; random exploration, 0.6 s per attempt)."""
    episodes_per_shard: int = 32
    """Episodes in one shard file; one writer writes a shard whole, then commits it."""
    renderer: str = "tiny"
    """``tiny`` or ``egl``: the renderer that made the pixels (they differ between the two)."""

    def __post_init__(self) -> None:
        require(self.task in TASK_NAMES, f"unknown task {self.task!r}; one of "
                f"{', '.join(TASK_NAMES)}")
        if not self.setting:
            object.__setattr__(self, "setting", SETTINGS[self.task][0])
        if self.attempts < 0:
            object.__setattr__(self, "attempts", DEFAULT_ATTEMPTS[self.task])
        require(self.setting in SETTINGS[self.task], f"setting {self.setting!r} is not one of "
                f"{self.task}'s: {', '.join(SETTINGS[self.task])}")
        require(self.split in SPLITS, f"split must be one of {SPLITS}, got {self.split!r}")
        require(self.n >= 1, f"n must be >= 1, got {self.n}")
        require(self.seed >= 0, f"seed must be >= 0, got {self.seed}")
        require(self.attempts <= 64, f"attempts must be at most 64, got {self.attempts}")
        require(not (self.task == "block-insertion" and self.attempts > 1), "block insertion "
                "stores one attempt per episode (the oracle's demonstration); use --attempts 0 "
                "or 1")
        require(1 <= self.episodes_per_shard <= 1024, "episodes_per_shard must be in 1..1024, "
                f"got {self.episodes_per_shard}")
        require(self.renderer in ("tiny", "egl"), f"renderer must be resolved to 'tiny' or "
                f"'egl' (see p2p_data.sim.resolve_renderer), got {self.renderer!r}")
        self.capture  # validates views, width and height  # noqa: B018

    @property
    def capture(self) -> CaptureConfig:
        """The task's capture rig at this config's view count and resolution."""
        base = SHELF_CAPTURE if self.task == "shelf" else CaptureConfig()
        return dataclasses.replace(base, n_views=self.views, width=self.width,
                                   height=self.height)

    @property
    def n_shards(self) -> int:
        return -(-self.n // self.episodes_per_shard)

    def shard_range(self, shard: int) -> range:
        """Episode indices held by ``shard``."""
        start = shard * self.episodes_per_shard
        return range(start, min(start + self.episodes_per_shard, self.n))

    def task_config(self) -> ShelfTaskConfig | BlockTaskConfig:
        """The task config every episode is built from."""
        sim = SimConfig(renderer=self.renderer)  # type: ignore[arg-type]
        if self.task == "shelf":
            return ShelfTaskConfig(limited_workspace=self.setting == "limited",
                                   capture=self.capture, sim=sim)
        return BlockTaskConfig(distribution=self.setting,  # type: ignore[arg-type]
                               capture=self.capture, sim=sim)
