"""Ravens' L-shaped block and an L-fixture whose slot fits it.

Block frame (Ravens' ``insertion/ell.urdf``): origin at the inner corner of the L, at half
height. The L is two 0.08 x 0.03 x 0.04 m boxes: one centred at (+0.025, 0, 0) along x, one
(0.03 x 0.08 x 0.04) centred at (0, +0.025, 0) along y. Mass 0.1 kg, lateral friction 0.3.

Fixture frame: origin at the slot's inner L corner on the slot floor (z = 0); +z is the slot's
normal, out of the opening. A block resting fully inserted has ``T_fixture_block =
seated_block_pose()``, i.e. the block frame raised by half the block height. The slot is the
block's footprint grown by ``clearance`` (default 3 mm) on every side, ``wall_height`` deep;
walls are ``wall`` thick (default 5 mm; Ravens' are 2 mm, too thin for stable contacts in a
tilted fixture) and a floor plate ``floor`` thick closes the bottom, so a block can rest in a
tilted fixture (Ravens' fixture has almost none).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from p2p_data.config import require
from p2p_data.geometry import box_between, make_transform
from p2p_data.sim.world import SimEnv

ARM_LENGTH = 0.08
ARM_WIDTH = 0.03
BLOCK_HEIGHT = 0.04
ARM_OFFSET = 0.025
BLOCK_MASS = 0.1
BLOCK_FRICTION = 0.3

Box = tuple[tuple[float, float, float], np.ndarray]


def block_boxes() -> list[Box]:
    """The block's two boxes as ``(half_extents, T_block_box)`` (m)."""
    h = (ARM_LENGTH / 2, ARM_WIDTH / 2, BLOCK_HEIGHT / 2)
    return [(h, make_transform(translation=(ARM_OFFSET, 0.0, 0.0))),
            ((h[1], h[0], h[2]), make_transform(translation=(0.0, ARM_OFFSET, 0.0)))]


def block_mesh() -> trimesh.Trimesh:
    """Watertight mesh of the L-block in the block frame (m)."""
    parts = [trimesh.creation.box(extents=2 * np.asarray(h), transform=T) for h, T in block_boxes()]
    return trimesh.boolean.union(parts, engine="manifold")


def block_com() -> np.ndarray:
    """Centre of mass of the L-block in the block frame (m)."""
    return np.asarray(block_mesh().center_mass)


def add_block(env: SimEnv, T_world_block: np.ndarray | None = None,
              rgba: tuple[float, float, float, float] = (0.9, 0.45, 0.1, 1.0)) -> int:
    """The L-block as a dynamic body (Ravens' mass and friction); returns its id."""
    return env.add_boxes(block_boxes(), T_world_block, mass=BLOCK_MASS, rgba=rgba,
                         friction=BLOCK_FRICTION, com=block_com())


@dataclass(frozen=True)
class FixtureParams:
    """Fit and build of the L-fixture (m)."""

    clearance: float = 0.003
    """Gap between block and slot wall on every side."""
    wall: float = 0.005
    """Wall thickness."""
    wall_height: float = BLOCK_HEIGHT
    """Slot depth, floor to rim."""
    floor: float = 0.005
    """Floor plate thickness."""

    def __post_init__(self) -> None:
        require(0.0 < self.clearance <= 0.01, f"clearance must be in (0, 10] mm, got "
                f"{self.clearance}")
        require(0.001 <= self.wall <= 0.03, f"wall must be in [1, 30] mm, got {self.wall}")
        require(0.005 <= self.wall_height <= 0.1, "wall_height must be in [5, 100] mm")
        require(0.001 <= self.floor <= 0.03, f"floor must be in [1, 30] mm, got {self.floor}")


def fixture_boxes(p: FixtureParams) -> list[Box]:
    """Floor plate and six walls of the fixture as ``(half_extents, T_fixture_box)`` (m)."""
    a = ARM_WIDTH / 2 + p.clearance          # slot half width of each arm
    e = ARM_OFFSET + ARM_LENGTH / 2 + p.clearance  # far end of each arm
    w, top, bottom = p.wall, p.wall_height, -p.floor
    return [
        box_between((-a - w, -a - w, bottom), (e + w, a + w, 0.0)),  # floor under the x arm
        box_between((-a - w, a + w, bottom), (a + w, e + w, 0.0)),  # floor under the y arm
        box_between((-a - w, -a - w, bottom), (e + w, -a, top)),  # outer wall along x
        box_between((-a - w, -a, bottom), (-a, e + w, top)),  # outer wall along y
        box_between((e, -a, bottom), (e + w, a + w, top)),  # end of the x arm
        box_between((-a, e, bottom), (a + w, e + w, top)),  # end of the y arm
        box_between((a, a, bottom), (e, a + w, top)),  # inner wall of the x arm
        box_between((a, a + w, bottom), (a + w, e, top)),  # inner wall of the y arm
    ]


def seated_block_pose() -> np.ndarray:
    """``T_fixture_block`` of a block resting fully inserted in the slot."""
    return make_transform(translation=(0.0, 0.0, BLOCK_HEIGHT / 2))


def fixture_mesh(p: FixtureParams) -> trimesh.Trimesh:
    """Watertight mesh of the fixture in the fixture frame (m)."""
    parts = [trimesh.creation.box(extents=2 * np.asarray(h), transform=T)
             for h, T in fixture_boxes(p)]
    return trimesh.boolean.union(parts, engine="manifold")


def add_fixture(env: SimEnv, p: FixtureParams, T_world_fixture: np.ndarray | None = None,
                rgba: tuple[float, float, float, float] = (0.2, 0.6, 0.3, 1.0)) -> int:
    """The fixture as one static body; returns its id."""
    return env.add_boxes(fixture_boxes(p), T_world_fixture, mass=0.0, rgba=rgba)
