"""Multi-view captures: viewpoints looking at a scene centre, rendered into stacked arrays.

The paper builds each scene representation from 24 views looking at the scene centre. Here the
views sit on rings of fixed elevation on a sphere around the centre, azimuths evenly spaced
within ``azimuth_range_deg`` (every other ring offset by half a step so the rings interleave).
Azimuth is measured in the world XY plane from +X towards +Y; elevation up from that plane.
Conventions are those of :mod:`p2p_data.geometry`.

Default resolution, 160 x 120 (4:3) at a 60 degree vertical field of view: a pixel covers
about 5 mm at the default 0.8 m radius, finer than the 4-8 mm voxels the scene fusion uses, and
24 such views render in well under a second on one CPU core with TinyRenderer, which keeps
dataset generation on a 2-core laptop practical. Raise it with ``width``/``height``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from p2p_data.camera import Camera, Intrinsics, look_at
from p2p_data.config import require
from p2p_data.sim.world import SimEnv


@dataclass(frozen=True)
class CaptureConfig:
    """How a scene is captured: view count and placement, resolution, clip planes."""

    n_views: int = 24
    """Number of views; must be a multiple of the number of elevation rings."""
    width: int = 160
    """Image width (px)."""
    height: int = 120
    """Image height (px)."""
    fov_y_deg: float = 60.0
    """Vertical field of view (degrees)."""
    radius: float = 0.8
    """Distance from each camera to the scene centre (m)."""
    elevations_deg: tuple[float, ...] = (25.0, 45.0, 65.0)
    """Elevation of each ring of views above the horizontal (degrees)."""
    azimuth_range_deg: tuple[float, float] = (0.0, 360.0)
    """Azimuths covered (degrees, from +X towards +Y); a full circle by default."""
    near: float = 0.05
    """Near clip plane (m)."""
    far: float = 5.0
    """Far clip plane (m)."""

    def __post_init__(self) -> None:
        require(self.n_views >= 1, f"n_views must be >= 1, got {self.n_views}")
        require(8 <= self.width <= 4096 and 8 <= self.height <= 4096,
                f"image size must be within 8..4096 px, got {self.width} x {self.height}")
        require(0.0 < self.fov_y_deg < 170.0,
                f"fov_y_deg must be in (0, 170), got {self.fov_y_deg}")
        require(self.radius > 0.0, f"radius must be > 0 m, got {self.radius}")
        require(len(self.elevations_deg) >= 1 and self.n_views % len(self.elevations_deg) == 0,
                f"n_views ({self.n_views}) must be a multiple of the number of elevation rings "
                f"({len(self.elevations_deg)})")
        require(all(-89.0 <= e <= 89.0 for e in self.elevations_deg),
                f"elevations must be within [-89, 89] degrees, got {self.elevations_deg}")
        lo, hi = self.azimuth_range_deg
        require(lo < hi <= lo + 360.0, f"azimuth range must satisfy lo < hi <= lo + 360, got "
                f"{self.azimuth_range_deg}")
        require(0.0 < self.near < self.radius < self.far,
                f"need 0 < near < radius < far, got {self.near}, {self.radius}, {self.far}")

    @property
    def intrinsics(self) -> Intrinsics:
        return Intrinsics.from_fov(self.width, self.height, self.fov_y_deg)


@dataclass(frozen=True, eq=False)
class CaptureSet:
    """V rendered views of one scene.

    ``rgb`` (V, H, W, 3) uint8; ``depth`` (V, H, W) float32 metric z-depth (m), 0 = no surface;
    ``seg`` (V, H, W) int32 body id (-1 background); ``intrinsics`` shared by all views;
    ``T_world_cam`` (V, 4, 4) float64 camera-to-world poses (OpenCV frame); ``renderer``.
    """

    rgb: np.ndarray
    depth: np.ndarray
    seg: np.ndarray
    intrinsics: Intrinsics
    T_world_cam: np.ndarray
    near: float
    far: float
    renderer: str

    def camera(self, i: int) -> Camera:
        """The camera of view i."""
        return Camera(self.intrinsics, self.T_world_cam[i], self.near, self.far)


def _ring_azimuths(n: int, ring: int, lo: float, hi: float) -> np.ndarray:
    full = math.isclose(hi - lo, 360.0)
    step = (hi - lo) / (n if full else max(n - 1, 1))
    offset = 0.5 * step * (ring % 2) if full else 0.0
    if not full and n == 1:
        return np.array([0.5 * (lo + hi)])
    return lo + offset + step * np.arange(n)


def viewpoints(centre: Sequence[float], config: CaptureConfig) -> np.ndarray:
    """``(V, 4, 4)`` camera poses on rings around ``centre`` (m), each looking at it, +Z up."""
    centre = np.asarray(centre, dtype=float)
    per_ring = config.n_views // len(config.elevations_deg)
    lo, hi = config.azimuth_range_deg
    poses = []
    for ring, elevation in enumerate(config.elevations_deg):
        el = math.radians(elevation)
        for az in np.radians(_ring_azimuths(per_ring, ring, lo, hi)):
            offset = config.radius * np.array([math.cos(el) * math.cos(az),
                                               math.cos(el) * math.sin(az), math.sin(el)])
            poses.append(look_at(centre + offset, centre))
    return np.stack(poses)


def capture(env: SimEnv, centre: Sequence[float], config: CaptureConfig) -> CaptureSet:
    """Render every viewpoint of ``config`` around ``centre`` in ``env``."""
    intr = config.intrinsics
    poses = viewpoints(centre, config)
    frames = [env.render(Camera(intr, T, config.near, config.far)) for T in poses]
    return CaptureSet(rgb=np.stack([f.rgb for f in frames]),
                      depth=np.stack([f.depth for f in frames]),
                      seg=np.stack([f.seg for f in frames]),
                      intrinsics=intr, T_world_cam=poses, near=config.near, far=config.far,
                      renderer=env.renderer)
