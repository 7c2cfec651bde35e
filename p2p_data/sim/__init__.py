"""The simulator layer: one pybullet world, the end effectors, cameras, attempts.

``world`` (:class:`SimEnv`, snapshots), ``end_effector`` (the interface and tool frame every
end effector shares), ``gripper`` (the parallel-jaw gripper), ``suction`` (the suction cup),
``captures`` (the 24 views), ``object_view`` (the wrist view of the object),
``state`` (ground-truth body records), ``workspace`` (the limited-workspace ball),
``attempt`` (executing one pick-and-place attempt), ``grasp_sampling`` (antipodal grasps on
a known mesh) and ``primitives`` (a scene of random primitives for renderer benchmarks).
"""

from p2p_data.errors import UserError
from p2p_data.sim.attempt import Attempt, AttemptConfig, Outcome, execute
from p2p_data.sim.captures import CaptureConfig, CaptureSet, capture
from p2p_data.sim.end_effector import EndEffector
from p2p_data.sim.gripper import Gripper, GripperConfig
from p2p_data.sim.suction import Suction, SuctionConfig
from p2p_data.sim.workspace import Workspace
from p2p_data.sim.world import SimConfig, SimEnv, Snapshot

END_EFFECTORS: dict[str, type[EndEffector]] = {e.name: e for e in (Gripper, Suction)}
"""Every end effector kind by name."""

__all__ = ["END_EFFECTORS", "Attempt", "AttemptConfig", "CaptureConfig", "CaptureSet",
           "EndEffector", "Gripper", "GripperConfig", "Outcome", "SimConfig", "SimEnv",
           "Snapshot", "Suction", "SuctionConfig", "Workspace", "capture", "check_end_effector",
           "execute", "make_end_effector"]


def check_end_effector(name: str) -> None:
    """A one-line error naming the known end effectors when ``name`` is not one."""
    if name not in END_EFFECTORS:
        raise UserError(f"unknown end effector {name!r}; one of {', '.join(END_EFFECTORS)}")


def make_end_effector(name: str, env: SimEnv) -> EndEffector:
    """A new end effector of kind ``name`` in ``env``, parked."""
    check_end_effector(name)
    return END_EFFECTORS[name](env)
