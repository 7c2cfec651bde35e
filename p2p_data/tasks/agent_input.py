"""What an agent is given for one episode, from a live task scene or from a stored episode.

:class:`AgentInput` holds what a policy may look at: the 24 captures, the object view (depth,
mask, camera), the task's known geometry (the height the object stands on; the point its
placement views look at) and, kept apart as ``truth``, ground truth that only oracles and
label makers may use (the object's mesh and initial pose, the goal pose of block insertion).

The two sources give the same values for the same episode: :func:`from_scene` renders a
built scene (:func:`p2p_data.tasks.observe`), :func:`from_store` decodes the arrays a
generated dataset stored for it (depth to 0.25 mm, :mod:`p2p_data.store.schema`).

The task's known geometry comes from its :class:`p2p_data.tasks.base.Task`: ``support_z``
(and ``support_box``, the support's solid where it has edges) and ``view_target`` (block
insertion: the centre of the fixture's sampling range, a task constant, not the episode's
fixture; shelf placing: the target region's centre, the region being the task's
instruction).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import trimesh

from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.camera import Camera, Intrinsics
from p2p_data.config import from_dict
from p2p_data.geometry import OrientedBox, pose_to_matrix
from p2p_data.sim.attempt import Attempt
from p2p_data.sim.captures import CaptureSet, capture
from p2p_data.store.episodes import Store, committed_episodes, read_arrays
from p2p_data.store.schema import BODY_KINDS, decode_depth
from p2p_data.tasks import Scene, get_task, observe


@dataclass(frozen=True, eq=False)
class Truth:
    """Ground truth: the object's mesh (world frame, initial pose), its initial pose (4, 4),
    the block task's goal pose of the object (4, 4) or None, and every body's initial pose
    ``body_poses`` (N, 4, 4) with its ``body_kinds`` (N,) (:data:`p2p_data.store.schema.BODY_KINDS`
    names), in body-id order."""

    mesh_world: trimesh.Trimesh
    T_world_object0: np.ndarray
    T_world_goal: np.ndarray | None
    body_poses: np.ndarray
    body_kinds: tuple[str, ...]
    demonstration: Callable[[], Attempt | None] = lambda: None
    """The task's demonstrator's attempt on this episode, made when asked (None: the task
    has none): :meth:`p2p_data.tasks.base.Task.demonstration` on a live scene (while its
    world is open), the stored demonstration of a stored episode."""
    choose: Callable[[list[Attempt]], int | None] = lambda attempts: None
    """Ground truth's choice among proposed attempts, as an index (None: none, or the task
    or a stored episode has no chooser): :meth:`p2p_data.tasks.base.Task.choose_among` on a
    live scene (while its world is open)."""


@dataclass(frozen=True, eq=False)
class AgentInput:
    """One episode as an agent sees it (module docstring)."""

    task: str
    seed: int
    captures: CaptureSet
    object_depth: np.ndarray
    """(H, W) float32 metric z-depth (m) of the object view, 0 = no surface."""
    object_mask: np.ndarray
    """(H, W) bool: the object's pixels in the object view."""
    object_camera: Camera
    support_z: float
    """Height (m) of the surface the object stands on."""
    view_target: np.ndarray
    """(3,) point (m) the placement views look at."""
    truth: Truth
    end_effector: str = "parallel-jaw"
    """What the scene is picked with (:data:`p2p_data.sim.END_EFFECTORS`): the agent's picks
    must be of this kind."""
    target_region: OrientedBox | None = None
    """The region the object must end in where that is the task's instruction (shelf: the
    target level's free volume, m, world); None where finding the target is the task
    (block insertion's fixture)."""
    support_box: OrientedBox | None = None
    """The solid the object stands on, where the task knows its extent
    (:attr:`p2p_data.tasks.base.Task.support_box`); None: a plane at ``support_z``."""
    seat_captures: CaptureSet | None = None
    """The captures again at :attr:`p2p_data.tasks.base.Task.seat_capture_scale` times their
    resolution, from the same poses, for seating a chosen placement; None where the task
    asks none, and for a stored episode (datasets keep the captures only)."""


