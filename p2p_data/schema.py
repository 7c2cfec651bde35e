"""The episode store's schema: every array with its dtype, shape, unit and frame.

Schema version 1. Every array has a leading episode axis ``N`` (the dataset's ``n``); the
shapes below are one episode's. Frames and units are those of :mod:`p2p_data.geometry`
(metres, quaternions xyzw, 4x4 ``T_a_b`` maps points from frame b to frame a; cameras in the
OpenCV frame: +x right, +y down, +z forward). ``V`` views of ``H`` x ``W`` px, the object view
``h`` x ``w`` px, ``B`` = :data:`MAX_BODIES` body slots, ``A`` stored attempts.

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

import numpy as np

from p2p_data.attempt import REASONS
from p2p_data.gen_config import GenConfig

FORMAT = "pick2place-episodes"
SCHEMA_VERSION = 1
DEPTH_STEP_M = 0.00025
MAX_DEPTH_M = DEPTH_STEP_M * np.iinfo(np.uint16).max
MAX_BODIES = 16
BODY_KINDS = ("floor", "table", "shelf", "object", "target_object", "block", "fixture")
"""Codes of ``bodies/kind``: index into this tuple; -1 marks an empty slot."""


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


def _capture_specs(cfg: GenConfig) -> list[ArraySpec]:
    v, h, w = cfg.views, cfg.height, cfg.width
    ov = cfg.task_config().object_view
    oh, ow = ov.height, ov.width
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


def _task_specs(cfg: GenConfig) -> list[ArraySpec]:
    if cfg.task == "shelf":
        return [ArraySpec("target/T_world_region", (4, 4), "float64", "m",
                          "pose of the target region (an oriented box in the shelf's level)"),
                ArraySpec("target/region_half_extents", (3,), "float64", "m",
                          "half size of the target region along its own axes")]
    return [ArraySpec("target/T_world_fixture", (4, 4), "float64", "m",
                      "pose of the L-fixture"),
            ArraySpec("target/T_world_goal", (4, 4), "float64", "m",
                      "the block's seated goal pose in the fixture")]


def _attempt_specs(cfg: GenConfig) -> list[ArraySpec]:
    a = cfg.attempts
    if a == 0:
        return []
    return [
        ArraySpec("attempts/T_pick", (a, 4, 4), "float64", "m",
                  "gripper pose T_world_G at the grasp (p2p_data.gripper frame)"),
        ArraySpec("attempts/a_insert", (a, 3), "float64", "unit vector",
                  "insertion direction in the world frame"),
        ArraySpec("attempts/T_place", (a, 4, 4), "float64", "m",
                  "gripper pose T_world_G at release"),
        ArraySpec("attempts/reward", (a,), "float32", "0 or 1", "sparse reward of the attempt"),
        ArraySpec("attempts/reason", (a,), "int8", "code",
                  f"outcome: index into {REASONS} (attribute reasons); -1 = slot not used"),
    ]


def schema(cfg: GenConfig) -> list[ArraySpec]:
    """Every array a store made with ``cfg`` holds, in a fixed order."""
    return _capture_specs(cfg) + _body_specs() + _task_specs(cfg) + _attempt_specs(cfg)
