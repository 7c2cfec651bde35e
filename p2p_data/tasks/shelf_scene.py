"""Scenes of task ``shelf``: place an object into the cluttered higher section of a shelf.

Table II of the paper: trial and error with a sparse reward, fully accessible or limited
workspace.

World frame
    The floor is z = 0. The shelf (:mod:`p2p_data.assets.shelf`) stands centred on x = 0 with its
    open front in the plane y = 0, facing -y (``T_world_shelf`` = translation (0, depth/2,
    0)); its higher level's board top is 0.45-0.55 m above the floor. The object to place
    starts on a side table (top at z = 0.30 m, centre (0.45, -0.55)) in front of the shelf's
    right half. The paper's limited workspace, a ball at (0.2, -0.4, 0.5) m of radius 0.5 m
    (:mod:`p2p_data.sim.workspace`), holds the table and the front of the shelf's right part
    only: from the ball's centre the shelf front is 0.4 m away.

Randomizations (from the episode's Generator, in this order)
    * the shelf: :func:`p2p_data.assets.shelf.sample_shelf`;
    * the object to place: uniform from the first ``pool`` items of the split's set
      (train seeds: ``synthetic`` train items; test seeds: ``ycb-like`` test items, or with
      ``test_set="ycb"`` the objects of a YCB folder that can serve, :func:`object_pool`),
      colour
      RGB U[0.2, 1] each, orientation uniform on SO(3), x U[0.38, 0.52] m, y U[-0.62, -0.48]
      m, dropped 5 mm above the table and settled;
    * clutter: N objects, N uniform in [5, 7] (train) or [5, 9] (test), each uniform from the
      same pool (an item may repeat, never the one to place); each gets a colour, an
      orientation uniform on SO(3) (redrawn up to 10 times until it fits under the roof with
      1 cm to spare), a position uniform over the higher level's floor where its bounding box
      fits (redrawn up to 10 times until it is 2 mm clear of everything), is dropped 5 mm
      above the board and settled before the next;
    * a scene where an object never fits, falls out of the target region, leaves the table,
      or does not come to rest is rejected, and everything after the shelf is drawn again
      from the same Generator (deterministic), up to 60 times; so is one in which the
      ground-truth planner (:mod:`p2p_data.tasks.shelf_planner`, geometry only, in the
      limited workspace so that both settings' scenes are the same) finds no placement:
      every scene is solvable by construction (``unsolvable_redraws`` in the task state
      counts those draws).

Success Conditions (after the attempt of :mod:`p2p_data.sim.attempt` with ``on_contact="fail"``)
    The paper's: the placed object collides with no other object and rests stably in the
    target region, placed by a virtual gripper (``gripper_contact="record"``):

    * no contact of the held object with anything during lift, pre-place and insertion
      (else ``collision``);
    * at release, the object's hull lies in the target region (the higher level's free
      volume), 5 mm tolerance (else ``outside_target``);
    * after settling, it is at rest, moved at most 3 cm and 30 degrees from its release pose,
      and still in the target region (else ``unstable``);
    * no clutter object moved more than 2 cm or turned more than 15 degrees
      (else ``displaced_others``).

    ``strict_success`` (in the outcome's details, beside): the same and the gripper touched
    nothing either from the lift to its retraction (a real gripper's criterion; the first
    contact is ``gripper_contact`` in the details).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from p2p_data.assets.meshes import MeshError
from p2p_data.assets.object_library import LibraryObject, ObjectLibrary
from p2p_data.assets.object_sets import SETS, object_names
from p2p_data.assets.shapes import GRASP_WIDTH, MAX_EXTENT, MIN_EXTENT
from p2p_data.assets.shelf import ShelfParams, add_shelf, sample_shelf, shelf_boxes, target_region
from p2p_data.config import require, to_dict
from p2p_data.errors import UserError
from p2p_data.geometry import (
    OrientedBox,
    make_transform,
    pose_to_matrix,
    random_rotation,
    transform_points,
)
from p2p_data.seeding import split_of_seed
from p2p_data.sim import make_end_effector
from p2p_data.sim.attempt import AttemptConfig, Execution, Outcome, pose_error
from p2p_data.sim.captures import CaptureConfig
from p2p_data.sim.end_effector import EndEffector
from p2p_data.sim.object_view import ObjectViewConfig
from p2p_data.sim.state import BodyRecord, record
from p2p_data.sim.workspace import Workspace
from p2p_data.sim.world import SimConfig, SimEnv, Snapshot

TABLE_CENTRE = (0.45, -0.55)
TABLE_HALF = (0.15, 0.15, 0.15)
TABLE_TOP = 2 * TABLE_HALF[2]
SHELF_CAPTURE = CaptureConfig(elevations_deg=(5.0, 20.0, 35.0), azimuth_range_deg=(205.0, 335.0))


@dataclass(frozen=True)
class ShelfTaskConfig:
    """Settings of the shelf-placing task."""

    limited_workspace: bool = False
    """Restrict the gripper to the paper's ball (``Workspace(limited=True)``)."""
    train_set: str = "synthetic"
    test_set: str = "ycb-like"
    n_objects_train: tuple[int, int] = (5, 7)
    n_objects_test: tuple[int, int] = (5, 9)
    pool: int = 64
    """Items of the split's set that objects are drawn from."""
    ycb_root: str = ""
    """The YCB folder (standard layout) when ``test_set`` is ``ycb``."""
    collision: str = "hull"
    """Object collision geometry: ``hull`` or ``coacd`` (:mod:`p2p_data.assets.object_library`)."""
    displace_tol: float = 0.02
    displace_angle_deg: float = 15.0
    unstable_tol: float = 0.03
    unstable_angle_deg: float = 30.0
    region_tol: float = 0.005
    end_effector: str = "parallel-jaw"
    """The shelf is picked with the parallel-jaw gripper (:mod:`p2p_data.sim.gripper`)."""
    capture: CaptureConfig = SHELF_CAPTURE
    object_view: ObjectViewConfig = field(default_factory=lambda: ObjectViewConfig(fill=0.7))
    """The wrist camera frames the object (:mod:`p2p_data.sim.object_view`): its bounding box
    spans 70% of the image (at most 84 x 112 px), within a framed shell UNet's 128 px crop
    (:data:`p2p_models.object.shell_data.FRAMED_CROP`)."""
    attempt: AttemptConfig = field(default_factory=lambda: AttemptConfig(
        gripper_contact="record"))
    """The paper's virtual gripper: its contacts while placing are recorded, not failed
    (module docstring's success conditions)."""
    sim: SimConfig = field(default_factory=SimConfig)

    def __post_init__(self) -> None:
        require(self.train_set in ("synthetic", "ycb-like"), f"training set "
                f"{self.train_set!r} is not procedural; use synthetic or ycb-like")
        require(self.test_set in ("synthetic", "ycb-like", "ycb"), f"test set "
                f"{self.test_set!r} is not one of synthetic, ycb-like, ycb (known sets: "
                f"{', '.join(SETS)})")
        require(self.test_set != "ycb" or bool(self.ycb_root), "the ycb test set needs its "
                "folder: give --ycb-root DIR")
        for lo, hi in (self.n_objects_train, self.n_objects_test):
            require(0 <= lo <= hi <= 12, f"object counts must satisfy 0 <= lo <= hi <= 12, got "
                    f"({lo}, {hi})")
        require(self.pool >= 2, f"pool must be >= 2, got {self.pool}")
        require(self.collision in ("hull", "coacd"), f"collision must be hull or coacd, got "
                f"{self.collision!r}")
        require(self.end_effector == "parallel-jaw", f"the shelf is picked with the "
                f"parallel-jaw gripper, got end_effector={self.end_effector!r}")
        require(self.attempt.on_contact == "fail", "shelf placing fails on any contact: "
                "attempt.on_contact must be 'fail'")

    @property
    def workspace(self) -> Workspace:
        return Workspace(limited=self.limited_workspace)


