"""Ground-truth scene state: every body's id, kind, name, pose and size.

This is what the GT-State baseline sees. Poses are body frames (:mod:`p2p_data.sim.world`) in the
world frame, positions in metres, quaternions xyzw. ``half_extents`` is the half size (m) of
the body's axis-aligned bounding box in its own frame, and ``centre`` that box's centre in the
body frame, so ``T_world_body @ [centre +- half_extents]`` bounds the body.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from p2p_data.geometry import matrix_to_pose
from p2p_data.sim.world import SimEnv


@dataclass(frozen=True)
class BodyRecord:
    """One body's ground truth."""

    body: int
    kind: str
    """``floor``, ``table``, ``shelf``, ``object`` (clutter), ``target_object`` (the one to
    place), ``block`` or ``fixture``."""
    name: str
    position: tuple[float, float, float]
    quat_xyzw: tuple[float, float, float, float]
    half_extents: tuple[float, float, float]
    centre: tuple[float, float, float]

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def record(env: SimEnv, body: int, kind: str, name: str, bounds: np.ndarray) -> BodyRecord:
    """The record of ``body`` now; ``bounds`` (2, 3) its body-frame AABB (m)."""
    pos, quat = matrix_to_pose(env.pose(body))
    lo, hi = np.asarray(bounds, dtype=float)
    return BodyRecord(body, kind, name, tuple(pos.tolist()), tuple(quat.tolist()),
                      tuple(((hi - lo) / 2).tolist()), tuple(((hi + lo) / 2).tolist()))
