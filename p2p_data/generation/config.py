"""What a dataset is made of: the generation config, and the task config it resolves to.

A :class:`GenConfig` is a dataset's identity: two runs with equal configs make identical
arrays, whatever the worker count and however often they were interrupted and resumed. How a
run is carried out (output path, workers, resume or overwrite) lives in
:class:`p2p_data.generation.generate.RunOptions` and never changes the data.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from p2p_data.camera import Intrinsics
from p2p_data.config import from_dict, require, to_dict
from p2p_data.seeding import SPLITS
from p2p_data.sim.captures import CaptureConfig
from p2p_data.sim.world import SimConfig
from p2p_data.store.episodes import Store, json_hash
from p2p_data.store.schema import StoreLayout, shard_range
from p2p_data.tasks import TASKS, Task
from p2p_data.version import package_version

TASK_NAMES = tuple(TASKS)
SETTINGS = {name: t.settings for name, t in TASKS.items()}
"""Per task, its settings; the first is the default. Shelf: fully accessible or the limited
workspace ball (attempts only; the scenes are the same). Block insertion: the fixture tilts
in (ID) or out of (OOD) the training distribution."""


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
    test_set: str = ""
    """The object set of test episodes, for tasks that have one (shelf: ``ycb-like``, the
    default, or ``ycb``); empty means the task's default."""
    ycb_root: str = ""
    """The YCB folder (standard layout) for ``test_set="ycb"``."""

    def __post_init__(self) -> None:
        require(self.task in TASKS, f"unknown task {self.task!r}; one of "
                f"{', '.join(TASKS)}")
        task = self.task_spec
        if not self.setting:
            object.__setattr__(self, "setting", task.settings[0])
        if self.attempts < 0:
            object.__setattr__(self, "attempts", task.default_attempts)
        require(self.setting in task.settings, f"setting {self.setting!r} is not one of "
                f"{self.task}'s: {', '.join(task.settings)}")
        require(self.split in SPLITS, f"split must be one of {SPLITS}, got {self.split!r}")
        require(not self.test_set or self.test_set in task.test_sets, f"test set "
                f"{self.test_set!r} is not one of {self.task}'s: "
                f"{', '.join(task.test_sets) or 'none (its objects are fixed)'}")
        require(self.n >= 1, f"n must be >= 1, got {self.n}")
        require(self.seed >= 0, f"seed must be >= 0, got {self.seed}")
        require(self.attempts <= 64, f"attempts must be at most 64, got {self.attempts}")
        require(self.attempts <= task.max_attempts, f"{self.task} stores at most "
                f"{task.max_attempts} attempt(s) per episode; use --attempts 0 to "
                f"{task.max_attempts}")
        require(1 <= self.episodes_per_shard <= 1024, "episodes_per_shard must be in 1..1024, "
                f"got {self.episodes_per_shard}")
        require(self.renderer in ("tiny", "egl"), f"renderer must be resolved to 'tiny' or "
                f"'egl' (see p2p_data.sim.world.resolve_renderer), got {self.renderer!r}")
        self.capture  # validates views, width and height  # noqa: B018

    @property
    def task_spec(self) -> Task:
        """The task (:mod:`p2p_data.tasks`) this dataset is made of."""
        return TASKS[self.task]

    @property
    def capture(self) -> CaptureConfig:
        """The task's capture rig at this config's view count and resolution."""
        return dataclasses.replace(self.task_spec.capture(), n_views=self.views,
                                   width=self.width, height=self.height)

    @property
    def n_shards(self) -> int:
        return -(-self.n // self.episodes_per_shard)

    def shard_range(self, shard: int) -> range:
        """Episode indices held by ``shard``."""
        return shard_range(self.n, self.episodes_per_shard, shard)

    def task_config(self) -> Any:
        """The task config every episode is built from."""
        sim = SimConfig(renderer=self.renderer)  # type: ignore[arg-type]
        return self.task_spec.config(self.setting, self.capture, sim, self.test_set,
                                     self.ycb_root)

    def layout(self) -> StoreLayout:
        """Every size of the store this config makes (:mod:`p2p_data.store.schema`)."""
        ov = self.task_config().object_view
        return StoreLayout(self.n, self.episodes_per_shard, self.views, self.height,
                           self.width, (ov.height, ov.width),
                           tuple(self.task_spec.target_specs()), self.attempts)


def config_hash(cfg: GenConfig) -> str:
    """SHA-256 of the config's canonical JSON: a dataset's identity."""
    return json_hash(to_dict(cfg))


def store_attributes(cfg: GenConfig) -> dict[str, Any]:
    """What a store made with ``cfg`` records about itself besides its layout: the config
    and its hash, the task config, the package version, the renderer and the intrinsics."""
    task_cfg = cfg.task_config()
    ov = task_cfg.object_view
    return {"task": cfg.task, "split": cfg.split, "setting": cfg.setting,
            "config": to_dict(cfg), "config_sha256": config_hash(cfg),
            "task_config": to_dict(task_cfg), "package_version": package_version(),
            "renderer": cfg.renderer, "captures_K": task_cfg.capture.intrinsics.K.tolist(),
            "object_view_K": Intrinsics.from_fov(ov.width, ov.height, ov.fov_y_deg).K.tolist()}


def stored_config(store: Store) -> GenConfig:
    """The generation config that made ``store``."""
    return from_dict(GenConfig, store.config, f"{store.path} config")