@dataclass(eq=False)
class ShelfScene:
    """A built shelf scene in its env; ``saved`` restores its initial state."""

    env: SimEnv
    config: ShelfTaskConfig
    seed: int
    gripper: EndEffector
    shelf: ShelfParams
    T_world_shelf: np.ndarray
    region: OrientedBox
    target: int
    target_object: LibraryObject
    clutter: list[int]
    records: list[BodyRecord]
    saved: int
    """In-memory state of the initial scene in ``env`` (for rendering and geometric checks)."""
    snapshot: Snapshot
    """The initial scene, rebuilt in a fresh world for every attempt (:mod:`p2p_data.sim.world`)."""
    resamples: int
    """Draws rejected before this one (not fitting, or without a placement)."""
    unsolvable: int = 0
    """Of those, the draws the ground-truth planner found no placement in."""

    @property
    def workspace(self) -> Workspace:
        return self.config.workspace

    @property
    def T_world_target0(self) -> np.ndarray:
        """Initial pose (4x4) of the object to place."""
        r = next(r for r in self.records if r.kind == "target_object")
        return pose_to_matrix(r.position, r.quat_xyzw)

    @property
    def board_top(self) -> float:
        return float(self.T_world_shelf[2, 3] + self.shelf.level_tops[-1])

    @property
    def capture_centre(self) -> np.ndarray:
        """(3,) point (m) the captures look at: the target region's centre."""
        return self.region.T_world_box[:3, 3].copy()

    @property
    def object_mesh(self) -> trimesh.Trimesh:
        """The object to place in its own frame (m)."""
        return self.target_object.mesh

    @property
    def placement_cone(self) -> tuple[np.ndarray, np.ndarray, float, float | None]:
        """Where the object goes and the directions it can go in by: the target region's
        centre (3,), into the shelf (+y), within 40 degrees, never upwards (z <= 0)."""
        return self.region.T_world_box[:3, 3], np.array([0.0, 1.0, 0.0]), 40.0, 0.0

    def target_arrays(self) -> dict[str, np.ndarray]:
        return {"target/T_world_region": self.region.T_world_box,
                "target/region_half_extents": np.asarray(self.region.half_extents, float)}

    def task_state(self) -> dict:
        return {"shelf": to_dict(self.shelf), "T_world_shelf": self.T_world_shelf.tolist(),
                "target_region": self.region.to_dict(), "limited_workspace":
                self.config.limited_workspace, "resamples": self.resamples,
                "unsolvable_redraws": self.unsolvable,
                "target_object": self.target_object.key}

    def evaluate(self, ex: Execution, env: SimEnv) -> Outcome:
        """Score an execution that ran in ``env`` (a rebuild of this scene)."""
        return evaluate_shelf(self, ex, env)


