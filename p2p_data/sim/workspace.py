"""Where the virtual gripper may go: everywhere, or a ball (the paper's limited workspace).

The paper's limited setting restricts the gripper to a ball centred at (0.2, -0.4, 0.5) m with
radius 0.5 m (world frame of :mod:`p2p_data.tasks.shelf_scene`). A pose is inside when the
gripper's
TCP (the origin of its frame, :mod:`p2p_data.sim.gripper`) is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from p2p_data.config import require

PAPER_BALL_CENTRE = (0.2, -0.4, 0.5)
PAPER_BALL_RADIUS = 0.5


@dataclass(frozen=True)
class Workspace:
    """``limited=False``: unrestricted. ``limited=True``: the ball ``centre``, ``radius`` (m)."""

    limited: bool = False
    centre: tuple[float, float, float] = PAPER_BALL_CENTRE
    radius: float = PAPER_BALL_RADIUS

    def __post_init__(self) -> None:
        require(len(self.centre) == 3, f"workspace centre needs 3 coordinates, got {self.centre}")
        require(self.radius > 0, f"workspace radius must be > 0 m, got {self.radius}")

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: which of the (N, 3) points (m, world) the gripper may reach."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        if not self.limited:
            return np.ones(len(p), dtype=bool)
        return np.linalg.norm(p - np.asarray(self.centre), axis=1) <= self.radius
