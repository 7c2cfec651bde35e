"""Executing one pick-and-place attempt with a virtual end effector.

An attempt is ``(T_pick, a_insert, T_place)``: gripper poses ``T_world_G`` (4x4, m) when
grasping and when releasing, and the unit insertion direction (world). Execution, in order:

1. **Reach**: every TCP position on the path below must lie in the workspace, else
   ``unreachable`` (nothing moves).
2. **Approach** along the tool's ``+z`` from ``approach`` m back to ``T_pick``, jaws open;
   any contact deeper than ``contact_tol`` gives ``grasp_failed``. A guarded approach (the
   suction cup) instead stops where the cup first touches the object, at most ``reach_past``
   m beyond ``T_pick`` (``grasp_failed`` if it touches nothing); contact with anything else
   fails the grasp.
3. **Grip** (:meth:`p2p_data.sim.end_effector.EndEffector.grip`): the fingers close onto the
   object, or the cup seals on it; nothing between the jaws, or no seal, gives
   ``grasp_failed``.
4. **Lift** ``lift`` m straight up with physics running: the object hangs on a fixed
   constraint limited to the end effector's hold force (fingers: friction; cup: suction);
   if it slips more than ``slip_tol`` m or ``slip_angle_deg`` relative to the end
   effector, ``grasp_failed``. A gripper contact on the way
   up gives ``collision``.
5. **Pre-place**: the gripper (holding the object rigidly) goes to ``T_place`` backed off
   ``backoff`` m along ``-a_insert``.
6. **Insert**: straight to ``T_place`` in steps of at most ``step`` m, checking gripper and
   object against every other body. On contact: ``on_contact="fail"`` ends the attempt with
   ``collision``; ``"stop"`` (a guarded move) releases the object where it stopped.
7. **Release and retract**: the jaws open fully and the gripper backs off along
   ``-a_insert`` (a gripper contact gives ``collision`` under ``"fail"``), then leaves.
8. **Settle**: physics runs until everything is at rest or ``settle_steps`` pass.

The gripper's own contacts from the lift on (steps 4-7) end the attempt with ``collision``
unless ``gripper_contact="record"``: a virtual gripper (the paper's, on the shelf), whose
contacts are only recorded (:attr:`Execution.gripper_contact`, the first one) while the held
object's still count; its approach and grip (steps 2-3) are checked as a real gripper's.

Task-specific scoring (target region, pose tolerances) happens in each task module on the
returned :class:`Execution`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from p2p_data.config import require
from p2p_data.geometry import invert_transform, rotation_angle_deg
from p2p_data.sim.end_effector import EndEffector
from p2p_data.sim.gripper import MAX_OPENING
from p2p_data.sim.workspace import Workspace
from p2p_data.sim.world import SimEnv, pybullet
from p2p_data.store.schema import REASONS


@dataclass(frozen=True, eq=False)
class Attempt:
    """One pick-and-place action. ``T_pick``, ``T_place``: (4, 4) ``T_world_G`` (m);
    ``a_insert``: (3,) unit direction (world)."""

    T_pick: np.ndarray
    a_insert: np.ndarray
    T_place: np.ndarray

    def __post_init__(self) -> None:
        for name in ("T_pick", "T_place"):
            T = np.asarray(getattr(self, name), dtype=float)
            if T.shape != (4, 4) or not np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3),
                                                      atol=1e-6):
                raise ValueError(f"{name} must be a 4x4 rigid transform")
            object.__setattr__(self, name, T)
        a = np.asarray(self.a_insert, dtype=float).reshape(3)
        if not np.isclose(np.linalg.norm(a), 1.0, atol=1e-6):
            raise ValueError(f"a_insert must be a unit vector, got {a} (norm {np.linalg.norm(a)})")
        object.__setattr__(self, "a_insert", a)

    def to_dict(self) -> dict[str, list]:
        return {"T_pick": self.T_pick.tolist(), "a_insert": self.a_insert.tolist(),
                "T_place": self.T_place.tolist()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Attempt:
        return cls(np.array(d["T_pick"]), np.array(d["a_insert"]), np.array(d["T_place"]))


@dataclass(frozen=True)
class Outcome:
    """Reward 1 or 0, why, and the measurements behind it."""

    reward: int
    reason: str
    details: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.reason not in REASONS:
            raise ValueError(f"unknown outcome reason {self.reason!r}; one of {REASONS}")
        if self.reward != int(self.reason == "success"):
            raise ValueError(f"reward {self.reward} does not match reason {self.reason!r}")

    @classmethod
    def fail(cls, reason: str, **details: Any) -> Outcome:
        return cls(0, reason, details)


@dataclass(frozen=True)
class AttemptConfig:
    """How an attempt is executed (m, steps)."""

    approach: float = 0.10
    lift: float = 0.10
    backoff: float = 0.15
    step: float = 0.004
    contact_tol: float = 0.001
    """Penetration allowed before two bodies count as colliding (m)."""
    reach_past: float = 0.015
    """How far (m) a guarded approach may go beyond ``T_pick`` to touch the object."""
    lift_steps: int = 120
    slip_tol: float = 0.005
    slip_angle_deg: float = 5.0
    settle_steps: int = 960
    on_contact: Literal["fail", "stop"] = "fail"
    gripper_contact: Literal["fail", "record"] = "fail"
    """What a gripper contact from the lift on does (module docstring): ``fail`` as any
    contact, ``record`` (a virtual gripper) only noted in the execution."""

    def __post_init__(self) -> None:
        require(min(self.approach, self.lift, self.backoff) >= 0, "distances must be >= 0")
        require(0 < self.step <= 0.02, f"step must be in (0, 0.02] m, got {self.step}")
        require(self.contact_tol >= 0 and self.reach_past >= 0,
                "contact_tol and reach_past must be >= 0")
        require(self.lift_steps >= 1 and self.settle_steps >= 24, "too few physics steps")
        require(self.on_contact in ("fail", "stop"), "on_contact must be 'fail' or 'stop'")
        require(self.gripper_contact in ("fail", "record"), "gripper_contact must be 'fail' "
                "or 'record'")


@dataclass(frozen=True, eq=False)
class Execution:
    """What happened. ``failure`` is a reason or None if the object was released;
    ``T_release`` (4, 4) object pose at release; ``settled`` whether all came to rest."""

    failure: str | None
    detail: str = ""
    T_release: np.ndarray | None = None
    settled: bool = False
    stopped_early: float = 0.0
    """Distance (m) short of ``T_place`` where a guarded insertion stopped."""
    gripper_contact: str = ""
    """The first contact of a virtual gripper (``gripper_contact="record"``) with the scene
    from the lift on, described; empty when it touched nothing."""


def _line(T_end: np.ndarray, direction: np.ndarray, length: float, step: float
          ) -> list[np.ndarray]:
    """Poses from ``T_end`` backed off ``length`` along ``-direction`` to ``T_end``."""
    n = max(1, int(np.ceil(length / step)))
    out = []
    for s in np.linspace(length, 0.0, n + 1):
        T = T_end.copy()
        T[:3, 3] -= s * direction
        out.append(T)
    return out


def first_contact(env: SimEnv, movers: tuple[int, ...], others: list[int], tol: float
                  ) -> tuple[int, int, float] | None:
    """The first (mover, other, penetration m) deeper than ``tol`` (m), or None: the true
    penetration, pybullet's collision margins added back (:meth:`SimEnv.distance`)."""
    for a in movers:
        for b in others:
            depth = -env.distance(a, b, 0.0)
            if depth > tol:
                return a, b, depth
    return None


