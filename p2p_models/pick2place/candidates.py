"""Everything the Pick2Place policy scores for one episode: grasps, object TSDF, views.

From an :class:`p2p_data.tasks.agent_input.AgentInput`:

1. the object's **shell** from the object view (``oracle``: the true mesh ray-cast through the
   mask; ``learned``: the UNet of a shell checkpoint), and its **TSDF**
   (:mod:`p2p_models.object.tsdf`);
2. up to ``grasps.k`` diverse **grasps** on the shell (:mod:`p2p_models.object.grasps`); each gives
   one object orientation per view. The default, 72 grasps with approach rotations every
   10 degrees about the closing axis, is the paper's "72 object orientations": placing needs
   the object's full rotation within 10 degrees, which 30-degree steps rarely give;
3. the **scene representation** fitted to the 24 captures (``tsdf``: open3d's fused TSDF;
   ``nerf``: :mod:`p2p_models.scene.nerf`), and the **insertion directions**, evenly in a
   cone (:func:`p2p_models.scene.views.insertion_directions`) whose axis and width are
   task priors: shelf, 16 directions within 40 degrees of +y (into the shelf), never upward;
   block insertion, 64 directions within 60 degrees of straight down, since the fixture's
   slot can face anywhere in that cone (its tilt is the benchmark's variable) and the
   placement's rotation tolerance is 10 degrees;
4. the **views**: depth rendered along each direction from ``view_distance`` m behind the
   task's view target (:mod:`p2p_models.scene.views`), at the captures' intrinsics.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import torch

from p2p_data.camera import Intrinsics
from p2p_data.config import require
from p2p_data.tasks import get_task
from p2p_data.tasks.agent_input import AgentInput
from p2p_models.object.grasps import Grasp, GraspConfig, sample_grasps
from p2p_models.object.predictors import check_shell, shell_factory
from p2p_models.object.shell import Shell, ShellPredictor, reconstruct
from p2p_models.object.tsdf import ObjectTSDF, TSDFConfig, shell_tsdf
from p2p_models.pick2place.policy import grasp_tsdfs
from p2p_models.scene.representation import SceneRepresentation, TSDFScene
from p2p_models.scene.views import insertion_directions, view_pose


@dataclass(frozen=True)
class DirectionPrior:
    """A cone of insertion directions: ``n`` within ``half_angle_deg`` of ``axis``; world z
    at most ``max_z`` when given."""

    axis: tuple[float, float, float]
    half_angle_deg: float
    n: int
    max_z: float | None = None

    def __post_init__(self) -> None:
        require(self.n >= 1, f"directions must be >= 1, got {self.n}")
        require(0 < self.half_angle_deg <= 90, "half_angle_deg must be in (0, 90]")
        require(np.linalg.norm(self.axis) > 0, "axis must be non-zero")

    def directions(self) -> np.ndarray:
        return insertion_directions(self.axis, self.half_angle_deg, self.n, max_z=self.max_z)




@dataclass(frozen=True)
class CandidateConfig:
    """How an episode's candidates are made (module docstring)."""

    directions: DirectionPrior
    grasps: GraspConfig = field(
        default_factory=lambda: GraspConfig(rotations=36, k=72, min_angle_deg=8.0))
    tsdf: TSDFConfig = field(default_factory=TSDFConfig)
    shell: str = "oracle"
    shell_checkpoint: str | None = None
    scene: str = "tsdf"
    view_distance: float = 0.4
    """Metres from the view target back along ``-d`` to each view's camera."""

    def __post_init__(self) -> None:
        check_shell(self.shell, self.shell_checkpoint)
        require(self.scene in ("tsdf", "nerf"), f"scene must be 'tsdf' or 'nerf', got "
                f"{self.scene!r}")
        require(0.1 <= self.view_distance <= 2.0, "view_distance must be in [0.1, 2] m")

    @classmethod
    def for_task(cls, task: str, **changes: object) -> CandidateConfig:
        """The defaults with the task's insertion-direction prior
        (:attr:`p2p_data.tasks.base.Task.directions`)."""
        c = get_task(task).directions
        return replace(cls(DirectionPrior(c.axis, c.half_angle_deg, c.n, c.max_z)), **changes)


@dataclass(frozen=True, eq=False)
class Candidates:
    """One episode's inputs to the model, and what converts its maps into actions."""

    shell: Shell
    tsdf: ObjectTSDF
    grasps: list[Grasp]
    grasp_volumes: torch.Tensor
    """(K, R, R, R): the TSDF as each grasp makes it look in every insertion view."""
    scene: SceneRepresentation
    intrinsics: Intrinsics
    directions: np.ndarray
    """(V, 3) unit insertion directions (world)."""
    views: np.ndarray
    """(V, 4, 4) ``T_world_V`` of the views."""
    depths: np.ndarray
    """(V, H, W) float32 depth (m) rendered along each direction, 0 = nothing."""
    view_target: np.ndarray
    view_distance: float

    @property
    def T_world_C(self) -> np.ndarray:
        return self.shell.T_world_cam

    def render(self, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(T_world_V, depth (H, W))`` of one more view, along ``d``."""
        T = view_pose(self.view_target, d, self.view_distance)
        return T, self.scene.render_depth(self.intrinsics, T)


def _predictor(inp: AgentInput, cfg: CandidateConfig) -> ShellPredictor:
    make = shell_factory(cfg.shell, cfg.shell_checkpoint)
    return make(inp.truth.mesh_world, inp.object_camera.T_world_cam)


def _scene(cfg: CandidateConfig) -> SceneRepresentation:
    if cfg.scene == "tsdf":
        return TSDFScene()
    from p2p_models.scene.nerf import NeRFScene

    return NeRFScene()


def make_candidates(inp: AgentInput, cfg: CandidateConfig, rng: np.random.Generator,
                    shell_predictor: ShellPredictor | None = None) -> Candidates:
    """The episode's candidates (module docstring); grasp sampling draws from ``rng``."""
    cam = inp.object_camera
    shell = reconstruct(shell_predictor or _predictor(inp, cfg), inp.object_depth,
                        inp.object_mask, cam.intrinsics, cam.T_world_cam)
    tsdf = shell_tsdf(shell, cfg.tsdf)
    grasps = sample_grasps(shell, inp.support_z, rng, cfg.grasps)
    volumes = (grasp_tsdfs(tsdf, grasps, cam.T_world_cam[:3, :3]) if grasps
               else torch.zeros((0, *tsdf.values.shape)))
    scene = _scene(cfg)
    scene.fit(inp.captures)
    dirs = cfg.directions.directions()
    views = np.stack([view_pose(inp.view_target, d, cfg.view_distance) for d in dirs])
    intr = inp.captures.intrinsics
    depths = np.stack([scene.render_depth(intr, T) for T in views]).astype(np.float32)
    return Candidates(shell, tsdf, grasps, volumes, scene, intr, dirs, views, depths,
                      np.asarray(inp.view_target, float), cfg.view_distance)
