"""The task interface: what every task offers the generator, the agents and the benchmarks.

A :class:`Task` is a stateless description, one instance per task, found by name in the
registry (:data:`p2p_data.tasks.TASKS`, as Ravens' ``tasks.names``). It turns a setting into
a task config, builds a scene from a config and a seed (a pure function of both), says what
its stored ``target/*`` arrays are, stores the attempts an episode keeps (a demonstration,
or exploration), and gives the geometry an agent may know (the height the object stands on,
the point placement views look at, the insertion-direction prior, the top-down workspace).
Callers dispatch through it; adding a task is one module and one registry line.

A scene (each task's own class) has ``env``, ``config``, ``seed``, ``target`` (body id),
``records``, ``saved`` (in-memory initial state), ``snapshot`` (a rebuildable world),
``gripper`` (the end effector, :mod:`p2p_data.sim.end_effector`), ``workspace``,
``capture_centre`` (the point the captures look at, m),
``object_mesh`` (the object to place in its own frame), ``task_state()``,
``target_arrays()`` (its ``target/*`` arrays) and ``evaluate(execution, env)``.
:func:`observe` renders its captures, object view and ground truth from the saved initial
state, and :func:`run_attempt` executes one attempt in a fresh world rebuilt from the scene's
snapshot, so any number of attempts can be tried on one scene and each result is the same
whatever ran before it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh

from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.camera import Camera
from p2p_data.geometry import OrientedBox
from p2p_data.sim.attempt import Attempt, Outcome, execute
from p2p_data.sim.captures import CaptureConfig, CaptureSet, capture
from p2p_data.sim.object_view import ObjectView, ObjectViewConfig, object_view
from p2p_data.sim.state import BodyRecord
from p2p_data.sim.world import SimConfig, SimEnv
from p2p_data.store.schema import ArraySpec


@dataclass(frozen=True)
class DirectionCone:
    """A task's prior on insertion directions: ``n`` unit vectors within ``half_angle_deg``
    of ``axis`` (world), with world z at most ``max_z`` when given, refined around the best
    ones in ``refine_rounds`` rounds."""

    axis: tuple[float, float, float]
    half_angle_deg: float
    n: int
    max_z: float | None = None
    refine_rounds: int = 0
    """Rounds of coarse-to-fine refinement around the best-scoring directions (0: none)."""


@dataclass(frozen=True)
class TopDownBounds:
    """The task's workspace seen from above (m, world): x, y and z ranges and the cell size
    of a top-down heightmap over it (Ravens' ``bounds`` and ``pix_size``)."""

    x_range: tuple[float, float]
    y_range: tuple[float, float]
    z_range: tuple[float, float]
    cell: float


@dataclass(frozen=True, eq=False)
class Observation:
    """What an agent may see (captures, object view) and the ground truth beside it."""

    captures: CaptureSet
    object_view: ObjectView
    bodies: list[BodyRecord]
    task_state: dict[str, Any]


class Task(ABC):
    """One task (module docstring). Subclasses set the class attributes and implement the
    abstract methods."""

    name: str
    """Registry key, kebab-case (``shelf``, ``block-insertion``)."""
    config_type: type
    """The task's config dataclass."""
    settings: tuple[str, ...]
    """The task's settings; the first is the default."""
    default_attempts: int
    """Attempts an episode stores unless told otherwise."""
    max_attempts: int
    """The most attempts an episode may store."""
    learns_from_demos: bool
    """True: a stored attempt is a demonstration (behaviour cloning); False: attempts with
    a sparse reward (trial and error)."""
    directions: DirectionCone
    top_down: TopDownBounds
    target_label: str
    """What the task's target box is called in pictures."""
    support_z: float
    """Height (m) of the surface the object to place stands on."""
    support_box: OrientedBox | None = None
    """The solid the object to place stands on (world, m; its top at ``support_z``) where
    it has edges an object can overhang (the shelf's side table); None: a plane without
    end at ``support_z`` (block insertion's table)."""
    press: float = 0.0
    """How far (m) an agent may plan its insertion past the contact it expects: a task whose
    insertion is a guarded move (it stops on contact, block insertion) lets the move find
    the floor its reconstruction cannot see; 0 where any contact fails (the shelf)."""
    seat_gap: float = 0.0
    """Extra gap (m) an agent's seating leaves short of the contact it expects along
    ``a_insert``, where any contact on the way fails (the shelf): the object's surface lies
    up to half a voxel beyond the inside voxels its seating is checked with, and the scene's
    reconstruction errs by millimetres."""
    seat_capture_scale: int = 0
    """Where an agent seats its chosen placement on a finer reconstruction (block
    insertion's 3 mm-clearance slot, which the captures' 7.7 mm pixels at 0.8 m do not
    resolve): the captures again at this many times their resolution, from the same poses
    (:attr:`p2p_data.tasks.agent_input.AgentInput.seat_captures`, live scenes only; block
    insertion: 4, so 640 x 480 and 1.9 mm pixels); 0: none."""
    shell_on_support: bool = False
    """The object to place lies on the support (``support_z``) when seen: an agent cuts its
    modelled shell at that plane (:func:`p2p_models.object.shell.clip_below`)."""
    side_margin: float = 0.0
    """Gap (m) an agent prefers its placement to leave to the scene beside the object,
    across ``a_insert``, where touching anything fails (the shelf): its modelled object is
    its inside voxels' centres, the surface up to a voxel beyond; 0 where the placement
    must fit snugly (block insertion's slot)."""
    learned_shell_margin: float = 0.0
    """Gap (m) added to :attr:`side_margin` where the agent's modelled object is a learned
    shell: the side its object view does not see is a guess, thinner or thicker than the
    object, by more than the true shell's voxel."""
    object_volume: tuple[int, float] = (32, 0.008)
    """An agent's object volume: voxels a side and the voxel edge (m), as fine as the task's
    clearances ask (block insertion's 3 mm slot: 4 mm voxels) and as wide as its largest
    object. Placement views are rendered so that a pixel spans one voxel at their target:
    the object's kernel and the scene then share one scale."""
    views_hide_support: bool = False
    """An agent's placement views leave out the support surface (the table under block
    insertion's floating fixture: its look at a fixture's slot then does not change with
    the fixture's tilt)."""
    views_on_content: bool = False
    """An agent's placement views look at what the captures see above the support away from
    the object (block insertion: the fixture), not at :meth:`view_target`, so it appears at
    the object kernel's scale in every view."""
    places_on_floor: bool = False
    """An agent ranks placements only where its views see the target region's floor (the
    shelf's board), not the clutter's tops: the instruction is to set the object down in
    the region. Round 10's shelf checkpoint on round 0's 32 training scenes: its 10 best
    distinct placements held a success in 13 scenes, 23 once ranked on the floor only."""
    distinct_places: bool = False
    """Where none of an agent's best few thousand placements is admissible, it ranks again
    each (view, pixel) with its best grasp only, so as many places (round 10's shelf
    checkpoint's best 2000 on a test scene were 31 pixels with all 72 grasps, none in the
    region once seated)."""
    placed_support: float | None = None
    """Where placing must leave the object standing (the shelf), an agent chooses only
    grasps whose placement of its model of the object stands this many m inside its base
    (m; None: grasps chosen without it)."""
    grasp_settings: tuple[tuple[str, float | str], ...] = ()
    """An agent's parallel-jaw grasp sampler settings that differ from its defaults, as
    ``(name, value)`` pairs of :class:`p2p_models.object.grasps.GraspConfig`: how closely
    the task's simulation lets a grasp come to the support and the object."""
    test_sets: tuple[str, ...] = ()
    """Object sets the task's test episodes can draw from (the first is the default);
    empty for a task with fixed objects."""

    @abstractmethod
    def capture(self) -> CaptureConfig:
        """The task's capture rig at its default view count and resolution."""

    @abstractmethod
    def config(self, setting: str, capture: CaptureConfig, sim: SimConfig, test_set: str = "",
               ycb_root: str = "") -> Any:
        """The task config of ``setting``, with this capture rig and simulator; ``test_set``
        (one of :attr:`test_sets`; empty: the default) and the YCB folder it may need."""

    def instruction_region(self, target: dict[str, np.ndarray]) -> OrientedBox | None:
        """The region the agent is told to place in (from the episode's ``target/*``
        arrays), where the task gives one; None (the default) where the target is hidden."""
        return None

    def object_view(self) -> ObjectViewConfig:
        """The task's default object view (its framing decides which learned shell UNet
        suits it: :mod:`p2p_models.object.shell_data`)."""
        return self.config(self.settings[0], self.capture(), SimConfig()).object_view

    @abstractmethod
    def build_scene(self, env: SimEnv, config: Any, seed: int,
                    library: ObjectLibrary | None = None) -> Any:
        """Build the task's scene for ``seed`` in the empty ``env``."""

    @abstractmethod
    def library(self, config: Any) -> ObjectLibrary | None:
        """The object library a generator keeps across episodes (None: none is needed)."""

    @abstractmethod
    def target_specs(self) -> list[ArraySpec]:
        """The task's ``target/*`` arrays in the store (one episode's shapes)."""

    @abstractmethod
    def stored_attempts(self, scene: Any, n: int, rng: np.random.Generator
                        ) -> list[tuple[Attempt, Outcome]]:
        """The attempts an episode stores (``n`` >= 1 slots), each run on the scene."""

    @abstractmethod
    def view_target(self, target: dict[str, np.ndarray]) -> np.ndarray:
        """(3,) point (m) placement views look at, from the episode's ``target/*`` arrays."""

    @abstractmethod
    def target_box(self, arrays: dict[str, np.ndarray]) -> OrientedBox:
        """The target as an oriented box (m, world), from a stored episode's arrays."""

    @abstractmethod
    def stored_object_mesh(self, task_state: dict[str, Any], library: ObjectLibrary
                           ) -> trimesh.Trimesh:
        """The same mesh from a stored episode's task state."""

    def demonstration(self, scene: Any) -> Attempt | None:
        """The task's demonstrator's attempt on a built scene, from ground truth (the
        ``oracle`` rung of the results); None for a task without one."""
        return None

    def choose_among(self, scene: Any, attempts: list[Attempt]) -> int | None:
        """Ground truth's choice among an agent's proposed attempts on a built scene (the
        ``oracle-choice`` rung where the task has no goal pose to score them against): the
        index of the one it picks, None when it would run none (or has no chooser)."""
        return None

    def pool_notes(self, config: Any, split: str) -> list[str]:
        """Lines worth printing before generating ``split``: objects of its set that cannot
        serve, with their reasons (none for a task with fixed objects)."""
        return []


def observe(scene: Any) -> Observation:
    """Captures, object view and ground truth of the scene's initial state."""
    env = scene.env
    env.client.restoreState(scene.saved)
    cap = capture(env, scene.capture_centre, scene.config.capture)
    view = object_view(env, scene.target, env.pose(scene.target)[:3, 3],
                       scene.config.object_view)
    return Observation(cap, view, list(scene.records), scene.task_state())


def run_attempt(scene: Any, attempt: Attempt) -> Outcome:
    """Execute ``attempt`` on the scene's initial state, in a world rebuilt from its snapshot
    (never in ``scene.env``, whose contact bookkeeping remembers earlier attempts)."""
    return attempt_view(scene, attempt, None)[0]


def attempt_view(scene: Any, attempt: Attempt, camera: Camera | None
                 ) -> tuple[Outcome, np.ndarray | None]:
    """:func:`run_attempt`'s outcome and, with a ``camera``, its (H, W, 3) uint8 RGB render
    of the world once the attempt has ended (the object released and settled)."""
    with SimEnv.from_snapshot(scene.snapshot) as env:
        ex = execute(env, scene.gripper.in_env(env), scene.target, attempt,
                     scene.config.attempt, scene.workspace)
        outcome = scene.evaluate(ex, env)
        return outcome, None if camera is None else env.render(camera).rgb
