"""The simulator layer: one pybullet world, the virtual gripper, cameras, attempts.

``world`` (:class:`SimEnv`, snapshots), ``gripper`` (the parallel-jaw gripper and its
frame), ``captures`` (the 24 views), ``object_view`` (the wrist view of the object),
``state`` (ground-truth body records), ``workspace`` (the limited-workspace ball),
``attempt`` (executing one pick-and-place attempt), ``grasp_sampling`` (antipodal grasps on
a known mesh) and ``primitives`` (a scene of random primitives for renderer benchmarks).
"""

from p2p_data.sim.attempt import Attempt, AttemptConfig, Outcome, execute
from p2p_data.sim.captures import CaptureConfig, CaptureSet, capture
from p2p_data.sim.gripper import Gripper, GripperConfig
from p2p_data.sim.workspace import Workspace
from p2p_data.sim.world import SimConfig, SimEnv, Snapshot

__all__ = ["Attempt", "AttemptConfig", "CaptureConfig", "CaptureSet", "Gripper",
           "GripperConfig", "Outcome", "SimConfig", "SimEnv", "Snapshot", "Workspace",
           "capture", "execute"]
