"""The object view: one depth image of the object to place, as a wrist camera would see it.

The camera looks at the object's centre of mass from ``distance`` m, from ``elevation_deg``
above the horizontal and azimuth ``azimuth_deg`` (world XY plane, from +X towards +Y), like a
wrist camera held above the object before grasping. Frames: :mod:`p2p_data.geometry`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from p2p_data.camera import Camera, Intrinsics, look_at
from p2p_data.config import require
from p2p_data.sim.world import SimEnv


@dataclass(frozen=True)
class ObjectViewConfig:
    """Resolution and placement of the wrist view."""

    width: int = 160
    height: int = 120
    fov_y_deg: float = 55.0
    distance: float = 0.35
    elevation_deg: float = 65.0
    azimuth_deg: float = -90.0
    """-90: the camera sits on the -y side of the object, looking towards +y and down."""

    def __post_init__(self) -> None:
        require(8 <= self.width <= 4096 and 8 <= self.height <= 4096,
                f"object view size must be within 8..4096 px, got {self.width} x {self.height}")
        require(0 < self.fov_y_deg < 170, f"fov_y_deg must be in (0, 170), got {self.fov_y_deg}")
        require(0.05 < self.distance < 2.0, f"distance must be in (0.05, 2) m, got "
                f"{self.distance}")
        require(-89 <= self.elevation_deg <= 89, "elevation_deg must be within [-89, 89]")


@dataclass(frozen=True, eq=False)
class ObjectView:
    """``depth`` (H, W) float32 metric z-depth (m, 0 = no surface), ``mask`` (H, W) bool of
    the object's pixels, ``rgb`` (H, W, 3) uint8, the ``camera`` (intrinsics, T_world_cam)."""

    depth: np.ndarray
    mask: np.ndarray
    rgb: np.ndarray
    camera: Camera

OBJECT_VIEW_NEAR, OBJECT_VIEW_FAR = 0.02, 2.0
"""Clipping planes of the wrist view (m): its depth lies in [near, far], 0 where nothing."""


def object_view(env: SimEnv, body: int, centre: np.ndarray, cfg: ObjectViewConfig
                ) -> ObjectView:
    """Render the wrist view of ``body`` around its ``centre`` (3,) (m, world)."""
    el, az = math.radians(cfg.elevation_deg), math.radians(cfg.azimuth_deg)
    offset = cfg.distance * np.array([math.cos(el) * math.cos(az),
                                      math.cos(el) * math.sin(az), math.sin(el)])
    centre = np.asarray(centre, dtype=float)
    cam = Camera(Intrinsics.from_fov(cfg.width, cfg.height, cfg.fov_y_deg),
                 look_at(centre + offset, centre), near=OBJECT_VIEW_NEAR, far=OBJECT_VIEW_FAR)
    frame = env.render(cam)
    return ObjectView(depth=frame.depth, mask=frame.seg == body, rgb=frame.rgb, camera=cam)
