"""The episode store's schema: every array with its dtype, shape, unit and frame.

Schema version 2. Every array has a leading episode axis ``N`` (the dataset's ``n``); the
shapes below are one episode's. A store's :class:`StoreLayout` (saved in its attributes)
fixes every size, so reading a store needs no task or simulator code: the task contributes
only the specs of its ``target/*`` arrays, made by the task when the store is created.
Frames and units are those of :mod:`p2p_data.geometry` (metres, quaternions xyzw, 4x4
``T_a_b`` maps points from frame b to frame a; cameras in the OpenCV frame: +x right, +y
down, +z forward). ``V`` views of ``H`` x ``W`` px, the object view ``h`` x ``w`` px, ``B`` =
:data:`MAX_BODIES` body slots, ``A`` stored attempts.

Storage (dataset card: ``datasets/README.md``):

* depth is metric z-depth quantised to :data:`DEPTH_STEP_M` (0.25 mm; error at most 0.125 mm,
  range up to 16.38 m), stored as uint16; 0 means no surface;
* images are stored losslessly with Blosc-zstd (byte shuffle): the renders are flat shaded,
  so lossless zstd is already smaller than lossless PNG (measured: 24 RGB views of a shelf
  scene, 1.38 MB raw, are 27 KB in zstd, 45 KB as PNG), and exact pixels keep the
  byte-for-byte determinism checks meaningful;
* poses are float64, unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

FORMAT = "pick2place-episodes"
SCHEMA_VERSION = 2
"""2: the store's layout is saved in its attributes (1 had it only through the task)."""
DEPTH_STEP_M = 0.00025
MAX_DEPTH_M = DEPTH_STEP_M * np.iinfo(np.uint16).max
MAX_BODIES = 16
BODY_KINDS = ("floor", "table", "shelf", "object", "target_object", "block", "fixture")
"""Codes of ``bodies/kind``: index into this tuple; -1 marks an empty slot."""
REASONS = ("success", "grasp_failed", "unreachable", "collision", "unstable", "outside_target",
           "displaced_others", "pose_mismatch")
"""Codes of ``attempts/reason``: every outcome an attempt can have (:mod:`p2p_data.sim.attempt`
says what each means); -1 marks an unused attempt slot."""


@dataclass(frozen=True)
class ArraySpec:
    """One stored array: per-episode shape and dtype, what it holds, and how it is chunked."""

    name: str
    shape: tuple[int, ...]
    dtype: str
    unit: str
    description: str
    image: bool = False
    """Images get one chunk per episode inside each shard; small arrays one chunk per shard."""


