"""The shelf's ground-truth planner: the ``oracle`` rung of Table II and its demonstrator.

From the true meshes and poses of a built scene (:mod:`p2p_data.tasks.shelf_scene`). The
placing convention (palm normal along ``a_insert``, camera side up,
:func:`p2p_data.sim.gripper.insertion_rotation`) makes the closing axis horizontal at the
place, so a grasp's placed rotation is stable only for grasps chosen for it: the planner
starts from the placement, as the paper's action space does (``R_pick = R_object0
R_place^-1 R_insert``). In this order:

1. **Rests**: the object's stable poses (``trimesh.poses.compute_stable_poses`` on its hull,
   centre of mass at the body frame's origin) of probability at least ``min_rest_probability``,
   each free to turn about the vertical.
2. **Contacts**: antipodal contact pairs on the object (its frame,
   :func:`p2p_data.sim.grasp_sampling.antipodal_pairs`).
3. **Directions**: :func:`planner_directions`, a fixed fan into the shelf (+y), level to
   ``max_angle_deg`` downwards, never upwards (moving up the object would come through the
   board it is placed on).
4. **Grasps for a placement**: for a rest whose closing axis of a pair lies within
   ``max_tilt_deg`` of horizontal (the rest tilted that little to make it exact), a direction
   and either sign of the axis, the turn about the vertical that puts the axis along the
   placing gripper's closing axis fixes the placed rotation ``R_place`` and the pick ``T_pick``
   (TCP ``tip_offset`` behind the contacts' midpoint, as the explorer's grasps). Kept when
   the placed object fits under the roof with ``roof_gap`` to spare and stands:
   its centre of mass ``min_support`` m inside the convex hull of its lowest hull vertices
   (within ``support_tol``; :func:`support_margin`); the pick does not approach from below
   and its open gripper touches nothing.
5. **Placements**: for pairs in random order, ``positions`` random spots over the target
   region's floor (where the object's bounding box fits, and the TCP at the place and the
   pre-place lies in the workspace), the object's lowest point ``clearance`` above the
   board. A spot is kept when the object's hull lies in the region, the object is ``gap``
   m clear of the clutter (``wall_gap`` of a fixed body: the board is ``clearance`` below)
   at the place pose and at every ``sweep_step`` of its insertion path (backed off
   ``backoff`` m along ``-a_insert``), and the gripper's TCP path lies in the workspace
   (the limited setting's ball). Collection stops at ``keep`` placements or ``max_pairs`` pairs.
6. **Ranking**: placements whose gripper (jaws at the object's width) also clears the scene at
   the place pose first (they pass the strict criterion too), then by the smaller of the
   object's clearance and its support margin, largest first.

:func:`has_placement` is scene generation's solvability check (a draw without a placement
in the limited workspace, and so in either, is drawn again). :func:`demonstrate` runs the
ranked placements in the simulator (each from the scene's snapshot) until one succeeds, at
most ``trials``: the ``oracle`` row of the results, and what shows that a scene can be
solved.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace

import numpy as np
import trimesh
from scipy.spatial import ConvexHull, QhullError

from p2p_data.config import require
from p2p_data.geometry import invert_transform, make_transform, transform_points
from p2p_data.sim.attempt import Attempt, Outcome, gripper_free, path_positions
from p2p_data.sim.grasp_sampling import antipodal_pairs
from p2p_data.sim.gripper import MAX_OPENING, insertion_rotation
from p2p_data.sim.workspace import Workspace
from p2p_data.tasks.base import run_attempt
from p2p_data.tasks.shelf_scene import ShelfScene

PLANNER_STREAM = 0x6F72636C
"""Second word of the planner's Generator seed (``(scene seed, PLANNER_STREAM)``)."""
UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class PlannerConfig:
    """The planner's budgets and tolerances (module docstring; m, degrees)."""

    contact_samples: int = 1024
    min_rest_probability: float = 0.02
    max_tilt_deg: float = 10.0
    tip_offset: float = 0.006
    max_angle_deg: float = 40.0
    clearance: float = 0.004
    roof_gap: float = 0.005
    support_tol: float = 0.003
    min_support: float = 0.006
    gap: float = 0.006
    """True clearance (m, :meth:`p2p_data.sim.world.SimEnv.distance`) from the clutter: the
    4 mm of pybullet's margin-grown distance that earlier versions asked for, both bodies
    being convex meshes."""
    wall_gap: float = 0.002
    """True clearance (m) from a fixed body (boxes: one margin, the object's, before)."""
    sweep_step: float = 0.01
    positions: int = 24
    max_pairs: int = 600
    keep: int = 12
    trials: int = 8

    def __post_init__(self) -> None:
        require(0.0 <= self.max_angle_deg < 90.0, "max_angle_deg must be in [0, 90)")
        require(0.0 <= self.max_tilt_deg < 90.0, "max_tilt_deg must be in [0, 90)")
        require(min(self.clearance, self.roof_gap, self.support_tol, self.min_support,
                    self.gap, self.wall_gap, self.tip_offset, self.min_rest_probability) >= 0.0,
                "planner tolerances must be >= 0")
        require(self.sweep_step > 0.0, "sweep_step must be > 0")
        require(min(self.contact_samples, self.positions, self.max_pairs, self.keep,
                    self.trials) >= 1, "planner budgets must be >= 1")