def _colour(rng: np.random.Generator) -> tuple[float, float, float, float]:
    r, g, b = rng.uniform(0.2, 1.0, size=3)
    return (float(r), float(g), float(b), 1.0)


def _clear(env: SimEnv, body: int, others: list[int], gap: float) -> bool:
    """Whether ``body`` is farther than ``gap`` (m) from every other body, measured as pybullet
    reports it: its convex shapes grown by their margins (:data:`p2p_data.sim.world.
    CONVEX_MARGIN`), so the true gap is up to 2 mm wider. Kept so every seed builds the scene
    it always built."""
    c = env.client
    return not any(c.getClosestPoints(body, o, gap) for o in others)


def refusal(mesh: trimesh.Trimesh) -> str | None:
    """Why an object cannot serve on the shelf (too thick for the gripper, too large for a
    level, too thin to grasp), or None when it can (the procedural sets' own limits)."""
    ext = np.sort(mesh.bounding_box_oriented.primitive.extents)
    if ext[0] > GRASP_WIDTH:
        return f"thinnest side {1000 * ext[0]:.0f} mm > the gripper's {1000 * GRASP_WIDTH:.0f} mm"
    if ext[-1] > MAX_EXTENT:
        return f"longest side {1000 * ext[-1]:.0f} mm > a level's {1000 * MAX_EXTENT:.0f} mm"
    if ext[0] < MIN_EXTENT:
        return f"thinnest side {1000 * ext[0]:.0f} mm < {1000 * MIN_EXTENT:.0f} mm to grasp"
    return None


def object_pool(cfg: ShelfTaskConfig, split: str, lib: ObjectLibrary
                ) -> tuple[str, list[str], dict[str, str]]:
    """The split's set, the items objects are drawn from, and (for ``ycb``, whose objects
    are not made to fit) every item refused with its reason."""
    set_name = cfg.train_set if split == "train" else cfg.test_set
    names = object_names(set_name, split, n=cfg.pool, root=Path(cfg.ycb_root) if
                         cfg.ycb_root else None)
    if set_name != "ycb":
        return set_name, names, {}
    refused = {}
    for name in names:
        try:
            why = refusal(lib.get(set_name, name).mesh)
        except MeshError as exc:
            why = f"mesh rejected: {exc}"
        if why is not None:
            refused[name] = why
    usable = [n for n in names if n not in refused]
    if len(usable) < 2:
        raise UserError(f"only {len(usable)} of {len(names)} YCB objects can serve on the "
                        f"shelf; refused: " + "; ".join(f"{k} ({v})" for k, v in refused.items()))
    return set_name, usable, refused


def _pool(cfg: ShelfTaskConfig, split: str, lib: ObjectLibrary) -> tuple[str, list[str]]:
    set_name, names, _ = object_pool(cfg, split, lib)
    return set_name, names


