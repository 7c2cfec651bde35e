"""Object shells from one depth image: the observed entry depth and a predicted exit depth.

A shell (after Chavan-Dafle et al. 2022, cited by the paper) describes an object seen from one
camera as, for every pixel of its mask, the interval of z-depth ``[entry, exit]`` it occupies
along that pixel's ray: ``entry`` is the observed depth of the front surface, ``exit`` where
the ray leaves the object at the back. Depths are metric z-depth (m) in the camera's OpenCV
frame; 0 outside the mask.

Predictors share one interface, ``predict_exit(entry, mask, intrinsics) -> exit``:

* :class:`OracleShell`: ray-casts the ground-truth mesh through every masked pixel and takes
  the last intersection (open3d ``RaycastingScene.list_intersections``); an upper bound.
* :class:`p2p_models.object.shell_net.LearnedShell`: a small UNet trained on synthetic shapes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import trimesh
from scipy import ndimage

from p2p_data.camera import Intrinsics, depth_to_camera_points, pixel_grid
from p2p_data.geometry import invert_transform, transform_points


@dataclass(frozen=True, eq=False)
class Shell:
    """``entry``, ``exit`` (H, W) float32 z-depth (m, 0 outside ``mask``), ``mask`` (H, W)
    bool, the camera's ``intrinsics`` and pose ``T_world_cam`` (4, 4)."""

    entry: np.ndarray
    exit: np.ndarray
    mask: np.ndarray
    intrinsics: Intrinsics
    T_world_cam: np.ndarray

    def points(self, frame: str = "camera") -> tuple[np.ndarray, np.ndarray]:
        """Entry and exit surface points, each (N, 3), in the camera (or ``"world"``) frame."""
        front, _ = depth_to_camera_points(np.where(self.mask, self.entry, 0.0), self.intrinsics)
        back, _ = depth_to_camera_points(np.where(self.mask, self.exit, 0.0), self.intrinsics)
        if frame == "world":
            front, back = (transform_points(self.T_world_cam, p) for p in (front, back))
        return front, back

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Whether camera-frame ``points`` (N, 3) lie within the shell: projected to the
        nearest pixel, in the mask, between that pixel's entry and exit depth."""
        intr = self.intrinsics
        z = points[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.rint(intr.fx * points[:, 0] / z + intr.cx)
            v = np.rint(intr.fy * points[:, 1] / z + intr.cy)
        ok = (z > 0) & (u >= 0) & (u < intr.width) & (v >= 0) & (v < intr.height)
        ui, vi = u[ok].astype(int), v[ok].astype(int)
        inside = np.zeros(len(points), bool)
        inside[ok] = (self.mask[vi, ui] & (z[ok] >= self.entry[vi, ui])
                      & (z[ok] <= self.exit[vi, ui]))
        return inside


def border_points(shell: Shell, step: float) -> np.ndarray:
    """(N, 3) camera-frame points every ``step`` m or less along the rays of the mask's border
    pixels, from entry to exit: the walls the camera sees edge-on."""
    border = shell.mask & ~ndimage.binary_erosion(shell.mask)
    v, u = np.nonzero(border)
    if len(u) == 0:
        return np.zeros((0, 3))
    intr = shell.intrinsics
    thick = float((shell.exit - shell.entry)[border].max())
    out = []
    for frac in np.linspace(0.0, 1.0, 2 + int(np.ceil(thick / step))):
        z = shell.entry[v, u] + frac * (shell.exit[v, u] - shell.entry[v, u])
        out.append(np.stack([(u - intr.cx) / intr.fx * z, (v - intr.cy) / intr.fy * z, z], 1))
    return np.concatenate(out)


class ShellPredictor(Protocol):
    """Anything that predicts the exit depth of a masked entry depth image."""

    def predict_exit(self, entry: np.ndarray, mask: np.ndarray, intr: Intrinsics
                     ) -> np.ndarray: ...


def pixel_rays(intr: Intrinsics, mask: np.ndarray) -> np.ndarray:
    """(N, 3) ray directions with unit z (so a ray parameter is a z-depth) of masked pixels."""
    u, v = pixel_grid(intr)
    return np.stack([(u[mask] - intr.cx) / intr.fx, (v[mask] - intr.cy) / intr.fy,
                     np.ones(int(mask.sum()))], axis=1)


class OracleShell:
    """Exit depth from the ground-truth mesh (world frame) seen by a camera at
    ``T_world_cam``: the last intersection along each masked pixel's ray."""

    def __init__(self, mesh_world: trimesh.Trimesh, T_world_cam: np.ndarray) -> None:
        import open3d as o3d  # slow to import; only the oracle needs it

        mesh_cam = mesh_world.copy().apply_transform(invert_transform(T_world_cam))
        self._scene = o3d.t.geometry.RaycastingScene()
        self._scene.add_triangles(o3d.core.Tensor(np.asarray(mesh_cam.vertices, np.float32)),
                                  o3d.core.Tensor(np.asarray(mesh_cam.faces, np.uint32)))
        self._o3d = o3d

    def depth_range(self, mask: np.ndarray, intr: Intrinsics
                    ) -> tuple[np.ndarray, np.ndarray]:
        """First and last hit z-depth (H, W) of each masked pixel's ray (0: no hit)."""
        dirs = pixel_rays(intr, mask)
        rays = np.hstack([np.zeros_like(dirs), dirs]).astype(np.float32)
        hits = self._scene.list_intersections(self._o3d.core.Tensor(rays))
        ids = hits["ray_ids"].numpy().astype(np.int64)
        t = hits["t_hit"].numpy().astype(np.float64)
        first = np.full(len(dirs), np.inf)
        last = np.zeros(len(dirs))
        np.minimum.at(first, ids, t)
        np.maximum.at(last, ids, t)
        first[~np.isfinite(first)] = 0.0
        near, far = np.zeros(mask.shape, np.float32), np.zeros(mask.shape, np.float32)
        near[mask], far[mask] = first, last
        return near, far

    def predict_exit(self, entry: np.ndarray, mask: np.ndarray, intr: Intrinsics
                     ) -> np.ndarray:
        """Exit depth (H, W) float32: the last hit, never in front of ``entry``."""
        _, far = self.depth_range(mask, intr)
        return np.where(mask, np.maximum(far, entry), 0.0).astype(np.float32)


def reconstruct(predictor: ShellPredictor, depth: np.ndarray, mask: np.ndarray,
                intr: Intrinsics, T_world_cam: np.ndarray) -> Shell:
    """The shell of the object at ``mask`` in a depth image (m) from ``predictor``."""
    mask = np.asarray(mask, bool) & (np.asarray(depth) > 0)
    entry = np.where(mask, depth, 0.0).astype(np.float32)
    exit_ = predictor.predict_exit(entry, mask, intr)
    return Shell(entry, exit_, mask, intr, np.asarray(T_world_cam, float))


def clip_below(shell: Shell, floor_z: float) -> Shell:
    """``shell`` with each pixel's exit depth cut where its ray passes below the world plane
    z = ``floor_z`` (m), never in front of its entry: an object lying on a support does not
    reach under it, whatever a predictor says of its unseen back (the learned shell's
    lowest point lay a median 9 mm under the true object's on the first 30 shelf test
    scenes, in 24 of them, down to 48 mm; the true shell's at it:
    ``scripts/shell_bottom.py``)."""
    R, C = shell.T_world_cam[:3, :3], shell.T_world_cam[:3, 3]
    u, v = pixel_grid(shell.intrinsics)
    intr = shell.intrinsics
    down = (R[2, 0] * (u - intr.cx) / intr.fx + R[2, 1] * (v - intr.cy) / intr.fy
            + R[2, 2])  # world z per unit of z-depth along each pixel's ray
    with np.errstate(divide="ignore", invalid="ignore"):
        t_floor = np.where(down < 0, (floor_z - C[2]) / down, np.inf)
    cut = np.minimum(shell.exit, np.maximum(shell.entry, t_floor))
    exit_ = np.where(shell.mask, cut, 0.0).astype(np.float32)
    return Shell(shell.entry, exit_, shell.mask, shell.intrinsics, shell.T_world_cam)


def render_shell(mesh_world: trimesh.Trimesh, intr: Intrinsics, T_world_cam: np.ndarray
                 ) -> Shell:
    """The exact shell of a mesh seen by a camera (ray casting every pixel): the ground truth
    for training and testing predictors, without a simulator."""
    oracle = OracleShell(mesh_world, T_world_cam)
    everything = np.ones((intr.height, intr.width), bool)
    near, far = oracle.depth_range(everything, intr)
    mask = near > 0
    return Shell(near, np.where(mask, far, 0.0).astype(np.float32), mask, intr,
                 np.asarray(T_world_cam, float))