@dataclass(frozen=True, eq=False)
class PlannedPlacement:
    """A geometrically checked attempt: its attempt, the object's clearance from other bodies
    at the place pose (m, capped at 2 cm), its support margin (m), and whether the gripper
    clears the scene there too."""

    attempt: Attempt
    clearance: float
    support: float
    gripper_free: bool

    @property
    def rank_key(self) -> tuple[bool, float]:
        return (not self.gripper_free, -min(self.clearance, self.support))


def planner_directions(max_angle_deg: float = 40.0) -> np.ndarray:
    """(N, 3) unit insertion directions (world): azimuths -30..30 degrees about +y in steps
    of 15, tilted down 0..``max_angle_deg`` in steps of 10, within ``max_angle_deg`` of +y."""
    out = []
    for down in np.arange(0.0, max_angle_deg + 1e-9, 10.0):
        for az in np.arange(-30.0, 30.0 + 1e-9, 15.0):
            e, a = np.radians(down), np.radians(az)
            d = np.array([np.sin(a) * np.cos(e), np.cos(a) * np.cos(e), -np.sin(e)])
            if np.degrees(np.arccos(np.clip(d[1], -1.0, 1.0))) <= max_angle_deg + 1e-9:
                out.append(d)
    return np.array(out)


def support_margin(points: np.ndarray, tol: float) -> float:
    """How far (m) the origin's vertical projection lies inside the convex hull of the
    ``(N, 3)`` points (object frame turned to the world's axes, centre of mass at the origin)
    within ``tol`` of the lowest; negative outside, and -inf when they span no area."""
    base = points[points[:, 2] <= points[:, 2].min() + tol][:, :2]
    if len(base) < 3:
        return -np.inf
    try:
        hull = ConvexHull(base)
    except QhullError:  # collinear: a line or a point of support
        return -np.inf
    # equations: unit outward normal n and offset c, inside where n.x + c <= 0
    return float(-np.max(hull.equations[:, 2]))


def rest_rotations(mesh: trimesh.Trimesh, min_probability: float) -> list[np.ndarray]:
    """(3, 3) rotations (object to world axes) of the mesh's stable rests on a plane, most
    probable first (centre of mass at the frame's origin)."""
    hull = mesh.convex_hull
    key = hashlib.sha256(hull.vertices.tobytes() + hull.faces.tobytes()).digest()
    if key not in _STABLE_POSES:
        if len(_STABLE_POSES) >= 1024:
            _STABLE_POSES.clear()
        _STABLE_POSES[key] = trimesh.poses.compute_stable_poses(hull, center_mass=np.zeros(3))
    poses, prob = _STABLE_POSES[key]
    return [T[:3, :3].copy() for T, q in zip(poses, prob, strict=True) if q >= min_probability]