def _place_target(env: SimEnv, lib: ObjectLibrary, rng: np.random.Generator, obj: LibraryObject
                  ) -> int | None:
    R = random_rotation(rng)
    x, y = rng.uniform(0.38, 0.52), rng.uniform(-0.62, -0.48)
    z = TABLE_TOP + 0.005 - (obj.mesh.vertices @ R.T)[:, 2].min()
    body = lib.add(env, obj, make_transform(R, (x, y, z)), _colour(rng))
    if env.settle(max_steps=960) is None:
        return None
    p = env.pose(body)[:3, 3]
    on_table = (abs(p[0] - TABLE_CENTRE[0]) < TABLE_HALF[0]
                and abs(p[1] - TABLE_CENTRE[1]) < TABLE_HALF[1] and p[2] > TABLE_TOP)
    return body if on_table else None


def _drop_clutter(env: SimEnv, lib: ObjectLibrary, rng: np.random.Generator, obj: LibraryObject,
                  region: OrientedBox, board_top: float, others: list[int]) -> int | None:
    """Drop one clutter object into the higher level; None if it cannot be fitted."""
    room = 2 * region.half_extents - (0.0, 0.0, 0.01)
    R = None
    for _ in range(10):  # a rotation whose bounding box fits the region (height with 1 cm)
        R = random_rotation(rng)
        v = obj.mesh.vertices @ R.T
        if np.all(np.ptp(v, axis=0) <= room):
            break
    else:
        return None
    lo, hi = v.min(axis=0), v.max(axis=0)
    centre, half = region.T_world_box[:3, 3], region.half_extents
    rgba = _colour(rng)
    body = None
    for _ in range(10):
        x = rng.uniform(centre[0] - half[0] - lo[0], centre[0] + half[0] - hi[0])
        y = rng.uniform(centre[1] - half[1] - lo[1], centre[1] + half[1] - hi[1])
        T = make_transform(R, (x, y, board_top + 0.005 - lo[2]))
        if body is None:
            body = lib.add(env, obj, T, rgba)
        else:
            env.set_pose(body, T)
        if _clear(env, body, others, 0.002):
            env.settle(max_steps=480)
            return body
    env.remove(body)
    return None


def _fill_shelf(env: SimEnv, lib: ObjectLibrary, rng: np.random.Generator, cfg: ShelfTaskConfig,
                split: str, region: OrientedBox, board_top: float, fixed: list[int]
                ) -> tuple[int, LibraryObject, list[tuple[int, LibraryObject]]] | None:
    """One draw of the object to place and the clutter; None (all removed) if rejected."""
    set_name, names = _pool(cfg, split, lib)
    lo, hi = cfg.n_objects_train if split == "train" else cfg.n_objects_test
    k = int(rng.integers(len(names)))
    target_obj = lib.get(set_name, names[k])
    n = int(rng.integers(lo, hi + 1))
    picks = [int(rng.choice([i for i in range(len(names)) if i != k])) for _ in range(n)]
    target = _place_target(env, lib, rng, target_obj)
    added: list[tuple[int, LibraryObject]] = [] if target is None else [(target, target_obj)]
    for i in picks:
        if target is None:
            break
        obj = lib.get(set_name, names[i])
        body = _drop_clutter(env, lib, rng, obj, region, board_top, fixed + [b for b, _ in added])
        if body is None:
            break
        added.append((body, obj))
    if len(added) == n + 1 and env.settle(max_steps=1200) is not None:
        clutter = added[1:]
        if all(region.contains(env.pose(b)[:3, 3][None])[0] for b, _ in clutter):
            return target, target_obj, clutter
    for b, _ in added:
        env.remove(b)
    return None


MAX_DRAWS = 60
"""Draws of the object to place and the clutter a scene may take before generation fails."""


def build_shelf_scene(env: SimEnv, cfg: ShelfTaskConfig, seed: int,
                      library: ObjectLibrary | None = None,
                      solvable: Callable[[ShelfScene], bool] | None = None) -> ShelfScene:
    """Add floor, shelf, table, objects and gripper to an empty ``env`` for episode ``seed``;
    a draw that ``solvable`` refuses (the task's ground-truth planner finds no placement) is
    removed and drawn again from the same Generator, like one that does not fit."""
    rng = np.random.default_rng(seed)
    split = split_of_seed(seed)
    lib = library or ObjectLibrary(cfg.collision, ycb_root=cfg.ycb_root or None)
    floor = env.add_plane(0.0, half_size=3.0)
    params = sample_shelf(rng)
    T_shelf = make_transform(translation=(0.0, params.depth / 2, 0.0))
    shelf = add_shelf(env, params, T_shelf)
    table = env.add_box(TABLE_HALF, make_transform(translation=(*TABLE_CENTRE, TABLE_HALF[2])),
                        rgba=(0.55, 0.45, 0.35, 1.0))
    gripper = make_end_effector(cfg.end_effector, env)
    region = target_region(params, T_shelf)
    board_top = float(params.level_tops[-1])
    unsolvable = 0
    for resamples in range(MAX_DRAWS):
        drawn = _fill_shelf(env, lib, rng, cfg, split, region, board_top,
                            [floor, shelf, table])
        if not drawn:
            continue
        target, target_obj, clutter = drawn
        records = _records(env, params, [floor, shelf, table], target, target_obj, clutter)
        scene = ShelfScene(env, cfg, seed, gripper, params, T_shelf, region, target,
                           target_obj, [b for b, _ in clutter], records,
                           env.client.saveState(), env.snapshot(), resamples, unsolvable)
        if solvable is None or solvable(scene):
            env.client.restoreState(scene.saved)
            return scene
        unsolvable += 1
        env.client.restoreState(scene.saved)
        for b in [target, *scene.clutter]:
            env.remove(b)
    raise UserError(f"shelf scene for seed {seed} rejected {MAX_DRAWS} times ({unsolvable} "
                    f"without a placement); the object pool or counts cannot fit this shelf")