class _Run:
    """State of one execution: env, gripper, held object, constraint."""

    def __init__(self, env: SimEnv, gripper: EndEffector, obj: int, cfg: AttemptConfig
                 ) -> None:
        self.env, self.gripper, self.obj, self.cfg = env, gripper, obj, cfg
        self.others = [b for b in env.bodies() if b not in (*gripper.bodies, obj)]
        self.constraint: int | None = None
        self.T_G_obj: np.ndarray | None = None
        self.touched = ""
        """The first contact a virtual gripper recorded (:attr:`Execution.gripper_contact`)."""

    def gripper_contact(self, exclude_object: bool = False) -> tuple[int, int, float] | None:
        others = self.others if exclude_object else [*self.others, self.obj]
        return first_contact(self.env, self.gripper.bodies, others, self.cfg.contact_tol)

    def gripper_hit(self, where: str, exclude_object: bool = True
                    ) -> tuple[int, int, float] | None:
        """The gripper's contact with the scene that counts (module docstring): a real
        gripper's; a virtual one's is recorded (the first, ``where`` it happened) and None
        returned."""
        hit = self.gripper_contact(exclude_object)
        if hit is None or self.cfg.gripper_contact == "fail":
            return hit
        if not self.touched:
            self.touched = f"gripper touches body {hit[1]} {where} ({hit[2]:.4f} m)"
        return None

    def carry(self, T_world_G: np.ndarray, where: str) -> tuple[int, int, float] | None:
        """Move gripper and held object rigidly; return a contact with the rest that
        counts, if any (the object's first)."""
        self.gripper.move(T_world_G)
        self.env.set_pose(self.obj, T_world_G @ self.T_G_obj)
        hit = first_contact(self.env, (self.obj,), self.others, self.cfg.contact_tol)
        return hit or self.gripper_hit(where)

    def grasp(self) -> None:
        c = self.env.client
        for b in self.gripper.bodies:
            c.setCollisionFilterPair(b, self.obj, -1, -1, 0)
        pos_g, quat_g = c.getBasePositionAndOrientation(self.gripper.anchor)
        pos_o, quat_o = c.getBasePositionAndOrientation(self.obj)
        inv = c.invertTransform(pos_g, quat_g)
        rel_p, rel_q = c.multiplyTransforms(inv[0], inv[1], pos_o, quat_o)
        self.constraint = c.createConstraint(self.gripper.anchor, -1, self.obj, -1,
                                             pybullet.JOINT_FIXED, [0, 0, 0], rel_p,
                                             [0, 0, 0], rel_q, [0, 0, 0, 1])
        c.changeConstraint(self.constraint, maxForce=self.gripper.max_hold_force)

    def release(self) -> None:
        c = self.env.client
        if self.constraint is not None:
            c.removeConstraint(self.constraint)
            self.constraint = None
        self.env.set_pose(self.obj, self.env.pose(self.obj))  # zero its velocity
        self.gripper.open()

    def restore_filters(self) -> None:
        for b in self.gripper.bodies:
            self.env.client.setCollisionFilterPair(b, self.obj, -1, -1, 1)