_STABLE_POSES: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
"""trimesh's stable poses by the hull's bytes (deterministic; a scene's draws and every
evaluation of its seed plan the same object again)."""


def level_axis(R_rest: np.ndarray, y_obj: np.ndarray, max_tilt_deg: float
               ) -> np.ndarray | None:
    """``R_rest`` tilted the least that makes the object-frame axis ``y_obj`` horizontal, or
    None when that takes more than ``max_tilt_deg``."""
    y = R_rest @ y_obj
    h = y - y[2] * UP
    if np.linalg.norm(h) < 1e-9 or abs(y[2]) > np.sin(np.radians(max_tilt_deg)):
        return None
    h /= np.linalg.norm(h)
    axis = np.cross(y, h)
    if np.linalg.norm(axis) < 1e-12:
        return R_rest
    angle = np.arcsin(min(1.0, np.linalg.norm(axis)))
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    K /= np.linalg.norm(axis)
    Q = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
    return Q @ R_rest


def placed_rotation(R_level: np.ndarray, y_obj: np.ndarray, a_insert: np.ndarray
                    ) -> np.ndarray:
    """``R_level`` turned about the vertical so that the object axis ``y_obj`` (horizontal
    under ``R_level``) lies along the placing gripper's closing axis for ``a_insert``."""
    y = R_level @ y_obj
    target = insertion_rotation(a_insert)[:, 1]
    yaw = np.arctan2(target[1], target[0]) - np.arctan2(y[1], y[0])
    c, s_ = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]]) @ R_level


def _opening(hull_in_G: np.ndarray) -> float:
    """A jaw opening (m) for the object held in the gripper frame: its extent along the
    closing axis ``y`` near the TCP, clipped to the gripper's."""
    near = hull_in_G[(np.abs(hull_in_G[:, 0]) < 0.012) & (np.abs(hull_in_G[:, 2]) < 0.02)]
    pts = near if len(near) >= 2 else hull_in_G
    return float(min(MAX_OPENING, np.ptp(pts[:, 1]) + 0.002))


class _Checker:
    """Geometric checks in the scene's own env (restored to its initial state): the object
    to place teleported, distances to every other body by pybullet."""

    def __init__(self, scene: ShelfScene, cfg: PlannerConfig, workspace: Workspace) -> None:
        self.scene, self.cfg, self.env, self.workspace = scene, cfg, scene.env, workspace
        self.env.client.restoreState(scene.saved)
        self.T_obj0 = self.env.pose(scene.target)
        self.others = [b for b in self.env.bodies()
                       if b != scene.target and b not in scene.gripper.bodies]
        self.clutter = list(scene.clutter)
        self.walls = [b for b in self.others if b not in self.clutter]

    def distance(self, body: int, reach: float, others: list[int] | None = None) -> float:
        """The body's true distance (m) to the nearest other body (:meth:`SimEnv.distance`),
        capped at ``reach``."""
        bodies = self.others if others is None else others
        return float(min([reach, *(self.env.distance(body, o, reach) for o in bodies)]))

    def _clear_at(self, T_world_obj: np.ndarray) -> float | None:
        """The object's distance (m, capped at 2 cm) to the clutter at ``T_world_obj``, or
        None when it is within ``gap`` of the clutter or ``wall_gap`` of a fixed body (the
        board it is placed on, 4 mm below, is one)."""
        cfg, obj = self.cfg, self.scene.target
        self.env.set_pose(obj, T_world_obj)
        if self.distance(obj, cfg.wall_gap, self.walls) < cfg.wall_gap:
            return None
        clear = self.distance(obj, 0.02, self.clutter)
        return None if clear < cfg.gap else clear

    def object_clear(self, T_world_obj: np.ndarray, a_insert: np.ndarray) -> float | None:
        """The object's clearance from the clutter (m) at ``T_world_obj``, or None when it
        or any pose of its insertion path comes too near another body (:meth:`_clear_at`)."""
        cfg, obj = self.cfg, self.scene.target
        try:
            clear = self._clear_at(T_world_obj)
            if clear is None:
                return None
            backoff = self.scene.config.attempt.backoff
            for s in np.arange(cfg.sweep_step, backoff + 1e-9, cfg.sweep_step):
                T = T_world_obj.copy()
                T[:3, 3] -= s * a_insert
                if self._clear_at(T) is None:
                    return None
            return clear
        finally:
            self.env.set_pose(obj, self.T_obj0)

    def gripper_free(self, T_world_G: np.ndarray, opening: float, with_object: bool) -> bool:
        """Whether the gripper at ``T_world_G`` touches no other body (nor the object to
        place, with ``with_object``: at the pick)."""
        ignore = () if with_object else (self.scene.target,)
        return gripper_free(self.env, self.scene.gripper, T_world_G, opening, ignore,
                            self.scene.config.attempt.contact_tol)

    def close(self) -> None:
        self.env.client.restoreState(self.scene.saved)


