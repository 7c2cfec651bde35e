"""Top-down heightmaps fused from the 24 captures: TransporterNet-SE(3)'s view of a scene.

Grid (world frame, m): cell ``(i, j)`` covers ``x in x_min + [i, i + 1) * cell`` and
``y in y_min + [j, j + 1) * cell``: rows run along +x, columns along +y, as in Ravens, so a
rotation by ``+theta`` about world +Z turns index offsets ``(di, dj)`` by ``+theta`` too.
``height`` is the highest captured point in the cell, in m above ``z_min``, clipped to
``[0, z_max - z_min]``; ``colour`` is that point's RGB in [0, 1].

Departure from Ravens: its three 640x480 cameras fill every 3.125 mm cell; our 24 captures of
160x120 pixels (:mod:`p2p_data.sim.captures`) leave cells without a point, and each of those takes
the height and colour of its nearest filled cell (``scipy.ndimage.distance_transform_edt``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from p2p_data.camera import depth_to_world_points
from p2p_data.config import require
from p2p_data.sim.captures import CaptureSet
from p2p_data.tasks import get_task


@dataclass(frozen=True)
class HeightmapConfig:
    """Bounds (m, world) and cell size (m) of a heightmap."""

    x_range: tuple[float, float] = (0.25, 0.75)
    y_range: tuple[float, float] = (-0.5, 0.5)
    z_range: tuple[float, float] = (0.0, 0.3)
    cell: float = 0.003125

    def __post_init__(self) -> None:
        for name in ("x_range", "y_range", "z_range"):
            lo, hi = getattr(self, name)
            require(lo < hi, f"{name} must be (lo, hi) with lo < hi, got {(lo, hi)}")
        require(0.0005 <= self.cell <= 0.05, f"cell must be in [0.5, 50] mm, got {self.cell} m")
        require(self.shape[0] >= 8 and self.shape[1] >= 8,
                f"bounds of {self.shape} cells are too small for cell {self.cell} m")

    @property
    def shape(self) -> tuple[int, int]:
        """(rows along x, columns along y)."""
        return (round((self.x_range[1] - self.x_range[0]) / self.cell),
                round((self.y_range[1] - self.y_range[0]) / self.cell))

    @classmethod
    def for_task(cls, task: str) -> HeightmapConfig:
        """The task's top-down workspace (:attr:`p2p_data.tasks.base.Task.top_down`):
        Ravens' block-insertion workspace (160 x 320 cells of 3.125 mm), or the shelf scene
        (the widest shelf and the side table, floor to above the roof: 192 x 200 cells of
        6.25 mm)."""
        b = get_task(task).top_down
        return cls(b.x_range, b.y_range, b.z_range, b.cell)

    def cell_of(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) int cell indices ``(i, j)`` of (N, 2) world points (m); may lie outside."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        lo = np.array([self.x_range[0], self.y_range[0]])
        return np.floor((xy[:, :2] - lo) / self.cell).astype(int)

    def centre_of(self, ij: np.ndarray) -> np.ndarray:
        """(N, 2) world xy (m) of the centres of (N, 2) cells ``(i, j)`` (may be fractional)."""
        ij = np.atleast_2d(np.asarray(ij, dtype=float))
        lo = np.array([self.x_range[0], self.y_range[0]])
        return lo + (ij + 0.5) * self.cell


@dataclass(frozen=True, eq=False)
class Heightmap:
    """``height`` (H, W) float32 m above ``z_min``; ``colour`` (H, W, 3) float32 in [0, 1];
    ``observed`` (H, W) bool: the cell had a point of its own (else it was filled)."""

    height: np.ndarray
    colour: np.ndarray
    observed: np.ndarray
    config: HeightmapConfig

    def image(self) -> np.ndarray:
        """(6, H, W) float32 network input: RGB, then height (m) three times, as Ravens."""
        h = self.height[None]
        return np.concatenate([self.colour.transpose(2, 0, 1), h, h, h]).astype(np.float32)


def _highest_per_cell(flat: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unique cells of ``flat`` and the index (into the inputs) of each one's highest point."""
    order = np.lexsort((z, flat))
    f = flat[order]
    last = np.flatnonzero(np.r_[f[1:] != f[:-1], True])
    return f[last], order[last]


def fuse(captures: CaptureSet, cfg: HeightmapConfig) -> Heightmap:
    """The heightmap of a scene's captures (module docstring)."""
    pts, cols = [], []
    for k in range(len(captures.depth)):
        p, uv = depth_to_world_points(captures.depth[k], captures.intrinsics,
                                      captures.T_world_cam[k])
        pts.append(p)
        cols.append(captures.rgb[k][uv[:, 1].astype(int), uv[:, 0].astype(int)])
    p, c = np.concatenate(pts), np.concatenate(cols)
    ij = cfg.cell_of(p[:, :2])
    rows, width = cfg.shape
    z_lo, z_hi = cfg.z_range
    keep = ((ij[:, 0] >= 0) & (ij[:, 0] < rows) & (ij[:, 1] >= 0) & (ij[:, 1] < width)
            & (p[:, 2] >= z_lo - cfg.cell) & (p[:, 2] <= z_hi))
    flat = ij[keep, 0] * width + ij[keep, 1]
    cells, best = _highest_per_cell(flat, p[keep, 2])
    height = np.zeros(rows * width, np.float32)
    colour = np.zeros((rows * width, 3), np.float32)
    height[cells] = np.clip(p[keep, 2][best] - z_lo, 0.0, z_hi - z_lo)
    colour[cells] = c[keep][best] / 255.0
    observed = np.zeros(rows * width, bool)
    observed[cells] = True
    shape = (rows, width)
    height, colour, observed = height.reshape(shape), colour.reshape(*shape, 3), \
        observed.reshape(shape)
    if observed.any() and not observed.all():
        _, (ni, nj) = ndimage.distance_transform_edt(~observed, return_indices=True)
        height, colour = height[ni, nj], colour[ni, nj]
    return Heightmap(height, colour, observed, cfg)
