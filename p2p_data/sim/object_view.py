"""The object view: one depth image of the object to place, as a wrist camera would see it.

The camera looks at the object's centre of mass from ``distance`` m, from ``elevation_deg``
above the horizontal and azimuth ``azimuth_deg`` (world XY plane, from +X towards +Y), like a
wrist camera held above the object before grasping. Frames: :mod:`p2p_data.geometry`.

**Framing** (``fill``, the shelf's default): the camera first looks from ``distance``, then
moves along the same line of sight (twice, :data:`FRAMING_STEPS`) until the object's mask
fills ``fill`` of the image: its
bounding box spans ``fill`` of the image's height or of its width, whichever it reaches
first (:func:`framed_distance`; apparent size goes as 1 / distance), within
[``min_distance``, ``max_distance``]. So a 9 cm object is seen from about 0.15 m and a 25 cm
one from 0.35 m, each at about the same size in pixels, as a wrist camera servoing onto its
target would; the object view's camera pose (stored with every episode) is the framed one.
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
    fill: float | None = None
    """Share of the image the object's bounding box is framed to (module docstring); None:
    the view stays at ``distance``."""
    min_distance: float = 0.08
    max_distance: float = 0.5
    """Nearest and farthest the framing camera goes from the object's centre (m)."""

    def __post_init__(self) -> None:
        require(8 <= self.width <= 4096 and 8 <= self.height <= 4096,
                f"object view size must be within 8..4096 px, got {self.width} x {self.height}")
        require(0 < self.fov_y_deg < 170, f"fov_y_deg must be in (0, 170), got {self.fov_y_deg}")
        require(0.05 < self.distance < 2.0, f"distance must be in (0.05, 2) m, got "
                f"{self.distance}")
        require(-89 <= self.elevation_deg <= 89, "elevation_deg must be within [-89, 89]")
        require(self.fill is None or 0.05 <= self.fill <= 1.0, f"fill must be in [0.05, 1] "
                f"(share of the image) or None, got {self.fill}")
        require(0.03 <= self.min_distance <= self.distance <= self.max_distance <= 2.0,
                f"need 0.03 <= min_distance <= distance <= max_distance <= 2 m, got "
                f"{self.min_distance}, {self.distance}, {self.max_distance}")


@dataclass(frozen=True, eq=False)
class ObjectView:
    """``depth`` (H, W) float32 metric z-depth (m, 0 = no surface), ``mask`` (H, W) bool of
    the object's pixels, ``rgb`` (H, W, 3) uint8, the ``camera`` (intrinsics, T_world_cam)."""

    depth: np.ndarray
    mask: np.ndarray
    rgb: np.ndarray
    camera: Camera

FRAMING_STEPS = 2
"""Moves of the framing camera: each from the last view's mask (perspective makes a near
object's size change faster than 1 / distance, so one move from afar undershoots)."""
OBJECT_VIEW_NEAR, OBJECT_VIEW_FAR = 0.02, 2.0
"""Clipping planes of the wrist view (m): its depth lies in [near, far], 0 where nothing."""


def mask_fill(mask: np.ndarray) -> float:
    """How much of the image (H, W) the mask's bounding box spans: the larger of its height
    over H and its width over W (0 for an empty mask)."""
    rows, cols = np.nonzero(mask)
    if len(rows) == 0:
        return 0.0
    return max((rows.max() - rows.min() + 1) / mask.shape[0],
               (cols.max() - cols.min() + 1) / mask.shape[1])


def framed_distance(mask: np.ndarray, distance: float, fill: float, lo: float, hi: float
                    ) -> float:
    """The distance (m) at which the object that ``mask`` (H, W) shows from ``distance`` m
    spans ``fill`` of the image (:func:`mask_fill`; size goes as 1 / distance), clipped to
    [``lo``, ``hi``]; ``distance`` itself when the mask is empty."""
    seen = mask_fill(mask)
    if seen == 0.0:
        return distance
    return float(np.clip(distance * seen / fill, lo, hi))


def _camera(centre: np.ndarray, distance: float, cfg: ObjectViewConfig) -> Camera:
    el, az = math.radians(cfg.elevation_deg), math.radians(cfg.azimuth_deg)
    offset = distance * np.array([math.cos(el) * math.cos(az),
                                  math.cos(el) * math.sin(az), math.sin(el)])
    return Camera(Intrinsics.from_fov(cfg.width, cfg.height, cfg.fov_y_deg),
                  look_at(centre + offset, centre), near=OBJECT_VIEW_NEAR, far=OBJECT_VIEW_FAR)


def object_view(env: SimEnv, body: int, centre: np.ndarray, cfg: ObjectViewConfig
                ) -> ObjectView:
    """Render the wrist view of ``body`` around its ``centre`` (3,) (m, world), framed when
    ``cfg.fill`` is set (module docstring)."""
    centre = np.asarray(centre, dtype=float)
    cam = _camera(centre, cfg.distance, cfg)
    frame = env.render(cam)
    d = cfg.distance
    for _ in range(FRAMING_STEPS if cfg.fill is not None else 0):
        d = framed_distance(frame.seg == body, d, cfg.fill, cfg.min_distance, cfg.max_distance)
        cam = _camera(centre, d, cfg)
        frame = env.render(cam)
    return ObjectView(depth=frame.depth, mask=frame.seg == body, rgb=frame.rgb, camera=cam)