_Pair = tuple[np.ndarray, np.ndarray, np.ndarray, float]
"""(T_pick, a_insert, R_world_obj at the place, support margin)."""


def _grasp_for(R_place: np.ndarray, a: np.ndarray, mid: np.ndarray, T_obj0: np.ndarray,
               tip_offset: float) -> np.ndarray:
    """``T_pick`` (world) that holds the object by contacts around ``mid`` (object frame)
    and places it at rotation ``R_place`` along ``a`` (step 4)."""
    R_obj_G = R_place.T @ insertion_rotation(a)
    T_obj_G = make_transform(R_obj_G, mid - tip_offset * R_obj_G[:, 2])
    return T_obj0 @ T_obj_G


def _pairs(scene: ShelfScene, checker: _Checker, rng: np.random.Generator,
           cfg: PlannerConfig):
    """(grasp, direction) pairs that pass step 4, in random order, lazily."""
    mesh = scene.target_object.mesh
    hull = mesh.convex_hull.vertices
    mids, axes = antipodal_pairs(mesh, rng, cfg.contact_samples,
                                 friction=scene.gripper.config.friction)
    rests = rest_rotations(mesh, cfg.min_rest_probability)
    dirs = planner_directions(cfg.max_angle_deg)
    height = 2 * scene.region.half_extents[2]
    combos = [(r, k, d, sign) for r in range(len(rests)) for k in range(len(mids))
              for d in range(len(dirs)) for sign in (1.0, -1.0)]
    support: dict[tuple[int, int, float], tuple[np.ndarray, float] | None] = {}
    for i in rng.permutation(len(combos)):
        r, k, d, sign = combos[int(i)]
        key = (r, k, sign)
        if key not in support:
            R_level = level_axis(rests[r], sign * axes[k], cfg.max_tilt_deg)
            support[key] = None if R_level is None else (
                R_level, support_margin(hull @ R_level.T, cfg.support_tol))
        level = support[key]
        if level is None or level[1] < cfg.min_support:
            continue
        R_place = placed_rotation(level[0], sign * axes[k], dirs[d])
        if np.ptp((hull @ R_place.T)[:, 2]) + cfg.clearance + cfg.roof_gap > height:
            continue
        T_pick = _grasp_for(R_place, dirs[d], mids[k], checker.T_obj0, cfg.tip_offset)
        if T_pick[2, 2] > 0.0 or not checker.gripper_free(T_pick, MAX_OPENING, True):
            continue
        yield T_pick, dirs[d], R_place, level[1]


def plan(scene: ShelfScene, rng: np.random.Generator, cfg: PlannerConfig | None = None,
         workspace: Workspace | None = None) -> list[PlannedPlacement]:
    """The scene's geometrically checked placements, best first (module docstring), in
    ``workspace`` (default: the scene's setting's); empty when nothing fits."""
    cfg = cfg or PlannerConfig()
    checker = _Checker(scene, cfg, workspace or scene.workspace)
    found: list[PlannedPlacement] = []
    try:
        for n, pair in enumerate(_pairs(scene, checker, rng, cfg)):
            found += _placements(scene, checker, pair, rng, cfg)
            if len(found) >= cfg.keep or n + 1 >= cfg.max_pairs:
                break
    finally:
        checker.close()
    return sorted(found, key=lambda p: p.rank_key)