def from_scene(scene: Scene, task: str) -> AgentInput:
    """Render a built scene's captures and object view (its initial state)."""
    spec = get_task(task)
    obs = observe(scene)
    env = scene.env
    T0 = env.pose(scene.target)
    target = scene.target_arrays()
    ov = obs.object_view
    records = sorted(obs.bodies, key=lambda b: b.body)
    poses = np.stack([pose_to_matrix(b.position, b.quat_xyzw) for b in records])
    truth = Truth(scene.object_mesh.copy().apply_transform(T0), T0,
                  target.get("target/T_world_goal"), poses, tuple(b.kind for b in records),
                  lambda: spec.demonstration(scene),
                  lambda attempts: spec.choose_among(scene, attempts))
    return AgentInput(task, scene.seed, obs.captures, ov.depth, ov.mask, ov.camera,
                      spec.support_z, spec.view_target(target), truth,
                      scene.config.end_effector, spec.instruction_region(target),
                      spec.support_box, seat_captures(scene, spec.seat_capture_scale))


def seat_captures(scene: Scene, scale: int) -> CaptureSet | None:
    """The scene's captures (its initial state) at ``scale`` times their resolution, from
    the same poses; None for ``scale`` 0."""
    if scale <= 0:
        return None
    cfg = scene.config.capture
    scene.env.client.restoreState(scene.saved)
    return capture(scene.env, scene.capture_centre,
                   replace(cfg, width=cfg.width * scale, height=cfg.height * scale))


def _stored_captures(store: Store, a: dict[str, np.ndarray]) -> CaptureSet:
    cap = store.attrs["task_config"]["capture"]
    intr = Intrinsics.from_fov(cap["width"], cap["height"], cap["fov_y_deg"])
    return CaptureSet(a["captures/rgb"], decode_depth(a["captures/depth"]),
                      a["captures/seg"].astype(np.int32), intr, a["captures/T_world_cam"],
                      float(cap["near"]), float(cap["far"]), store.attrs["renderer"])


def _stored_truth(store: Store, a: dict[str, np.ndarray], meta: dict[str, Any],
                  library: ObjectLibrary) -> Truth:
    target = int(a["episode/target_body"])
    slot = int(np.flatnonzero(a["bodies/body_id"] == target)[0])
    T0 = a["bodies/T_world_body"][slot]
    used = np.flatnonzero(a["bodies/body_id"] >= 0)
    used = used[np.argsort(a["bodies/body_id"][used], kind="stable")]
    poses = a["bodies/T_world_body"][used]
    kinds = tuple(BODY_KINDS[int(k)] for k in a["bodies/kind"][used])
    spec = get_task(store.attrs["task"])
    mesh = spec.stored_object_mesh(meta["task_state"], library)
    demo = (Attempt(a["attempts/T_pick"][0], a["attempts/a_insert"][0],
                    a["attempts/T_place"][0])
            if spec.learns_from_demos and "attempts/T_pick" in a else None)
    return Truth(mesh.copy().apply_transform(T0), T0, a.get("target/T_world_goal"), poses,
                 kinds, lambda: demo)


def from_store(store: Store, index: int, library: ObjectLibrary | None = None) -> AgentInput:
    """Committed episode ``index`` of ``store`` (``library``: shelf objects, memoised)."""
    entry = committed_episodes(store).get(index)
    if entry is None:
        raise KeyError(f"episode {index} is not committed in {store.path}")
    a = read_arrays(store, index)
    task = store.attrs["task"]
    spec = get_task(task)
    ov = store.attrs["task_config"]["object_view"]
    intr = Intrinsics.from_fov(ov["width"], ov["height"], ov["fov_y_deg"])
    target = {k: v for k, v in a.items() if k.startswith("target/")}
    if library is None:  # the objects the store's task config names (a YCB folder, say)
        library = spec.library(from_dict(spec.config_type, store.attrs["task_config"]))
    truth = _stored_truth(store, a, entry["meta"], library or ObjectLibrary("hull"))
    return AgentInput(task, int(a["episode/seed"]), _stored_captures(store, a),
                      decode_depth(a["object_view/depth"]), a["object_view/mask"].astype(bool),
                      Camera(intr, a["object_view/T_world_cam"]), spec.support_z,
                      spec.view_target(target), truth,
                      store.attrs["task_config"].get("end_effector", "parallel-jaw"),
                      spec.instruction_region(target), spec.support_box)
