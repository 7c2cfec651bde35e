"""Procedural shelves: parameters, their random ranges, boxes, a watertight mesh, bodies.

Shelf frame (m): origin on the floor at the centre of the shelf's footprint; +x along its
width, +y from the open front (y = -depth / 2) to the back (y = +depth / 2), +z up. Placed in
the world with the front facing -y, the shelf frame is the world frame shifted (see the shelf
task). Every part is an axis-aligned box in this frame.

Parts
    * horizontal boards of thickness ``board``: a floor board (top at ``level_tops[0]``), one
      board per level above it (top at ``level_tops[i]``), and a roof (bottom at
      ``roof_bottom``), spanning the inner width (between side walls) and the full depth;
    * two side walls and a back wall (each optional), of thickness ``board``, full height;
    * optional vertical dividers in the lower levels (never in the higher level, whose free
      volume is the placement target).

Randomizations (``sample_shelf``, from an explicit Generator, in this order)
    width U[0.60, 0.90] m; depth U[0.28, 0.40] m; board U[0.015, 0.025] m; number of levels
    2 or 3 (equally likely); the higher level's board top U[0.45, 0.55] m; its clear height
    U[0.25, 0.35] m; lower levels split the space below evenly, the floor board's top at the
    board thickness; dividers per lower level 0, 1 or 2 (equally likely, evenly spaced);
    side and back walls always present.

Target region: the higher level's free volume, between the side walls, from the front edge to
the back wall, from its board top to the roof's underside.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from p2p_data.config import require
from p2p_data.geometry import OrientedBox, box_between, make_transform
from p2p_data.sim.world import SimEnv

Box = tuple[tuple[float, float, float], np.ndarray]  # half extents (m), T_shelf_box


@dataclass(frozen=True)
class ShelfParams:
    """One shelf's dimensions (m). ``level_tops`` are board top heights, lowest first; the
    last is the higher level's floor. The roof's underside is at ``roof_bottom``."""

    width: float = 0.8
    depth: float = 0.35
    board: float = 0.02
    level_tops: tuple[float, ...] = (0.02, 0.5)
    roof_bottom: float = 0.8
    side_walls: bool = True
    back_wall: bool = True
    dividers: tuple[int, ...] = (0,)
    """Number of vertical dividers in each level below the higher one."""

    def __post_init__(self) -> None:
        require(0.2 <= self.width <= 2.0, f"shelf width must be in [0.2, 2] m, got {self.width}")
        require(0.1 <= self.depth <= 1.0, f"shelf depth must be in [0.1, 1] m, got {self.depth}")
        require(0.005 <= self.board <= 0.05, f"board thickness must be in [0.005, 0.05] m, "
                f"got {self.board}")
        tops = self.level_tops
        require(len(tops) >= 2, f"a shelf needs at least two levels, got level_tops={tops}")
        require(tops[0] >= self.board - 1e-9, "the floor board's top must be >= its thickness")
        gaps = np.diff([*tops, self.roof_bottom])
        require(bool(np.all(gaps > self.board + 0.05)),
                f"levels must be > 5 cm apart plus a board, got level_tops={tops}, "
                f"roof_bottom={self.roof_bottom}")
        require(len(self.dividers) == len(tops) - 1 and all(0 <= d <= 4 for d in self.dividers),
                f"dividers needs one count in [0, 4] per lower level ({len(tops) - 1}), got "
                f"{self.dividers}")

    @property
    def inner_half_width(self) -> float:
        return self.width / 2 - (self.board if self.side_walls else 0.0)

    @property
    def inner_back(self) -> float:
        return self.depth / 2 - (self.board if self.back_wall else 0.0)

    @property
    def height(self) -> float:
        return self.roof_bottom + self.board


def sample_shelf(rng: np.random.Generator) -> ShelfParams:
    """A random shelf within the ranges in the module docstring."""
    width = float(rng.uniform(0.60, 0.90))
    depth = float(rng.uniform(0.28, 0.40))
    board = float(rng.uniform(0.015, 0.025))
    n_levels = int(rng.integers(2, 4))
    top = float(rng.uniform(0.45, 0.55))
    clear = float(rng.uniform(0.25, 0.35))
    lower = np.linspace(board, top, n_levels)[:-1]
    dividers = tuple(int(d) for d in rng.integers(0, 3, size=n_levels - 1))
    return ShelfParams(width=width, depth=depth, board=board,
                       level_tops=(*(float(z) for z in lower), top), roof_bottom=top + clear,
                       dividers=dividers)


def shelf_boxes(p: ShelfParams) -> list[Box]:
    """Every part as ``(half_extents, T_shelf_box)``, in the shelf frame."""
    xi, yb, d, t = p.inner_half_width, p.inner_back, p.depth / 2, p.board
    boxes = [box_between((-xi, -d, z - t), (xi, yb, z)) for z in p.level_tops]
    boxes.append(box_between((-xi, -d, p.roof_bottom), (xi, yb, p.height)))
    if p.side_walls:
        boxes += [box_between((-p.width / 2, -d, 0.0), (-xi, d, p.height)),
                  box_between((xi, -d, 0.0), (p.width / 2, d, p.height))]
    if p.back_wall:
        boxes.append(box_between((-xi, yb, 0.0), (xi, d, p.height)))
    uppers = [*p.level_tops[1:], p.roof_bottom]
    for floor, ceiling, count in zip(p.level_tops[:-1], uppers, p.dividers, strict=False):
        for x in np.linspace(-xi, xi, count + 2)[1:-1]:
            boxes.append(box_between((x - t / 2, -d, floor), (x + t / 2, yb, ceiling - t)))
    return boxes


def target_region(p: ShelfParams, T_world_shelf: np.ndarray | None = None) -> OrientedBox:
    """The higher level's free volume as an oriented box in the world frame."""
    T = np.eye(4) if T_world_shelf is None else np.asarray(T_world_shelf, dtype=float)
    lo = np.array([-p.inner_half_width, -p.depth / 2, p.level_tops[-1]])
    hi = np.array([p.inner_half_width, p.inner_back, p.roof_bottom])
    return OrientedBox(T @ make_transform(translation=(lo + hi) / 2), (hi - lo) / 2)


def shelf_mesh(p: ShelfParams) -> trimesh.Trimesh:
    """A watertight mesh of the whole shelf (shelf frame, m): the union of its boxes."""
    parts = []
    for half, T in shelf_boxes(p):
        box = trimesh.creation.box(extents=2 * np.asarray(half), transform=T)
        parts.append(box)
    return trimesh.boolean.union(parts, engine="manifold")


def add_shelf(env: SimEnv, p: ShelfParams, T_world_shelf: np.ndarray | None = None,
              rgba: tuple[float, float, float, float] = (0.62, 0.48, 0.33, 1.0)) -> int:
    """The shelf as one static pybullet body made of its exact boxes; returns its body id."""
    return env.add_boxes(shelf_boxes(p), T_world_shelf, mass=0.0, rgba=rgba)
