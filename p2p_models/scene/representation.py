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
  and casts rays on its zero-level mesh (open3d's ``RaycastingScene``; the grid's own
  ``ray_cast`` depends on the casts before it, see the class); the default on the CPU.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from p2p_data.camera import Camera, Intrinsics, pixel_grid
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


MESH_OFFSET_VOXELS = 0.5
"""Voxels the extracted zero-level mesh is moved along +x, +y and +z (:class:`TSDFScene`)."""


class TSDFScene:
    """Captures fused into a voxel block grid; novel views ray-cast on its zero level set.

    open3d's own ``VoxelBlockGrid.ray_cast`` is not used: it sizes its range-map fragment
    buffer (one per process) by the casts before, and a cast that needs more comes out
    partial, blocks skipped (pixels empty, or a farther surface seen through a nearer one):
    46,272 of 576,000 pixels of 30 views of a box scene differed between a first and a
    second pass in a fresh process, and casting every view twice still left 163 differing
    with the order the views were cast in. Here the grid's zero-level triangle mesh
    (marching cubes over the voxels of weight >= ``weight_threshold``) is extracted once
    and every pixel's ray cast on it with open3d's ``RaycastingScene`` (Embree): the same
    depth whatever was rendered before."""

    def __init__(self, config: TSDFSceneConfig | None = None) -> None:
        self.config = config or TSDFSceneConfig()
        self._rays = None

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
        mesh = vbg.extract_triangle_mesh(weight_threshold=c.weight_threshold)
        # open3d's marching cubes puts the level set half a voxel below the voxels' own
        # positions on every axis (depth on a box scene 3.1 mm too far, median; 0.8 mm once
        # moved back, as the grid's own ray cast: tests/models/scene/test_scene.py)
        positions = mesh.vertex.positions.to(o3c.float32) + o3c.Tensor(
            np.full(3, MESH_OFFSET_VOXELS * c.voxel_size, np.float32))
        self._rays = o3d.t.geometry.RaycastingScene()
        if len(mesh.triangle.indices):
            self._rays.add_triangles(positions, mesh.triangle.indices.to(o3c.uint32))

    def render_depth(self, intr: Intrinsics, T_world_cam: np.ndarray,
                     height: int | None = None, width: int | None = None) -> np.ndarray:
        import open3d.core as o3c

        if self._rays is None:
            raise RuntimeError("TSDFScene.render_depth before fit(captures)")
        intr = resized(intr, height, width)
        T = np.asarray(T_world_cam, float)
        u, v = pixel_grid(intr)
        # rays of camera-frame z = 1: the hit's ray parameter is its z-depth
        d = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones_like(u)], -1)
        d = d @ T[:3, :3].T
        rays = np.concatenate([np.broadcast_to(T[:3, 3], d.shape), d], -1)
        t = self._rays.cast_rays(o3c.Tensor(rays.astype(np.float32)))["t_hit"].numpy()
        depth = np.where(np.isfinite(t) & (t >= 0.01) & (t <= self.config.depth_max + 1.0),
                         t, 0.0)
        return np.ascontiguousarray(depth, dtype=np.float32)

    def render_parallel(self, T_world_cam: np.ndarray, size: float, pixels: int
                        ) -> np.ndarray:
        """(pixels, pixels) float32 distance (m) along parallel rays, 0 where nothing is hit:
        an orthographic view along ``T_world_cam``'s z axis, its rays starting on the
        camera's xy plane, ``size`` m across, row i and column j at x = (j + 0.5) *
        size / pixels - size / 2 and y likewise (OpenCV axes: x right, y down)."""
        import open3d.core as o3c

        if self._rays is None:
            raise RuntimeError("TSDFScene.render_parallel before fit(captures)")
        T = np.asarray(T_world_cam, float)
        ax = (np.arange(pixels) + 0.5) * size / pixels - size / 2
        x, y = np.meshgrid(ax, ax, indexing="xy")
        origins = T[:3, 3] + np.stack([x, y, np.zeros_like(x)], -1) @ T[:3, :3].T
        d = np.broadcast_to(T[:3, 2], origins.shape)
        rays = np.concatenate([origins, d], -1).astype(np.float32)
        t = self._rays.cast_rays(o3c.Tensor(rays))["t_hit"].numpy()
        depth = np.where(np.isfinite(t) & (t <= self.config.depth_max + 1.0), t, 0.0)
        return np.ascontiguousarray(depth, dtype=np.float32)
