"""Task ``block-insertion``: 6DoF insertion of Ravens' L-block into a tilted L-fixture.

Table I of the paper (Ravens' ``block-insertion-sixdof`` with the paper's pose ranges).

World frame
    The table top is the plane z = 0; x and y as Ravens' workspace (x 0.25..0.75 m,
    y -0.5..0.5 m). The end effector floats, unrestricted.

Settings
    ``id`` and ``ood`` (the fixture tilts below) pick with Ravens' suction cup
    (:mod:`p2p_data.sim.suction`), as Ravens' benchmark does; ``id-parallel-jaw`` and
    ``ood-parallel-jaw`` pick with the parallel-jaw gripper (:mod:`p2p_data.sim.gripper`), a
    harder extra setting: with the camera side up while placing, the jaws' closing axis is
    horizontal, and the L-block's closing axes lie along its arms, so the seated pose is
    reachable only where an arm happens to be horizontal there.

Randomizations (from the episode's Generator, in this order)
    * block: x U[0.35, 0.65] m, y U[-0.35, -0.15] m, resting flat on the table (block origin
      at z = 0.02), yaw U[-pi, pi);
    * fixture rotation, pybullet Euler angles (extrinsic x, y, z):
      ``id``: theta_x, theta_y U[-pi/5, pi/5]; ``ood``: theta_x, theta_y uniform on
      [-2pi/5, -pi/5] U [pi/5, 2pi/5]; theta_z U[-pi, pi] in both;
    * fixture position: x U[0.35, 0.65] m, y U[0.10, 0.35] m, z U[0.12, 0.22] m (its origin,
      the slot floor's inner corner); a pose whose lowest point comes within 1 cm of the table
      is redrawn from the same Generator (deterministic).
    The fixture is static (as in Ravens); its slot is 20 mm deep, half the block's 40 mm
    height, so the gripper's fingers (holding the block's top 16 mm) stay above the rim when
    the block is seated. Clearance 3 mm per side (:mod:`p2p_data.assets.lblock`).

Success Conditions
    After release and settling, the block's full pose matches the seated pose
    ``T_world_fixture @ seated_block_pose()``: position within ``pos_tol`` (1 cm) and rotation
    within ``rot_tol_deg`` (10 degrees), and everything at rest; otherwise ``pose_mismatch``
    (``unstable`` if the block never comes to rest). Insertion is a guarded move: on contact it
    stops and releases the block there. Ravens' criterion (xy within 2 cm, world yaw within 15
    degrees, z, roll and pitch ignored) is reported as ``ravens_success`` in the details.

Demonstrator
    :func:`oracle_attempt` inserts along the slot normal and releases 1 mm above the seated
    pose. Suction: the cup on the block's top face at ``SUCTION_POINT``, rolled about its axis
    so that the camera side is up at the place pose (a Pick2Place action exactly). Parallel
    jaw: from above across one arm (four candidates: either arm, either finger order); of
    the candidates whose gripper poses are collision-free it takes the one whose camera side
    faces most upwards at the place pose.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import trimesh

from p2p_data.assets.lblock import (
    BLOCK_HEIGHT,
    FixtureParams,
    add_block,
    add_fixture,
    block_mesh,
    fixture_mesh,
    seated_block_pose,
)
from p2p_data.config import require
from p2p_data.geometry import (
    OrientedBox,
    euler_to_matrix,
    invert_transform,
    make_transform,
    matrix_to_euler,
    sample_euler,
    transform_points,
)
from p2p_data.sim import check_end_effector, make_end_effector
from p2p_data.sim.attempt import (
    Attempt,
    AttemptConfig,
    Execution,
    Outcome,
    gripper_free,
    pose_error,
)
from p2p_data.sim.captures import CaptureConfig
from p2p_data.sim.end_effector import EndEffector
from p2p_data.sim.gripper import insertion_rotation
from p2p_data.sim.object_view import ObjectViewConfig
from p2p_data.sim.state import BodyRecord, record
from p2p_data.sim.workspace import Workspace
from p2p_data.sim.world import SimConfig, SimEnv, Snapshot
from p2p_data.store.schema import BODY_KINDS, ArraySpec
from p2p_data.tasks.base import DirectionCone, Task, TopDownBounds, run_attempt

PI = float(np.pi)
ID_TILT = ((-PI / 5, PI / 5),)
OOD_TILT = ((-2 * PI / 5, -PI / 5), (PI / 5, 2 * PI / 5))
GRASP_DEPTH = 0.006  # TCP below the block's top face (m)
GRASP_ALONG_ARM = 0.035  # TCP along an arm from the inner corner (m), clear of the other arm
TABLE_HALF = (0.5, 0.6, 0.025)
SUCTION_POINT = (0.004, 0.004)
"""Where (m, block frame x, y) the demonstrator's cup sits on the top face: on the corner
square, as near the centre of mass (just outside the L, at 15.4 mm, 15.4 mm) as the 10 mm
cup allows."""
ENDS = {"": "suction", "-parallel-jaw": "parallel-jaw"}
"""Setting suffix -> end effector."""


def parse_setting(setting: str) -> tuple[str, str]:
    """``(distribution, end_effector)`` of a setting (module docstring)."""
    for suffix, ee in ENDS.items():
        base = setting[: len(setting) - len(suffix)] if suffix else setting
        if setting.endswith(suffix) and base in ("id", "ood"):
            return base, ee
    raise ValueError(f"unknown block-insertion setting {setting!r}; one of "
                     f"{', '.join(BlockInsertion.settings)}")


@dataclass(frozen=True)
class BlockTaskConfig:
    """Settings of the block-insertion task."""

    distribution: Literal["id", "ood"] = "id"
    """Fixture tilt range: in (``id``) or out of (``ood``) the training distribution."""
    fixture: FixtureParams = field(default_factory=lambda: FixtureParams(wall_height=0.02))
    pos_tol: float = 0.01
    """Success position tolerance (m)."""
    rot_tol_deg: float = 10.0
    """Success rotation tolerance (degrees)."""
    end_effector: str = "suction"
    """``suction`` (Ravens' cup) or ``parallel-jaw`` (module docstring)."""
    scene_centre: tuple[float, float, float] = (0.5, 0.0, 0.08)
    """Point the 24 captures look at (m)."""
    capture: CaptureConfig = field(default_factory=CaptureConfig)
    object_view: ObjectViewConfig = field(default_factory=ObjectViewConfig)
    attempt: AttemptConfig = field(default_factory=lambda: AttemptConfig(on_contact="stop"))
    sim: SimConfig = field(default_factory=SimConfig)

    def __post_init__(self) -> None:
        require(self.distribution in ("id", "ood"), f"distribution must be 'id' or 'ood', got "
                f"{self.distribution!r}")
        require(0 < self.pos_tol <= 0.1 and 0 < self.rot_tol_deg <= 90,
                "pos_tol must be in (0, 0.1] m and rot_tol_deg in (0, 90]")
        check_end_effector(self.end_effector)


@dataclass(eq=False)
class BlockScene:
    """A built block-insertion scene in its env; ``saved`` restores its initial state."""

    env: SimEnv
    config: BlockTaskConfig
    seed: int
    gripper: EndEffector
    block: int
    fixture: int
    T_world_fixture: np.ndarray
    records: list[BodyRecord]
    saved: int
    """In-memory state of the initial scene in ``env`` (for rendering and geometric checks)."""
    snapshot: Snapshot
    """The initial scene, rebuilt in a fresh world for every attempt (:mod:`p2p_data.sim.world`)."""
    workspace: Workspace = field(default_factory=Workspace)

    @property
    def target(self) -> int:
        """The body to pick and place."""
        return self.block

    @property
    def T_world_seated(self) -> np.ndarray:
        """The block's goal pose (4x4)."""
        return self.T_world_fixture @ seated_block_pose()

    @property
    def capture_centre(self) -> np.ndarray:
        """(3,) point (m) the captures look at: the task's scene centre."""
        return np.asarray(self.config.scene_centre, dtype=float)

    @property
    def object_mesh(self) -> trimesh.Trimesh:
        """The L-block in its own frame (m)."""
        return block_mesh()

    @property
    def placement_cone(self) -> tuple[np.ndarray, np.ndarray, float, float | None]:
        """Where the object goes and the directions it can go in by (ground truth): the
        seated pose's origin (3,), the slot's opening axis (3,), a 30 degree half angle,
        and no bound on z."""
        return self.T_world_seated[:3, 3], -self.T_world_fixture[:3, 2], 30.0, None

    def target_arrays(self) -> dict[str, np.ndarray]:
        return {"target/T_world_fixture": self.T_world_fixture,
                "target/T_world_goal": self.T_world_seated}

    def task_state(self) -> dict:
        return {"fixture_pose": self.T_world_fixture.tolist(),
                "target_block_pose": self.T_world_seated.tolist(),
                "distribution": self.config.distribution}

    def evaluate(self, ex: Execution, env: SimEnv) -> Outcome:
        """Score an execution that ran in ``env`` (a rebuild of this scene)."""
        return evaluate_block(self, ex, env)


def sample_fixture_pose(rng: np.random.Generator, distribution: str, p: FixtureParams
                        ) -> np.ndarray:
    """A fixture pose ``T_world_fixture`` from the ranges in the module docstring."""
    tilt = ID_TILT if distribution == "id" else OOD_TILT
    corners = fixture_mesh(p).vertices
    while True:
        euler = sample_euler(rng, tilt, tilt, ((-PI, PI),))
        position = (rng.uniform(0.35, 0.65), rng.uniform(0.10, 0.35), rng.uniform(0.12, 0.22))
        T = make_transform(euler_to_matrix(euler), position)
        if transform_points(T, corners)[:, 2].min() >= 0.01:
            return T


def build_block_scene(env: SimEnv, cfg: BlockTaskConfig, seed: int) -> BlockScene:
    """Add table, block, fixture and gripper to an empty ``env`` for episode ``seed``."""
    rng = np.random.default_rng(seed)
    table = env.add_box(TABLE_HALF, make_transform(translation=(0.5, 0.0, -TABLE_HALF[2])),
                        rgba=(0.55, 0.45, 0.35, 1.0))
    x, y, yaw = rng.uniform(0.35, 0.65), rng.uniform(-0.35, -0.15), rng.uniform(-PI, PI)
    T_block = make_transform(euler_to_matrix((0.0, 0.0, yaw)), (x, y, BLOCK_HEIGHT / 2))
    block = add_block(env, T_block)
    T_fix = sample_fixture_pose(rng, cfg.distribution, cfg.fixture)
    fixture = add_fixture(env, cfg.fixture, T_fix)
    gripper = make_end_effector(cfg.end_effector, env)
    env.settle(max_steps=480)
    bm, fm = block_mesh(), fixture_mesh(cfg.fixture)
    records = [record(env, table, "table", "table", np.array([-np.array(TABLE_HALF),
                                                               TABLE_HALF])),
               record(env, block, "block", "l-block", bm.bounds),
               record(env, fixture, "fixture", "l-fixture", fm.bounds)]
    return BlockScene(env, cfg, seed, gripper, block, fixture, T_fix, records,
                      env.client.saveState(), env.snapshot())


def block_grasps() -> list[np.ndarray]:
    """The four top grasps ``T_block_G`` across one arm of the L (see module docstring)."""
    z_top = BLOCK_HEIGHT / 2 - GRASP_DEPTH
    down = np.array([0.0, 0.0, -1.0])
    out = []
    for centre, closing in (((GRASP_ALONG_ARM, 0.0), (0.0, 1.0, 0.0)),
                            ((0.0, GRASP_ALONG_ARM), (1.0, 0.0, 0.0))):
        for sign in (1.0, -1.0):
            y = sign * np.array(closing)
            R = np.column_stack([np.cross(y, down), y, down])
            out.append(make_transform(R, (*centre, z_top)))
    return out


def oracle_attempt(scene: BlockScene) -> Attempt:
    """The demonstrator's attempt from the ground-truth block and fixture poses (of the
    scene's initial state, which this restores)."""
    scene.env.client.restoreState(scene.saved)
    T_block0 = scene.env.pose(scene.block)
    T_goal = scene.T_world_seated @ make_transform(translation=(0.0, 0.0, 0.001))
    demos = {"suction": lambda: suction_demo(T_block0, T_goal),
             "parallel-jaw": lambda: _jaw_demo(scene, T_block0, T_goal)}
    return demos[scene.config.end_effector]()


def suction_demo(T_block0: np.ndarray, T_goal: np.ndarray) -> Attempt:
    """The cup at :data:`SUCTION_POINT` on the top face, inserted along the goal's ``-z``
    (the slot normal, into the slot) with the camera side up, released at ``T_goal``."""
    a_insert = -T_goal[:3, 2]
    cup = transform_points(T_goal, np.array([[*SUCTION_POINT, BLOCK_HEIGHT / 2]]))[0]
    T_place = make_transform(insertion_rotation(a_insert), cup)
    T_pick = T_block0 @ invert_transform(T_goal) @ T_place
    return Attempt(T_pick, a_insert, T_place)


def _jaw_demo(scene: BlockScene, T_block0: np.ndarray, T_goal: np.ndarray) -> Attempt:
    backoff = scene.config.attempt.backoff
    candidates = []
    for T_block_G in block_grasps():
        T_pick, T_place = T_block0 @ T_block_G, T_goal @ T_block_G
        a_insert = T_place[:3, 2].copy()
        T_pre = T_place.copy()
        T_pre[:3, 3] -= backoff * a_insert
        ok = all(gripper_free(scene.env, scene.gripper, T, 0.036, (scene.block,),
                              scene.config.attempt.contact_tol) for T in (T_pick, T_place, T_pre))
        candidates.append((not ok, -T_place[2, 0], Attempt(T_pick, a_insert, T_place)))
    candidates.sort(key=lambda c: (c[0], c[1]))
    return candidates[0][2]


def evaluate_block(scene: BlockScene, ex: Execution, env: SimEnv) -> Outcome:
    """Score an execution (run in ``env``) against the module docstring's success conditions."""
    if ex.failure:
        return Outcome.fail(ex.failure, detail=ex.detail)
    T_final, T_goal = env.pose(scene.block), scene.T_world_seated
    pos_err, rot_err = pose_error(T_final, T_goal)
    yaw_err = abs((matrix_to_euler(T_final[:3, :3])[2] - matrix_to_euler(T_goal[:3, :3])[2]
                   + PI) % (2 * PI) - PI)
    xy_err = float(np.linalg.norm(T_final[:2, 3] - T_goal[:2, 3]))
    details = {"pos_error": pos_err, "rot_error_deg": rot_err, "xy_error": xy_err,
               "yaw_error_deg": float(np.degrees(yaw_err)),
               "ravens_success": bool(xy_err < 0.02 and np.degrees(yaw_err) < 15.0),
               "stopped_short": ex.stopped_early}
    if not ex.settled:
        return Outcome(0, "unstable", details)
    cfg = scene.config
    if pos_err <= cfg.pos_tol and rot_err <= cfg.rot_tol_deg:
        return Outcome(1, "success", details)
    return Outcome(0, "pose_mismatch", details)


BLOCK_VIEW_TARGET = (0.5, 0.225, 0.15)
"""Centre of the fixture position range (m): where placement views look (a task constant,
not the episode's fixture)."""


class BlockInsertion(Task):
    """The ``block-insertion`` task (module docstring): ID or OOD fixture tilts, one stored
    demonstration per episode."""

    name = "block-insertion"
    config_type = BlockTaskConfig
    settings = ("id", "ood", "id-parallel-jaw", "ood-parallel-jaw")
    default_attempts = 1
    max_attempts = 1
    learns_from_demos = True
    directions = DirectionCone((0.0, 0.0, -1.0), 88.0, 128, refine_rounds=4)
    views_hide_support = True
    views_on_content = True
    top_down = TopDownBounds((0.25, 0.75), (-0.5, 0.5), (0.0, 0.3), 0.003125)
    press = 0.03
    seat_capture_scale = 4
    object_volume = (48, 0.004)
    target_label = "fixture"
    support_z = 0.0

    def capture(self) -> CaptureConfig:
        return CaptureConfig()

    def config(self, setting: str, capture: CaptureConfig, sim: SimConfig, test_set: str = "",
               ycb_root: str = "") -> BlockTaskConfig:
        require(not test_set and not ycb_root, "block insertion has no object sets: drop "
                "--test-set and --ycb-root")
        distribution, ee = parse_setting(setting)
        return BlockTaskConfig(distribution=distribution,  # type: ignore[arg-type]
                               end_effector=ee, capture=capture, sim=sim)

    def build_scene(self, env: SimEnv, config: BlockTaskConfig, seed: int,
                    library: object = None) -> BlockScene:
        return build_block_scene(env, config, seed)

    def library(self, config: BlockTaskConfig) -> None:
        return None

    def target_specs(self) -> list[ArraySpec]:
        return [ArraySpec("target/T_world_fixture", (4, 4), "float64", "m",
                          "pose of the L-fixture"),
                ArraySpec("target/T_world_goal", (4, 4), "float64", "m",
                          "the block's seated goal pose in the fixture")]

    def stored_attempts(self, scene: BlockScene, n: int, rng: np.random.Generator
                        ) -> list[tuple[Attempt, Outcome]]:
        """The demonstrator's attempt and its outcome (``n`` is 1)."""
        attempt = oracle_attempt(scene)
        return [(attempt, run_attempt(scene, attempt))]

    def demonstration(self, scene: BlockScene) -> Attempt:
        return oracle_attempt(scene)

    def view_target(self, target: dict[str, np.ndarray]) -> np.ndarray:
        return np.asarray(BLOCK_VIEW_TARGET, dtype=float)

    def target_box(self, arrays: dict[str, np.ndarray]) -> OrientedBox:
        """The fixture body's bounding box, from the episode's ``bodies/*`` arrays."""
        slot = int(np.flatnonzero(arrays["bodies/kind"] == BODY_KINDS.index("fixture"))[0])
        centre = make_transform(translation=arrays["bodies/centre"][slot])
        return OrientedBox(arrays["bodies/T_world_body"][slot] @ centre,
                           arrays["bodies/half_extents"][slot])

    def stored_object_mesh(self, task_state: dict, library: object) -> trimesh.Trimesh:
        return block_mesh()
