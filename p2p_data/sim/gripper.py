"""End effector ``parallel-jaw``: a floating two-finger gripper (Robotiq 2F-85-like).

Gripper frame ``G`` (the tool frame of :mod:`p2p_data.sim.end_effector`)
    * origin midway between the two finger pads' centres;
    * ``+z`` the approach direction: the palm normal, pointing from the palm past the
      fingertips towards the object (for placing, ``+z`` is ``a_insert``);
    * ``+y`` the closing axis: one finger at ``+y``, the other at ``-y``, moving towards
      ``y = 0`` when closing;
    * ``+x = y x z``: the side the wrist camera sits on ("camera side").

Geometry (m, in ``G``): each finger a box 22 mm wide (x), 8 mm thick (y), spanning
``z`` from -0.035 to +0.010 (fingertips 10 mm past the TCP); its inner face at ``y = +-w/2``
for an opening ``w`` in [0, 0.085]; the palm a 70 x 120 x 40 mm box behind the fingers
(``z`` from -0.075 to -0.035). All three are static (mass 0) bodies moved by teleporting:
the gripper never pushes anything; contacts are checked geometrically (see
:mod:`p2p_data.sim.attempt`). When unused it is parked far from the scene, out of every view.

The Pick2Place placing convention (paper, Sec. "Conversion between pick and place"): while
placing, the palm normal is along ``a_insert`` and the camera side faces up (world ``+Z``);
:func:`insertion_rotation` gives that orientation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from p2p_data.config import require
from p2p_data.geometry import make_transform
from p2p_data.sim.end_effector import PARK, EndEffector
from p2p_data.sim.world import SimEnv

MAX_OPENING = 0.085
FINGER_HALF = (0.011, 0.004, 0.0225)
FINGER_Z = -0.0125  # centre of the finger box along G's z
PALM_HALF = (0.035, 0.06, 0.02)
PALM_Z = -0.055


@dataclass(frozen=True)
class GripperConfig:
    """Grip strength of the virtual gripper."""

    grip_force: float = 60.0
    """Normal force of each finger (N)."""
    friction: float = 0.6
    """Pad friction coefficient; the grasp holds at most ``2 * friction * grip_force`` (N)."""

    def __post_init__(self) -> None:
        require(self.grip_force > 0, f"grip_force must be > 0 N, got {self.grip_force}")
        require(0 < self.friction <= 2, f"friction must be in (0, 2], got {self.friction}")

    @property
    def max_hold_force(self) -> float:
        return 2.0 * self.friction * self.grip_force


def insertion_rotation(a_insert: Sequence[float], up: Sequence[float] = (0.0, 0.0, 1.0),
                       fallback: Sequence[float] = (1.0, 0.0, 0.0)) -> np.ndarray:
    """``R_world_G`` (3x3) with ``z`` along ``a_insert`` and the camera side (``x``) up.

    ``x`` is ``up`` made orthogonal to ``a_insert``; when ``a_insert`` is within 1 degree of
    ``+-up`` that is undefined and ``fallback`` is used instead.
    """
    z = np.asarray(a_insert, dtype=float)
    norm = np.linalg.norm(z)
    if not norm > 1e-9:
        raise ValueError(f"a_insert must be a non-zero direction, got {a_insert}")
    z = z / norm
    x = np.asarray(up, dtype=float)
    if np.linalg.norm(_cross(x, z)) < _SIN_1DEG:
        x = np.asarray(fallback, dtype=float)
    x = x - np.dot(x, z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, _cross(z, x), z])


_SIN_1DEG = float(np.sin(np.radians(1.0)))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` of two 3-vectors, the same products and differences without its
    general-shape overhead (the shelf planner builds tens of thousands of gripper frames)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


class Gripper(EndEffector):
    """The gripper's three bodies in one env, and where they are."""

    name = "parallel-jaw"
    guarded_approach = False

    def __init__(self, env: SimEnv, config: GripperConfig | None = None,
                 bodies: tuple[int, int, int] | None = None) -> None:
        """Add the gripper's bodies to ``env``, or take over ``bodies`` (palm, +y finger,
        -y finger) already there, e.g. in a world rebuilt from a snapshot."""
        self.env = env
        self.config = config or GripperConfig()
        if bodies is None:
            grey = (0.25, 0.25, 0.28, 1.0)
            bodies = (env.add_box(PALM_HALF, PARK, rgba=grey),
                      env.add_box(FINGER_HALF, PARK, rgba=grey),
                      env.add_box(FINGER_HALF, PARK, rgba=grey))
        self.palm = bodies[0]
        self.fingers = (bodies[1], bodies[2])
        self.T_world_G = PARK.copy()
        self._inner = [MAX_OPENING / 2, MAX_OPENING / 2]  # inner faces' |y| of the +y, -y finger

    @property
    def opening(self) -> float:
        """Distance between the finger pads (m)."""
        return self._inner[0] + self._inner[1]

    @property
    def bodies(self) -> tuple[int, int, int]:
        return (self.palm, *self.fingers)

    @property
    def anchor(self) -> int:
        return self.palm

    @property
    def max_hold_force(self) -> float:
        return self.config.max_hold_force

    def open(self) -> None:
        self.move(self.T_world_G, MAX_OPENING)

    def park(self) -> None:
        """Move out of the scene with the jaws fully open: one teleport, not :meth:`open`'s
        at the current pose first (no physics runs between the two)."""
        self.move(PARK, MAX_OPENING)

    def grip(self, body: int) -> str | None:
        return None if self.close_on(body) is not None else "nothing between the jaws"

    def in_env(self, env: SimEnv) -> Gripper:
        return Gripper(env, self.config, bodies=self.bodies)

    def move(self, T_world_G: np.ndarray, opening: float | None = None) -> None:
        """Teleport the gripper to ``T_world_G`` with a jaw ``opening`` (m; default: keep)."""
        if opening is not None:
            if not 0.0 <= opening <= MAX_OPENING + 1e-9:
                raise ValueError(f"opening must be in [0, {MAX_OPENING}] m, got {opening}")
            self._inner = [float(opening) / 2, float(opening) / 2]
        T = np.asarray(T_world_G, dtype=float)
        self.T_world_G = T.copy()
        self.env.set_pose(self.palm, T @ make_transform(translation=(0.0, 0.0, PALM_Z)))
        self._place_fingers(T, self._inner)

    def finger_gap(self, body: int, finger: int) -> float:
        """Signed distance (m) from one finger to ``body`` (negative: penetrating); inf if
        farther than 5 cm."""
        return self.env.distance(self.fingers[finger], body, 0.05)

    def close_on(self, body: int, gap: float = 2e-4, tol: float = 2e-4) -> float | None:
        """Close the jaws at the current pose until both fingers are ``gap`` (m) from ``body``.

        Each finger stops on its own (the jaws are not coupled, as if the gripper could shift
        sideways), found by bisection on its position. Returns the resulting opening, or None
        if a finger reaches the middle without touching ``body`` (nothing between the jaws).
        """
        T = self.T_world_G
        y_stop = []
        for finger, sign in ((0, 1.0), (1, -1.0)):
            y = self._bisect_finger(body, finger, sign, T, gap, tol)
            if y is None:
                self.move(T, MAX_OPENING)
                return None
            y_stop.append(y)
        self._place_fingers(T, y_stop)
        return self.opening

    def _finger_at(self, finger: int, sign: float, y_inner: float, T: np.ndarray) -> None:
        y = sign * (y_inner + FINGER_HALF[1])
        self.env.set_pose(self.fingers[finger], T @ make_transform(translation=(0.0, y, FINGER_Z)))

    def _bisect_finger(self, body: int, finger: int, sign: float, T: np.ndarray, gap: float,
                       tol: float) -> float | None:
        lo, hi = 0.0, MAX_OPENING / 2  # inner-face distance from G's xz plane
        self._finger_at(finger, sign, lo, T)
        if self.finger_gap(body, finger) > gap:
            return None
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            self._finger_at(finger, sign, mid, T)
            if self.finger_gap(body, finger) > gap:
                hi = mid
            else:
                lo = mid
        self._finger_at(finger, sign, hi, T)
        return hi

    def _place_fingers(self, T: np.ndarray, y_inner: list[float]) -> None:
        for finger, sign in ((0, 1.0), (1, -1.0)):
            self._finger_at(finger, sign, y_inner[finger], T)
        self._inner = [float(y_inner[0]), float(y_inner[1])]
