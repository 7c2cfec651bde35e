"""The object's TSDF from its shell, and the TSDF turned by any rotation (batched, torch).

Volume convention, shared with the affordance model:

* a cube of ``resolution^3`` voxels of ``voxel_size`` m, in frame ``O``: the axes of the
  object view's camera ``C`` (OpenCV: x right, y down, z forward) with the origin at the
  volume centre, ``T_cam_O`` a pure translation; the voxel size is fixed (not fitted to the
  object) so every object is at the scene's metric scale;
* ``values[k, j, i]`` is the voxel centred at ``((i, j, k) - (R - 1) / 2) * voxel_size`` in O:
  index order (z, y, x), so the depth axis comes first, as a torch ``(D, H, W)`` volume;
* values are signed distances to the surface divided by the truncation distance and clipped
  to [-1, 1]: negative inside, +1 far outside (and outside the volume).

From a shell: a voxel is inside when it projects into the mask at a depth between the
pixel's entry and exit; its distance is to the nearest shell point (entry and exit points,
and points along the rays of the mask's border pixels, which stand for the walls the camera
sees edge-on).

:func:`rotate_tsdf` resamples volumes under rotations ``R`` (3x3, O to the output frame) with
``grid_sample``: ``out(x) = in(R^-1 x)`` about the volume centre, trilinear, +1 outside.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from scipy.spatial import cKDTree

from p2p_data.config import require
from p2p_data.geometry import make_transform
from p2p_models.object.shell import Shell, border_points


@dataclass(frozen=True)
class TSDFConfig:
    """Volume size and truncation."""

    resolution: int = 32
    voxel_size: float = 0.008
    """Voxel edge (m); 32 x 8 mm = 25.6 cm, more than the widest object the gripper holds."""
    truncation_voxels: float = 3.0

    def __post_init__(self) -> None:
        require(8 <= self.resolution <= 128, "resolution must be in 8..128")
        require(0.0005 <= self.voxel_size <= 0.05, "voxel_size must be in [0.5, 50] mm")
        require(1.0 <= self.truncation_voxels <= 10.0, "truncation_voxels must be in [1, 10]")

    @property
    def truncation(self) -> float:
        return self.truncation_voxels * self.voxel_size


@dataclass(frozen=True, eq=False)
class ObjectTSDF:
    """``values`` (R, R, R) float32 in [-1, 1] (index order z, y, x of frame O), ``T_cam_O``
    (4, 4) the volume frame in the camera frame, the ``config``."""

    values: np.ndarray
    T_cam_O: np.ndarray
    config: TSDFConfig

    def centres(self) -> np.ndarray:
        """(R, R, R, 3) voxel centres (x, y, z) in O (m)."""
        return voxel_centres(self.config)

    def inside_points(self) -> np.ndarray:
        """(N, 3) centres (O frame, m) of the voxels inside the object."""
        return self.centres()[self.values < 0]


def voxel_centres(cfg: TSDFConfig) -> np.ndarray:
    """(R, R, R, 3) voxel centres (x, y, z) in O (m) for ``values[z, y, x]``."""
    r = cfg.resolution
    ax = (np.arange(r) - (r - 1) / 2) * cfg.voxel_size
    z, y, x = np.meshgrid(ax, ax, ax, indexing="ij")
    return np.stack([x, y, z], axis=-1)


class ObjectTooLarge(ValueError):
    """The object does not fit the TSDF volume (the model's fixed object input)."""


def shell_tsdf(shell: Shell, cfg: TSDFConfig | None = None) -> ObjectTSDF:
    """The TSDF of ``shell`` in a volume centred on the shell's bounding box;
    :class:`ObjectTooLarge` if the object does not fit."""
    cfg = cfg or TSDFConfig()
    front, back = shell.points()
    if len(front) == 0:
        raise ValueError("the shell's mask is empty: nothing to build a TSDF of")
    surface = np.concatenate([front, back, border_points(shell, cfg.voxel_size / 2)])
    lo, hi = surface.min(axis=0), surface.max(axis=0)
    span = cfg.resolution * cfg.voxel_size - 2 * cfg.truncation
    if (hi - lo).max() > span:
        raise ObjectTooLarge(f"object spans {(hi - lo).max():.3f} m, more than the volume holds "
                         f"({span:.3f} m); raise TSDFConfig.resolution or voxel_size")
    centre = (lo + hi) / 2
    pts = voxel_centres(cfg).reshape(-1, 3) + centre
    dist, _ = cKDTree(surface).query(pts, distance_upper_bound=cfg.truncation)
    dist = np.minimum(dist, cfg.truncation) / cfg.truncation
    values = np.where(shell.contains(pts), -dist, dist).reshape((cfg.resolution,) * 3)
    return ObjectTSDF(values.astype(np.float32), make_transform(translation=centre), cfg)


def rotate_tsdf(values: torch.Tensor, rotations: torch.Tensor) -> torch.Tensor:
    """``values`` (R, R, R) or (B, R, R, R) resampled under ``rotations`` (B, 3, 3) or
    (3, 3): ``out[b](x) = values[b or 0](rotations[b]^-1 x)``; returns (B, R, R, R)."""
    vol = values if values.dim() == 4 else values.unsqueeze(0)
    rot = rotations if rotations.dim() == 3 else rotations.unsqueeze(0)
    if vol.shape[0] == 1 and rot.shape[0] > 1:
        vol = vol.expand(rot.shape[0], -1, -1, -1)
    theta = torch.cat([rot.transpose(1, 2), torch.zeros(rot.shape[0], 3, 1, dtype=rot.dtype,
                                                        device=rot.device)], dim=2)
    grid = torch.nn.functional.affine_grid(theta.to(vol.dtype), [vol.shape[0], 1, *vol.shape[1:]],
                                           align_corners=False)
    out = torch.nn.functional.grid_sample((vol - 1.0).unsqueeze(1), grid, mode="bilinear",
                                          padding_mode="zeros", align_corners=False)
    return out.squeeze(1) + 1.0