def _spots(scene: ShelfScene, checker: _Checker, pair: _Pair, rng: np.random.Generator,
           cfg: PlannerConfig) -> np.ndarray:
    """(M, 3) object positions for the pair, M <= ``positions``: drawn uniformly where the
    object's bounding box lies on the region's floor, the lowest point ``clearance`` above
    the board, and the TCP at the place and at the pre-place inside the workspace (8 draws
    for each one kept). Those whose TCP is inside the limited workspace's ball come first,
    in any workspace: a pair's spots in the ball are then among its spots in the fully
    accessible workspace, so a scene with a placement in the ball (generation's check) has
    one in either setting."""
    T_pick, a, R, _ = pair
    v = scene.target_object.mesh.convex_hull.vertices @ R.T
    centre, half = scene.region.T_world_box[:3, 3], scene.region.half_extents
    lo = centre[:2] - half[:2] - v[:, :2].min(axis=0)
    hi = centre[:2] + half[:2] - v[:, :2].max(axis=0)
    if np.any(hi < lo):
        return np.zeros((0, 3))
    xy = rng.uniform(lo, hi, size=(8 * cfg.positions, 2))
    pos = np.column_stack([xy, np.full(len(xy), scene.board_top + cfg.clearance
                                       - v[:, 2].min())])
    tcp = pos + R @ (invert_transform(checker.T_obj0) @ T_pick)[:3, 3]  # T_place's TCP
    back = tcp - scene.config.attempt.backoff * a
    ball = Workspace(limited=True)
    order = np.argsort(~(ball.contains(tcp) & ball.contains(back)), kind="stable")
    pos, tcp, back = pos[order], tcp[order], back[order]
    ok = checker.workspace.contains(tcp) & checker.workspace.contains(back)
    return pos[ok][:cfg.positions]


def _placements(scene: ShelfScene, checker: _Checker, pair: _Pair, rng: np.random.Generator,
                cfg: PlannerConfig) -> list[PlannedPlacement]:
    """The first of the pair's spots (:func:`_spots`) that passes step 5, as a list."""
    T_pick, a, R, margin = pair
    hull = scene.target_object.mesh.convex_hull.vertices
    T_G_obj = invert_transform(T_pick) @ checker.T_obj0
    for p in _spots(scene, checker, pair, rng, cfg):
        T_obj = make_transform(R, p)
        checked = _checked(checker, Attempt(T_pick, a, T_obj @ invert_transform(T_G_obj)),
                           T_obj, hull, margin)
        if checked is not None:
            return [checked]
    return []


def _checked(checker: _Checker, attempt: Attempt, T_obj: np.ndarray, hull: np.ndarray,
             support: float, region_margin: float = 0.0) -> PlannedPlacement | None:
    """Step 5's checks of one attempt whose object lies at ``T_obj`` (its ``hull``
    vertices, object frame): the hull in the region (shrunk by ``region_margin`` m), the
    TCP's path in the workspace, the object clear along its insertion path; the check with
    the gripper's clearance at the place, or None where one fails."""
    scene = checker.scene
    if not scene.region.contains(transform_points(T_obj, hull), region_margin).all():
        return None
    if not checker.workspace.contains(path_positions(attempt, scene.config.attempt)).all():
        return None
    clear = checker.object_clear(T_obj, attempt.a_insert)
    if clear is None:
        return None
    opening = _opening(transform_points(invert_transform(attempt.T_pick) @ checker.T_obj0,
                                        hull))
    return PlannedPlacement(attempt, clear, support,
                            checker.gripper_free(attempt.T_place, opening, False))


def planner_rng(scene: ShelfScene) -> np.random.Generator:
    """The planner's Generator for a scene: from its seed and draw (``resamples``), the same
    for generation's check and the demonstrator, whose first placement is then the one the
    check found."""
    return np.random.default_rng((scene.seed, PLANNER_STREAM, scene.resamples))