def gripper_free(env: SimEnv, gripper: EndEffector, T_world_G: np.ndarray, opening: float,
                 ignore: tuple[int, ...], tol: float) -> bool:
    """Whether the end effector at ``T_world_G`` (with jaw ``opening`` m, where it has jaws)
    touches no body but those in ``ignore`` deeper than ``tol`` (m); it is parked
    afterwards."""
    others = [b for b in env.bodies() if b not in (*gripper.bodies, *ignore)]
    gripper.move(T_world_G, opening)
    free = first_contact(env, gripper.bodies, others, tol) is None
    gripper.park()
    return free


def path_positions(attempt: Attempt, cfg: AttemptConfig) -> np.ndarray:
    """(N, 3) every TCP position the attempt visits (m, world)."""
    up = np.array([0.0, 0.0, 1.0])
    T_lift = attempt.T_pick.copy()
    T_lift[:3, 3] += cfg.lift * up
    poses = (_line(attempt.T_pick, attempt.T_pick[:3, 2], cfg.approach, cfg.step)
             + _line(T_lift, up, cfg.lift, cfg.step)
             + _line(attempt.T_place, attempt.a_insert, cfg.backoff, cfg.step))
    return np.array([T[:3, 3] for T in poses])


def execute(env: SimEnv, gripper: EndEffector, obj: int, attempt: Attempt, cfg: AttemptConfig,
            workspace: Workspace) -> Execution:
    """Run ``attempt`` on body ``obj`` (see the module docstring); the gripper is parked
    afterwards and every collision filter restored."""
    run = _Run(env, gripper, obj, cfg)
    try:
        return _execute(run, attempt, workspace)
    finally:
        if run.constraint is not None:
            env.client.removeConstraint(run.constraint)
        run.restore_filters()
        gripper.park()


def _execute(run: _Run, attempt: Attempt, workspace: Workspace) -> Execution:
    outside = ~workspace.contains(path_positions(attempt, run.cfg))
    if outside.any():
        return Execution("unreachable", f"{int(outside.sum())} path poses outside the workspace")
    failure = _pick(run, attempt.T_pick)
    if failure:
        return failure
    return _place(run, attempt)


def _pick(run: _Run, T_pick: np.ndarray) -> Execution | None:
    """Approach, grip and lift; a failed Execution, or None with the object held."""
    cfg, gripper = run.cfg, run.gripper
    if gripper.guarded_approach:
        T_grip = _touch(run, T_pick)
        if isinstance(T_grip, Execution):
            return T_grip
    else:
        T_grip = T_pick
        for T in _line(T_pick, T_pick[:3, 2], cfg.approach, cfg.step):
            gripper.move(T, MAX_OPENING)
            hit = run.gripper_contact()
            if hit:
                return Execution("grasp_failed", f"approach hits body {hit[1]} ({hit[2]:.4f} m)")
    why = gripper.grip(run.obj)
    if why:
        return Execution("grasp_failed", why)
    return _lift(run, T_grip)


