"""A scene of random primitives: boxes, cylinders and spheres dropped on a table and settled.

Not a task (no target, no success condition, not in the task registry): the smallest real
scene, for renderer benchmarks (``p2p-bench render``) and simulator tests of bodies,
physics, settling and captures.

Randomizations (all from the episode's Generator, in this order, per object)
    * object count: uniform integer in ``n_objects`` (default [3, 6]);
    * kind: box, cylinder or sphere, equally likely;
    * size: box half extents U[0.02, 0.05] m each; cylinder radius U[0.02, 0.04] m and height
      U[0.04, 0.12] m; sphere radius U[0.02, 0.04] m;
    * drop pose: x, y U[-area, area] (default 0.15 m), orientation uniform on SO(3), and z
      stacked so no two objects' bounding spheres overlap (1 cm apart, the lowest 1 cm above
      the table), so nothing starts in contact;
    * colour: RGB each U[0.2, 1.0].

Success conditions
    None: this scene has no task to succeed at. A scene whose objects do not come to rest
    within ``settle_steps``, or that roll off the table, is reported as not settled.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from p2p_data.config import require
from p2p_data.geometry import make_transform, matrix_to_pose, random_rotation
from p2p_data.sim.world import SimEnv

TABLE_HALF_SIZE = 0.5  # m, the square table top around the origin, top face at z = 0


@dataclass(frozen=True)
class TabletopConfig:
    """Randomisation ranges of the ``primitives`` scene."""

    n_objects: tuple[int, int] = (3, 6)
    """Inclusive range of the number of objects."""
    area: float = 0.15
    """Half side (m) of the square the objects are dropped over."""
    settle_steps: int = 2400
    """Physics steps allowed for the objects to come to rest."""

    def __post_init__(self) -> None:
        lo, hi = self.n_objects
        require(1 <= lo <= hi <= 20, f"n_objects must satisfy 1 <= lo <= hi <= 20, got "
                f"{self.n_objects}")
        require(0.0 < self.area < TABLE_HALF_SIZE, f"area must be in (0, {TABLE_HALF_SIZE}) m, "
                f"got {self.area}")
        require(self.settle_steps >= 24, f"settle_steps must be >= 24, got {self.settle_steps}")


@dataclass(frozen=True)
class BodyState:
    """Ground truth of one body: its pybullet id, kind, size parameters (m) and pose."""

    body: int
    kind: str
    size: tuple[float, ...]
    position: tuple[float, float, float]
    quat_xyzw: tuple[float, float, float, float]


def bounding_radius(kind: str, size: tuple[float, ...]) -> float:
    """Radius (m) of the sphere around a primitive's centre that contains it."""
    if kind == "box":
        return float(np.linalg.norm(size))
    if kind == "cylinder":
        return float(np.hypot(size[0], size[1] / 2.0))
    return float(size[0])


def _drop_object(env: SimEnv, rng: np.random.Generator, cfg: TabletopConfig, floor: float
                 ) -> tuple[int, str, tuple[float, ...], float]:
    """Drop one random primitive with its bounding sphere above ``floor``; returns its top."""
    kind = ("box", "cylinder", "sphere")[int(rng.integers(3))]
    if kind == "box":
        size = tuple(float(s) for s in rng.uniform(0.02, 0.05, size=3))
    elif kind == "cylinder":
        size = (float(rng.uniform(0.02, 0.04)), float(rng.uniform(0.04, 0.12)))
    else:
        size = (float(rng.uniform(0.02, 0.04)),)
    xy = rng.uniform(-cfg.area, cfg.area, size=2)
    radius = bounding_radius(kind, size)
    z = floor + 0.01 + radius
    T = make_transform(random_rotation(rng), (xy[0], xy[1], z))
    rgba = (*rng.uniform(0.2, 1.0, size=3), 1.0)
    if kind == "box":
        body = env.add_box(size, T, mass=0.2, rgba=rgba)
    elif kind == "cylinder":
        body = env.add_cylinder(size[0], size[1], T, mass=0.2, rgba=rgba)
    else:
        body = env.add_sphere(size[0], T, mass=0.2, rgba=rgba)
    return body, kind, size, z + radius


def build_scene(env: SimEnv, rng: np.random.Generator, cfg: TabletopConfig
                ) -> tuple[list[BodyState], bool]:
    """Add the table and objects to ``env`` and settle them.

    Returns the objects' ground truth after settling and whether they all came to rest on the
    table.
    """
    env.add_plane(0.0, half_size=TABLE_HALF_SIZE, rgba=(0.55, 0.45, 0.35, 1.0))
    n = int(rng.integers(cfg.n_objects[0], cfg.n_objects[1] + 1))
    dropped, top = [], 0.0
    for _ in range(n):
        body, kind, size, top = _drop_object(env, rng, cfg, top)
        dropped.append((body, kind, size))
    settled = env.settle(max_steps=cfg.settle_steps) is not None
    states = []
    for body, kind, size in dropped:
        pos, quat = matrix_to_pose(env.pose(body))
        on_table = bool(np.all(np.abs(pos[:2]) < TABLE_HALF_SIZE) and pos[2] > -0.01)
        settled = settled and on_table
        states.append(BodyState(body, kind, size, tuple(pos.tolist()), tuple(quat.tolist())))
    return states, settled