def demonstrate(scene: ShelfScene, cfg: PlannerConfig | None = None
                ) -> tuple[Attempt | None, list[Outcome]]:
    """The first of the planned placements (best first, at most ``trials``) that succeeds
    in the simulator, or the best one when none does (None when there is none), and the
    outcomes of those run. Deterministic: the planner's Generator is seeded from the scene."""
    cfg = cfg or PlannerConfig()
    planned = plan(scene, planner_rng(scene), cfg)
    outcomes: list[Outcome] = []
    for p in planned[:cfg.trials]:
        outcomes.append(run_attempt(scene, p.attempt))
        if outcomes[-1].reward == 1:
            return p.attempt, outcomes
    return (planned[0].attempt if planned else None), outcomes


def has_placement(scene: ShelfScene, cfg: PlannerConfig | None = None) -> bool:
    """Whether the planner finds a placement in the limited workspace, and so in the fully
    accessible one too (geometry only, nothing simulated): the solvability check of scene
    generation, the same for both settings (their scenes are one). Its Generator is
    :func:`planner_rng`'s, so the check is deterministic and the demonstrator of either
    setting finds at least the placement it found."""
    cfg = cfg or PlannerConfig()
    return bool(plan(scene, planner_rng(scene), replace(cfg, keep=1),
                     Workspace(limited=True)))


MAX_DROP = 0.02
"""Metres above the board the true object's lowest point may be at a judged placement
(:func:`judge`): released higher, it falls and may roll."""


def judge(scene: ShelfScene, attempts: list[Attempt], cfg: PlannerConfig | None = None
          ) -> list[tuple[int, PlannedPlacement]]:
    """Ground truth's check of proposed attempts (the ``oracle-choice`` rung): each
    attempt's true object at its place pose, held as it was picked (``T_place T_pick^-1
    T_object0``), must pass step 5's checks (its hull in the region, the TCP's path in the
    scene's workspace, ``gap`` clear of the clutter along its insertion path and ``wall_gap``
    of fixed bodies) and stand as released: its lowest point at most :data:`MAX_DROP` above
    the board and its centre of mass ``min_support`` inside its base
    (:func:`support_margin`). Returns ``(index into attempts, check)`` of those that pass,
    ranked as the planner ranks its own (:attr:`PlannedPlacement.rank_key`)."""
    cfg = cfg or PlannerConfig()
    checker = _Checker(scene, cfg, scene.workspace)
    hull = scene.target_object.mesh.convex_hull.vertices
    passed = []
    try:
        for i, att in enumerate(attempts):
            T_obj = att.T_place @ invert_transform(att.T_pick) @ checker.T_obj0
            if transform_points(T_obj, hull)[:, 2].min() > scene.board_top + MAX_DROP:
                continue
            support = support_margin(hull @ T_obj[:3, :3].T, cfg.support_tol)
            if support < cfg.min_support:
                continue
            checked = _checked(checker, att, T_obj, hull, support, -scene.config.region_tol)
            if checked is not None:
                passed.append((i, checked))
    finally:
        checker.close()
    return sorted(passed, key=lambda ip: ip[1].rank_key)


def choose_among(scene: ShelfScene, attempts: list[Attempt], cfg: PlannerConfig | None = None
                 ) -> tuple[int | None, list[Outcome]]:
    """Ground truth's choice among proposed attempts: of those :func:`judge` passes, best
    first and at most ``trials``, the first that succeeds in the simulator (each from the
    scene's snapshot), else the best judged one; None when none passes. Returns the chosen
    index into ``attempts`` and the outcomes of those run."""
    cfg = cfg or PlannerConfig()
    judged = judge(scene, attempts, cfg)
    outcomes: list[Outcome] = []
    for i, p in judged[:cfg.trials]:
        outcomes.append(run_attempt(scene, p.attempt))
        if outcomes[-1].reward == 1:
            return i, outcomes
    return (judged[0][0] if judged else None), outcomes
