"""Scene representations: fitted to a scene's captures, rendering depth from any camera.

One interface, :class:`SceneRepresentation`: ``fit(captures)`` then
``render_depth(intrinsics, T_world_cam, height, width)``, which returns metric z-depth
(H, W) float32 in metres, 0 where nothing is seen (frames: :mod:`p2p_data.geometry`; cameras
in the OpenCV frame). ``height`` and ``width`` default to the intrinsics' own; others rescale
the intrinsics (a coarser or finer render of the same view).

Backends:

* :class:`OracleScene`: re-renders the simulator's world (a :class:`p2p_data.sim.world.Snapshot`):
  the upper bound, and the "direct rendering" the paper contrasts with NeRF;
* :class:`TSDFScene`: fuses the captures' depth into open3d's ``t.geometry.VoxelBlockGrid``
  and ray-casts it, passing only the grid's active blocks (passing every key of the hash map
  can hang in open3d 0.20); the default on the CPU.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from p2p_data.camera import Camera, Intrinsics
from p2p_data.config import require
from p2p_data.geometry import invert_transform
from p2p_data.sim.captures import CaptureSet
from p2p_data.sim.world import SimEnv, Snapshot


class SceneRepresentation(Protocol):
    """Fit to captures; render depth from any camera."""

    def fit(self, captures: CaptureSet) -> None: ...

    def render_depth(self, intr: Intrinsics, T_world_cam: np.ndarray,
                     height: int | None = None, width: int | None = None) -> np.ndarray: ...


def resized(intr: Intrinsics, height: int | None, width: int | None) -> Intrinsics:
    """``intr`` for an image of ``height`` x ``width`` px covering the same view."""
    h, w = height or intr.height, width or intr.width
    if (h, w) == (intr.height, intr.width):
        return intr
    sx, sy = w / intr.width, h / intr.height
    return Intrinsics(w, h, intr.fx * sx, intr.fy * sy, (intr.cx + 0.5) * sx - 0.5,
                      (intr.cy + 0.5) * sy - 0.5)


class OracleScene:
    """Depth rendered by the simulator from a snapshot of the scene (``fit`` is a no-op)."""

    def __init__(self, snapshot: Snapshot, near: float = 0.05, far: float = 5.0) -> None:
        self.snapshot, self.near, self.far = snapshot, near, far
        self._env: SimEnv | None = None

    def fit(self, captures: CaptureSet) -> None:
        self.near, self.far = captures.near, captures.far

    def render_depth(self, intr: Intrinsics, T_world_cam: np.ndarray,
                     height: int | None = None, width: int | None = None) -> np.ndarray:
        if self._env is None:
            self._env = SimEnv.from_snapshot(self.snapshot)
        cam = Camera(resized(intr, height, width), np.asarray(T_world_cam, float), self.near,
                     self.far)
        return self._env.render(cam).depth

    def close(self) -> None:
        if self._env is not None:
            self._env.close()
            self._env = None


@dataclass(frozen=True)
class TSDFSceneConfig:
    """Fusion settings (m)."""

    voxel_size: float = 0.004
    block_resolution: int = 8
    trunc_voxels: float = 4.0
    depth_max: float = 2.0
    """Depth beyond this (m) is not fused (far floor and walls)."""
    block_count: int = 40000
    weight_threshold: float = 1.0

    def __post_init__(self) -> None:
        require(0.0005 <= self.voxel_size <= 0.05, "voxel_size must be in [0.5, 50] mm")
        require(self.depth_max > 0 and self.trunc_voxels >= 1, "depth_max > 0, trunc >= 1")


class TSDFScene:
    """Captures fused into a voxel block grid, ray-cast for novel views."""

    def __init__(self, config: TSDFSceneConfig | None = None) -> None:
        self.config = config or TSDFSceneConfig()
        self._vbg = None
        self._blocks = None

    def fit(self, captures: CaptureSet) -> None:
        import open3d as o3d  # slow to import
        import open3d.core as o3c

        c = self.config
        vbg = o3d.t.geometry.VoxelBlockGrid(
            attr_names=("tsdf", "weight"), attr_dtypes=(o3c.float32, o3c.float32),
            attr_channels=((1), (1)), voxel_size=c.voxel_size,
            block_resolution=c.block_resolution, block_count=c.block_count)
        K = o3c.Tensor(captures.intrinsics.K, o3c.float64)
        for depth, T in zip(captures.depth, captures.T_world_cam, strict=True):
            img = o3d.t.geometry.Image(o3c.Tensor(np.ascontiguousarray(depth, np.float32)))
            ext = o3c.Tensor(invert_transform(T), o3c.float64)
            blocks = vbg.compute_unique_block_coordinates(
                img, K, ext, depth_scale=1.0, depth_max=c.depth_max,
                trunc_voxel_multiplier=c.trunc_voxels)
            vbg.integrate(blocks, img, K, ext, depth_scale=1.0, depth_max=c.depth_max,
                          trunc_voxel_multiplier=c.trunc_voxels)
        hashmap = vbg.hashmap()
        self._blocks = hashmap.key_tensor()[hashmap.active_buf_indices().to(o3c.int64)]
        self._vbg = vbg

    def render_depth(self, intr: Intrinsics, T_world_cam: np.ndarray,
                     height: int | None = None, width: int | None = None) -> np.ndarray:
        import open3d as o3d

        if self._vbg is None:
            raise RuntimeError("TSDFScene.render_depth before fit(captures)")
        intr = resized(intr, height, width)
        # open3d reports growing its range-map buffers on stdout; keep that out of our output
        with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
            depth = self._ray_cast(intr, T_world_cam)["depth"].numpy()[..., 0]
            if not (depth > 0).any():
                # open3d sizes its range-map fragments on the first cast; when that cast
                # needs more (a small image seeing much), it reallocates and returns an
                # empty image: the second cast, with the grown buffers, is the real one
                depth = self._ray_cast(intr, T_world_cam)["depth"].numpy()[..., 0]
        return np.ascontiguousarray(depth, dtype=np.float32)

    def _ray_cast(self, intr: Intrinsics, T_world_cam: np.ndarray) -> dict:
        import open3d.core as o3c

        c = self.config
        return self._vbg.ray_cast(
            block_coords=self._blocks, intrinsic=o3c.Tensor(intr.K, o3c.float64),
            extrinsic=o3c.Tensor(invert_transform(np.asarray(T_world_cam, float)),
                                 o3c.float64),
            width=intr.width, height=intr.height, render_attributes=["depth"],
            depth_scale=1.0, depth_min=0.01, depth_max=c.depth_max + 1.0,
            weight_threshold=c.weight_threshold, trunc_voxel_multiplier=c.trunc_voxels,
            range_map_down_factor=8)
