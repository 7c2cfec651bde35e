"""End effector ``suction``: a floating suction cup, as Ravens' block insertion picks with.

Tool frame ``G`` (:mod:`p2p_data.sim.end_effector`): origin the centre of the cup's lip,
``+z`` the suction axis pointing out of the cup towards the object (for placing, ``+z`` is
``a_insert``), ``+x`` the camera side. A suction pick is a surface point, its normal (``-z``)
and a roll about it.

Geometry (m, in ``G``): the cup a cylinder of radius ``CUP_RADIUS`` (10 mm) spanning ``z``
from -0.010 to 0 (the lip at the TCP); the shaft a 16 x 16 mm box from ``z`` = -0.070 to
-0.010. Both static and teleported, like the parallel-jaw gripper.

Grip (:meth:`Suction.grip`): the cup seals when the surface under its lip is the object's and
flat: rays along ``+z`` through the lip's centre and ``SEAL_RAYS`` points on each of two
rings (the lip, radius 10 mm, and 5 mm) all hit the object within ``seal_tol`` of the centre
ray's hit along ``z``, with surface normals within ``seal_angle_deg`` of ``-z``. Over an
edge a ray misses or hits another body; over a hole the centre ray goes through: no seal,
nothing is held. A sealed cup holds the object on a fixed constraint limited to
``hold_force`` N (:mod:`p2p_data.sim.attempt`), as Ravens' suction holds by a constraint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from p2p_data.config import require
from p2p_data.geometry import make_transform, transform_points
from p2p_data.sim.end_effector import PARK, EndEffector
from p2p_data.sim.world import SimEnv

CUP_RADIUS = 0.010
CUP_LENGTH = 0.010
SHAFT_HALF = (0.008, 0.008, 0.030)
SHAFT_Z = -0.040  # centre of the shaft box along G's z
SEAL_RAYS = 8
RAY_BACK = 0.006  # rays start this far behind the lip (m) ...
RAY_AHEAD = 0.006  # ... and end this far in front of it


@dataclass(frozen=True)
class SuctionConfig:
    """Hold and seal of the suction cup."""

    hold_force: float = 50.0
    """The most force (N) the suction holds against."""
    seal_tol: float = 0.0015
    """How far (m, along the axis) the surface under the lip may depart from flat."""
    seal_angle_deg: float = 25.0
    """How far the surface normals under the lip may tilt from the suction axis."""

    def __post_init__(self) -> None:
        require(self.hold_force > 0, f"hold_force must be > 0 N, got {self.hold_force}")
        require(0 < self.seal_tol <= RAY_AHEAD, f"seal_tol must be in (0, {RAY_AHEAD}] m, "
                f"got {self.seal_tol}")
        require(0 < self.seal_angle_deg < 90, "seal_angle_deg must be in (0, 90)")


def seal_points() -> np.ndarray:
    """(1 + 2 * SEAL_RAYS, 3) the rays' points on the lip plane, in ``G`` (m)."""
    phi = np.arange(SEAL_RAYS) * 2 * np.pi / SEAL_RAYS
    rings = [r * np.column_stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)])
             for r in (0.95 * CUP_RADIUS, 0.5 * CUP_RADIUS)]
    return np.concatenate([np.zeros((1, 3)), *rings])


class Suction(EndEffector):
    """The cup and shaft in one env, and where they are (module docstring)."""

    name = "suction"
    guarded_approach = True

    def __init__(self, env: SimEnv, config: SuctionConfig | None = None,
                 bodies: tuple[int, int] | None = None) -> None:
        """Add the cup and shaft to ``env``, or take over ``bodies`` (cup, shaft) there."""
        self.env = env
        self.config = config or SuctionConfig()
        if bodies is None:
            grey = (0.25, 0.25, 0.28, 1.0)
            bodies = (env.add_cylinder(CUP_RADIUS, CUP_LENGTH, PARK, rgba=grey),
                      env.add_box(SHAFT_HALF, PARK, rgba=grey))
        self.cup, self.shaft = bodies
        self.T_world_G = PARK.copy()

    @property
    def bodies(self) -> tuple[int, int]:
        return (self.cup, self.shaft)

    @property
    def anchor(self) -> int:
        return self.cup

    @property
    def max_hold_force(self) -> float:
        return self.config.hold_force

    def move(self, T_world_G: np.ndarray, opening: float | None = None) -> None:
        T = np.asarray(T_world_G, dtype=float)
        self.T_world_G = T.copy()
        self.env.set_pose(self.cup, T @ make_transform(translation=(0.0, 0.0, -CUP_LENGTH / 2)))
        self.env.set_pose(self.shaft, T @ make_transform(translation=(0.0, 0.0, SHAFT_Z)))

    def open(self) -> None:
        """Suction off (nothing moves)."""

    def grip(self, body: int) -> str | None:
        """Seal on ``body`` at the current pose (module docstring)."""
        T = self.T_world_G
        hits = self._cast(T)
        ids = [h[0] for h in hits]
        if any(i != body for i in ids):
            missed = sum(i != body for i in ids)
            return f"the cup does not seal: {missed} of {len(ids)} rays miss the object"
        depth = np.array([h[2] for h in hits]) * (RAY_BACK + RAY_AHEAD)
        normals = np.array([h[4] for h in hits])
        tilt = np.degrees(np.arccos(np.clip(-(normals @ T[:3, 2]), -1.0, 1.0)))
        if np.abs(depth - depth[0]).max() > self.config.seal_tol:
            return (f"the cup does not seal: the surface departs "
                    f"{1000 * np.abs(depth - depth[0]).max():.1f} mm from flat under the lip")
        if tilt.max() > self.config.seal_angle_deg:
            return f"the cup does not seal: the surface tilts {tilt.max():.0f} deg under the lip"
        return None

    def _cast(self, T: np.ndarray) -> list[tuple]:
        """Rays along ``+z`` through :func:`seal_points` at pose ``T``, with the cup and
        shaft moved away so that the rays start outside every body of the end effector."""
        starts = seal_points() - np.array([0.0, 0.0, RAY_BACK])
        ends = seal_points() + np.array([0.0, 0.0, RAY_AHEAD])
        a, b = transform_points(T, starts), transform_points(T, ends)
        self.move(PARK)
        try:
            return list(self.env.client.rayTestBatch(a.tolist(), b.tolist()))
        finally:
            self.move(T)

    def in_env(self, env: SimEnv) -> Suction:
        return Suction(env, self.config, bodies=self.bodies)