@dataclass(frozen=True)
class StoreLayout:
    """Every size a store's arrays have: ``n`` episodes in shards of ``episodes_per_shard``,
    ``views`` captures of ``height`` x ``width`` px, an object view of ``object_view``
    (h, w) px, the task's ``target`` arrays, and ``attempts`` stored attempts per episode."""

    n: int
    episodes_per_shard: int
    views: int
    height: int
    width: int
    object_view: tuple[int, int]
    target: tuple[ArraySpec, ...]
    attempts: int

    @property
    def n_shards(self) -> int:
        return -(-self.n // self.episodes_per_shard)

    def shard_range(self, shard: int) -> range:
        """Episode indices held by ``shard``."""
        return shard_range(self.n, self.episodes_per_shard, shard)


def shard_range(n: int, episodes_per_shard: int, shard: int) -> range:
    """Episode indices that shard ``shard`` of ``n`` episodes holds."""
    start = shard * episodes_per_shard
    return range(start, min(start + episodes_per_shard, n))


@dataclass(frozen=True, eq=False)
class EpisodeRecord:
    """Episode ``index``: ``arrays`` by schema name (one episode's shapes), and ``meta``
    (JSON-ready: seed, body names, task state, attempt outcomes)."""

    index: int
    seed: int
    arrays: dict[str, np.ndarray]
    meta: dict[str, Any]


def encode_depth(depth_m: np.ndarray) -> np.ndarray:
    """Metric depth (m, float) -> uint16 steps of :data:`DEPTH_STEP_M`; 0 stays 0."""
    depth_m = np.asarray(depth_m)
    if depth_m.size and (np.nanmax(depth_m) > MAX_DEPTH_M or np.nanmin(depth_m) < 0):
        raise ValueError(f"depth outside [0, {MAX_DEPTH_M:.2f}] m cannot be stored; lower the "
                         f"capture's far plane")
    return np.rint(np.nan_to_num(depth_m) / DEPTH_STEP_M).astype("<u2")


def decode_depth(steps: np.ndarray) -> np.ndarray:
    """Inverse of :func:`encode_depth`: float32 metres."""
    return (np.asarray(steps, dtype=np.float32) * np.float32(DEPTH_STEP_M)).astype(np.float32)


def _capture_specs(layout: StoreLayout) -> list[ArraySpec]:
    v, h, w = layout.views, layout.height, layout.width
    oh, ow = layout.object_view
    return [
        ArraySpec("captures/rgb", (v, h, w, 3), "uint8", "0-255", "RGB of each view", True),
        ArraySpec("captures/depth", (v, h, w), "uint16", f"{DEPTH_STEP_M} m",
                  "z-depth of each view along its optical axis; 0 = no surface", True),
        ArraySpec("captures/seg", (v, h, w), "int16", "body id",
                  "pybullet body id seen at each pixel (bodies/body_id); -1 = background", True),
        ArraySpec("captures/T_world_cam", (v, 4, 4), "float64", "m",
                  "camera-to-world pose of each view (OpenCV camera frame)"),
        ArraySpec("object_view/rgb", (oh, ow, 3), "uint8", "0-255",
                  "RGB of the wrist view of the object to place", True),
        ArraySpec("object_view/depth", (oh, ow), "uint16", f"{DEPTH_STEP_M} m",
                  "z-depth of the wrist view; 0 = no surface", True),
        ArraySpec("object_view/mask", (oh, ow), "bool", "-",
                  "pixels of the object to place in the wrist view", True),
        ArraySpec("object_view/T_world_cam", (4, 4), "float64", "m",
                  "camera-to-world pose of the wrist view (OpenCV camera frame)"),
    ]


def _body_specs() -> list[ArraySpec]:
    b = MAX_BODIES
    return [
        ArraySpec("bodies/body_id", (b,), "int32", "-", "pybullet body id; -1 = empty slot"),
        ArraySpec("bodies/kind", (b,), "int8", "code",
                  f"index into {BODY_KINDS} (attribute body_kinds); -1 = empty slot"),
        ArraySpec("bodies/T_world_body", (b, 4, 4), "float64", "m",
                  "initial pose of each body frame in the world; zeros in empty slots"),
        ArraySpec("bodies/half_extents", (b, 3), "float64", "m",
                  "half size of each body's bounding box in its own frame"),
        ArraySpec("bodies/centre", (b, 3), "float64", "m",
                  "centre of that bounding box in the body frame"),
        ArraySpec("episode/target_body", (), "int32", "-",
                  "body id of the object to pick and place"),
        ArraySpec("episode/seed", (), "int64", "-",
                  "the episode's seed, episode_seed(seed, task, split, index)"),
    ]


def _attempt_specs(layout: StoreLayout) -> list[ArraySpec]:
    a = layout.attempts
    if a == 0:
        return []
    return [
        ArraySpec("attempts/T_pick", (a, 4, 4), "float64", "m",
                  "gripper pose T_world_G at the grasp (p2p_data.sim.gripper frame)"),
        ArraySpec("attempts/a_insert", (a, 3), "float64", "unit vector",
                  "insertion direction in the world frame"),
        ArraySpec("attempts/T_place", (a, 4, 4), "float64", "m",
                  "gripper pose T_world_G at release"),
        ArraySpec("attempts/reward", (a,), "float32", "0 or 1", "sparse reward of the attempt"),
        ArraySpec("attempts/reason", (a,), "int8", "code",
                  f"outcome: index into {REASONS} (attribute reasons); -1 = slot not used"),
    ]


def schema(layout: StoreLayout) -> list[ArraySpec]:
    """Every array a store of ``layout`` holds, in a fixed order."""
    return (_capture_specs(layout) + _body_specs() + list(layout.target)
            + _attempt_specs(layout))