def _records(env: SimEnv, params: ShelfParams, fixed: list[int], target: int,
             target_obj: LibraryObject, clutter: list[tuple[int, LibraryObject]]
             ) -> list[BodyRecord]:
    floor, shelf, table = fixed
    shelf_lo = np.min([T[:3, 3] - h for h, T in shelf_boxes(params)], axis=0)
    shelf_hi = np.max([T[:3, 3] + h for h, T in shelf_boxes(params)], axis=0)
    out = [record(env, floor, "floor", "floor", np.array([[-3, -3, -0.1], [3, 3, 0.0]])),
           record(env, shelf, "shelf", "shelf", np.array([shelf_lo, shelf_hi])),
           record(env, table, "table", "table", np.array([-np.array(TABLE_HALF), TABLE_HALF])),
           record(env, target, "target_object", target_obj.key, target_obj.mesh.bounds)]
    out += [record(env, b, "object", o.key, o.mesh.bounds) for b, o in clutter]
    return out


def hull_points(obj: LibraryObject, T_world_body: np.ndarray) -> np.ndarray:
    """(N, 3) the object's convex hull vertices at a pose (m, world)."""
    return transform_points(T_world_body, obj.mesh.convex_hull.vertices)


def evaluate_shelf(scene: ShelfScene, ex: Execution, env: SimEnv) -> Outcome:
    """Score an execution (run in ``env``) against the module docstring's success conditions,
    ``strict_success`` and ``gripper_contact`` in the details."""
    out = _paper_outcome(scene, ex, env)
    strict = bool(out.reward) and not ex.gripper_contact
    return Outcome(out.reward, out.reason, {**out.details, "strict_success": strict,
                                            "gripper_contact": ex.gripper_contact})


def _paper_outcome(scene: ShelfScene, ex: Execution, env: SimEnv) -> Outcome:
    """The paper's criterion (module docstring) on an execution run in ``env``."""
    cfg = scene.config
    if ex.failure:
        return Outcome.fail(ex.failure, detail=ex.detail)
    tol = -cfg.region_tol
    if not scene.region.contains(hull_points(scene.target_object, ex.T_release), tol).all():
        return Outcome.fail("outside_target", detail="released outside the target region")
    T_final = env.pose(scene.target)
    moved, turned = pose_error(T_final, ex.T_release)
    details = {"moved": moved, "turned_deg": turned}
    inside = scene.region.contains(hull_points(scene.target_object, T_final), tol).all()
    why = [text for failed, text in (
        (not ex.settled, f"not at rest within {cfg.attempt.settle_steps} steps"),
        (moved > cfg.unstable_tol, f"moved over {cfg.unstable_tol} m"),
        (turned > cfg.unstable_angle_deg, f"turned over {cfg.unstable_angle_deg:g} deg"),
        (not inside, "left the target region")) if failed]
    if why:
        return Outcome(0, "unstable", {**details, "detail": f"{', '.join(why)} (moved "
                                       f"{moved:.4f} m, turned {turned:.1f} deg)"})
    initial = {r.body: r for r in scene.records}
    worst = (0.0, 0.0)
    for b in scene.clutter:
        r = initial[b]
        d, a = pose_error(env.pose(b), pose_to_matrix(r.position, r.quat_xyzw))
        worst = (max(worst[0], d), max(worst[1], a))
    details.update(others_moved=worst[0], others_turned_deg=worst[1])
    if worst[0] > cfg.displace_tol or worst[1] > cfg.displace_angle_deg:
        return Outcome(0, "displaced_others", details)
    return Outcome(1, "success", details)