def _touch(run: _Run, T_pick: np.ndarray, touching: float = 5e-4) -> np.ndarray | Execution:
    """A guarded approach along ``T_pick``'s ``+z``: the pose where the end effector comes
    within ``touching`` m of the object, or a failed Execution."""
    cfg, gripper, env = run.cfg, run.gripper, run.env
    z = T_pick[:3, 2]
    T = T_pick.copy()
    T[:3, 3] -= cfg.approach * z
    left = cfg.approach + cfg.reach_past
    while True:
        gripper.move(T)
        hit = run.gripper_contact(exclude_object=True)
        if hit:
            return Execution("grasp_failed", f"approach hits body {hit[1]} ({hit[2]:.4f} m)")
        gap = min(env.distance(b, run.obj, cfg.step + 0.001) for b in gripper.bodies)
        if gap <= touching:
            return T
        if left <= 0:
            return Execution("grasp_failed", f"the approach touches nothing within "
                             f"{cfg.reach_past * 1000:.0f} mm past T_pick")
        advance = min(cfg.step, left, max(gap - touching / 2, 1e-4))
        T = T.copy()
        T[:3, 3] += advance * z
        left -= advance


def pick_and_lift(env: SimEnv, gripper: EndEffector, obj: int, T_pick: np.ndarray,
                  cfg: AttemptConfig) -> Execution:
    """Only the picking part of an attempt: approach, close, lift by ``cfg.lift`` and check
    for slip. ``failure`` None means the object was lifted and held; the gripper then
    releases it and is parked."""
    run = _Run(env, gripper, obj, cfg)
    try:
        return _pick(run, T_pick) or Execution(None, "lifted")
    finally:
        if run.constraint is not None:
            env.client.removeConstraint(run.constraint)
        run.restore_filters()
        gripper.park()


def _lift(run: _Run, T_grip: np.ndarray) -> Execution | None:
    cfg, env, gripper = run.cfg, run.env, run.gripper
    T_G_obj0 = invert_transform(gripper.T_world_G) @ env.pose(run.obj)
    run.grasp()
    for i in range(1, cfg.lift_steps + 1):
        T = T_grip.copy()
        T[2, 3] += cfg.lift * i / cfg.lift_steps
        gripper.move(T)
        env.step()
        hit = run.gripper_hit("while lifting")
        if hit:
            return Execution("collision", f"gripper hits body {hit[1]} while lifting")
    env.step(24)
    T_G_obj = invert_transform(gripper.T_world_G) @ env.pose(run.obj)
    slip = float(np.linalg.norm(T_G_obj[:3, 3] - T_G_obj0[:3, 3]))
    turn = rotation_angle_deg(T_G_obj[:3, :3], T_G_obj0[:3, :3])
    if slip > cfg.slip_tol or turn > cfg.slip_angle_deg:
        return Execution("grasp_failed", f"object slipped {slip:.4f} m, {turn:.1f} deg")
    run.T_G_obj = T_G_obj
    return None


def _place(run: _Run, attempt: Attempt) -> Execution:
    cfg, env, gripper = run.cfg, run.env, run.gripper
    path = _line(attempt.T_place, attempt.a_insert, cfg.backoff, cfg.step)
    reached = path[0]
    stopped = 0.0
    for k, T in enumerate(path):
        depth_in = float(np.linalg.norm(T[:3, 3] - path[0][:3, 3]))
        where = "at pre-place" if k == 0 else f"{depth_in:.3f} m into the insertion"
        hit = run.carry(T, where)
        if hit is None:
            reached = T
            continue
        if cfg.on_contact == "fail" or k == 0:
            return Execution("collision", f"body {hit[0]} hits body {hit[1]} {where} "
                             f"({hit[2]:.4f} m)")
        run.carry(reached, where)
        stopped = float(np.linalg.norm(attempt.T_place[:3, 3] - reached[:3, 3]))
        break
    T_release = env.pose(run.obj)
    run.release()
    for T in reversed(_line(reached, attempt.a_insert, cfg.backoff, cfg.step)):
        gripper.move(T)
        hit = run.gripper_hit("while retracting", exclude_object=cfg.on_contact == "stop")
        if hit and cfg.on_contact == "fail":
            return Execution("collision", f"gripper hits body {hit[1]} while retracting")
    run.restore_filters()
    gripper.park()
    settled = env.settle(max_steps=cfg.settle_steps) is not None
    return Execution(None, "", T_release, settled, stopped, run.touched)


def pose_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """Position (m) and rotation (degrees) difference between two poses."""
    return (float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3])),
            rotation_angle_deg(T_a[:3, :3], T_b[:3, :3]))


def place_pose_for(T_world_obj_place: np.ndarray, T_pick: np.ndarray, T_world_obj0: np.ndarray
                   ) -> np.ndarray:
    """``T_place`` (gripper) that puts the object at ``T_world_obj_place`` for grasp
    ``T_pick`` of an object at ``T_world_obj0``."""
    return T_world_obj_place @ invert_transform(T_world_obj0) @ T_pick

