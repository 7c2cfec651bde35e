"""Everything the Pick2Place policy scores for one episode: grasps, object TSDF, views.

From an :class:`p2p_data.tasks.agent_input.AgentInput`:

1. the object's **shell** from the object view (``oracle``: the true mesh ray-cast through the
   mask; ``learned``: the UNet of a shell checkpoint), and its **TSDF**
   (:mod:`p2p_models.object.tsdf`);
2. the **picks** on the shell, of the scene's end effector (``AgentInput.end_effector``),
   each giving one object orientation per view. Parallel jaw: up to ``grasps.k`` diverse
   antipodal grasps (:mod:`p2p_models.object.grasps`; by default 72, approach rotations
   every 10 degrees about the closing axis, with the task's grasp settings; where
   placements must stand, also at the direction prior's tilts below the horizontal:
   :meth:`CandidateConfig.for_task`). Suction: the best sealing point near the
   centre with 72 rolls about its normal, every 5 degrees
   (:mod:`p2p_models.object.suction_grasps`). Either way 72 picks: the paper's "72 object
   orientations";
3. the **scene representation** fitted to the 24 captures (``tsdf``: open3d's fused TSDF;
   ``nerf``: :mod:`p2p_models.scene.nerf`), and the **insertion directions**, evenly in a
   cone (:func:`p2p_models.scene.views.insertion_directions`) whose axis and width are
   task priors: shelf, 16 directions into the shelf (+y), 0-40 degrees downwards, +-20 of azimuth;
   block insertion, 128 directions within 88 degrees of straight down (ID slots tilt 4-46
   degrees from vertical, OOD 51-83), refined around the best-scoring ones in 4 rounds
   (:mod:`p2p_models.pick2place.refinement`), since a steep slot must be entered within a
   few degrees of its normal;
4. the **views**: depth rendered along each direction from ``view_distance`` m behind the
   task's view target (:mod:`p2p_models.scene.views`), at the captures' intrinsics. By
   default that distance is the TSDF's voxel edge times the focal length (px), so that a
   pixel spans one voxel at the target: the object encoder and the view encoder both
   downsample by 4, so the object's kernel then has the scene's scale and the
   cross-correlation matches shapes at their true size (with 8 mm voxels seen from 0.4 m,
   the kernel drew the object at half the scene's scale). That scale holds at the target
   only: with ``view_on_content`` the views look at the captured content above the support
   away from the object (:func:`p2p_models.scene.views.content_centre`; block insertion:
   the fixture) rather than the task's fixed target, so the content is ``view_distance``
   m from every camera (block insertion's slot 0.395-0.408 m, against 0.26-0.53 m from a
   fixed target 0.416 m back).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
import torch

from p2p_data.camera import Intrinsics, depth_to_world_points
from p2p_data.config import require
from p2p_data.errors import UserError
from p2p_data.geometry import invert_transform
from p2p_data.sim.captures import CaptureSet
from p2p_data.tasks import get_task
from p2p_data.tasks.agent_input import AgentInput
from p2p_models.object.grasps import Grasp, GraspConfig, sample_grasps, thinned
from p2p_models.object.predictors import check_shell, shell_factory
from p2p_models.object.shell import Shell, ShellPredictor, clip_below, reconstruct
from p2p_models.object.suction_grasps import SuctionGraspConfig, sample_suction_grasps
from p2p_models.object.tsdf import ObjectTSDF, TSDFConfig, shell_tsdf
from p2p_models.pick2place.policy import grasp_tsdfs
from p2p_models.pick2place.seat_search import SeatSearchConfig
from p2p_models.pick2place.standing import centred_hull, placement_margin, stands
from p2p_models.scene.representation import SceneRepresentation, TSDFScene, TSDFSceneConfig
from p2p_models.scene.views import content_centre, hide_below, insertion_directions, view_pose

DEFAULT_GRASPS = GraspConfig(rotations=36, k=72, min_angle_deg=8.0)
"""Pick2Place's parallel-jaw sampler: 72 grasps, approaches every 10 degrees."""

PATCH_DISTANCE = 1.5
"""Metres back along ``-d`` of the narrow seating view (rays within 3 degrees of ``d``)."""
SEAT_BLOCKS = 400000
"""Voxel blocks the fine seating scene may allocate (:attr:`Candidates.seat_scene`)."""

PATCH_SIZE = 0.24
"""Width (m) the seating view covers at the placement (the largest object is 0.2 m)."""
PATCH_PIXELS = 96
SUPPORT_CLIP = 0.002
"""Metres under the support's plane that a shell lying on it is cut
(:attr:`CandidateConfig.shell_on_support`): the true shell never reaches it (objects rest
on the plane within pybullet's contact tolerance), so the cut leaves it as it is."""
FLOOR_BELOW = 0.004
FLOOR_ABOVE = 0.008
"""Metres under and over a target region's floor that a pixel's perceived surface may lie to
count as the floor (:attr:`CandidateConfig.places_on_floor`): the fused scene errs by ~3 mm,
and a flat object lying on the board rises a few millimetres."""
SUPPORT_MARGIN = 0.005
"""Metres above the support below which a view hiding the support shows nothing."""


def _view_depth(scene: SceneRepresentation, intr: Intrinsics, T_world_V: np.ndarray,
                floor_z: float | None) -> np.ndarray:
    depth = scene.render_depth(intr, T_world_V).astype(np.float32)
    return depth if floor_z is None else hide_below(depth, intr, T_world_V, floor_z)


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
class RefineConfig:
    """How the directions are refined (:mod:`p2p_models.pick2place.refinement`); ``rounds``
    0: not at all."""

    rounds: int = 4
    keep: int = 3
    ring: int = 6
    step_deg: float = 6.0
    max_z: float | None = None
    """World z bound of the new directions (the task's cone's, e.g. never upward)."""

    def __post_init__(self) -> None:
        require(self.rounds >= 0 and self.keep >= 1 and self.ring >= 3,
                "rounds must be >= 0, keep >= 1 and ring >= 3")
        require(0 < self.step_deg <= 30, f"step_deg must be in (0, 30], got {self.step_deg}")

    @property
    def extra_views(self) -> int:
        return self.rounds * self.keep * self.ring


@dataclass(frozen=True)
class CandidateConfig:
    """How an episode's candidates are made (module docstring)."""

    directions: DirectionPrior
    grasps: GraspConfig = field(default_factory=lambda: DEFAULT_GRASPS)
    suction: SuctionGraspConfig = field(default_factory=SuctionGraspConfig)
    refine: RefineConfig = field(default_factory=lambda: RefineConfig(rounds=0))
    tsdf: TSDFConfig = field(default_factory=TSDFConfig)
    shell: str = "oracle"
    shell_checkpoint: str | None = None
    scene: str = "tsdf"
    view_distance: float | None = None
    """Metres from the view target back along ``-d`` to each view's camera; None: the TSDF's
    voxel edge times the views' focal length (module docstring, step 4)."""
    press: float = 0.0
    """How far (m) past the expected contact the placement goes (the task's
    :attr:`p2p_data.tasks.base.Task.press`: its guarded insertion stops at the real one)."""
    hide_support: bool = False
    """Placement views leave out the support surface, everything below ``SUPPORT_MARGIN``
    above it (module docstring, step 4); the seating view still sees it."""
    view_on_content: bool = False
    """Views look at the captured content above the support away from the object
    (:func:`p2p_models.scene.views.content_centre`), not at the task's view target, so the
    content sits ``view_distance`` m from every view's camera (module docstring, step 4)."""
    places_on_floor: bool = False
    """Placements are ranked only at pixels that see the target region's floor
    (:attr:`p2p_data.tasks.base.Task.places_on_floor`; :data:`FLOOR_BELOW` under it to
    :data:`FLOOR_ABOVE` over it)."""
    distinct_places: bool = False
    """Where no ranked placement is admissible, each (view, pixel) is ranked again with its
    best grasp only (:attr:`p2p_data.tasks.base.Task.distinct_places`)."""
    shell_on_support: bool = False
    """The shell is cut ``SUPPORT_CLIP`` m under the support's plane
    (:attr:`p2p_data.tasks.base.Task.shell_on_support`,
    :func:`p2p_models.object.shell.clip_below`)."""
    seat_search: SeatSearchConfig | None = None
    """Where the task captures finer for seating (:attr:`p2p_data.tasks.base.Task.
    seat_capture_scale`), how the chosen placement is seated on that finer scene
    (:mod:`p2p_models.pick2place.seat_search`); None: it is seated on the views' scene."""
    placed_support: float | None = None
    """Parallel jaw: only grasps whose placement of the modelled object stands this many m
    inside its base along at least one of the coarse directions are chosen
    (:mod:`p2p_models.pick2place.standing`; :attr:`p2p_data.tasks.base.Task.placed_support`);
    None: grasps are chosen without it."""

    def __post_init__(self) -> None:
        check_shell(self.shell, self.shell_checkpoint)
        require(self.scene in ("tsdf", "nerf"), f"scene must be 'tsdf' or 'nerf', got "
                f"{self.scene!r}")
        require(self.view_distance is None or 0.1 <= self.view_distance <= 2.0,
                "view_distance must be in [0.1, 2] m")
        require(self.placed_support is None or 0.0 <= self.placed_support <= 0.05,
                "placed_support must be None or in [0, 0.05] m")
        require(0.0 <= self.press <= 0.1, f"press must be in [0, 0.1] m, got {self.press}")

    @classmethod
    def for_task(cls, task: str, **changes: object) -> CandidateConfig:
        """The defaults with the task's insertion-direction prior
        (:attr:`p2p_data.tasks.base.Task.directions`) and grasp settings
        (:attr:`p2p_data.tasks.base.Task.grasp_settings`); where placements must stand
        (:attr:`p2p_data.tasks.base.Task.placed_support`), grasps also approach at the
        prior's tilts (:func:`approach_tilts`)."""
        spec = get_task(task)
        c = spec.directions
        res, voxel = spec.object_volume
        prior = DirectionPrior(c.axis, c.half_angle_deg, c.n, c.max_z)
        grasps = replace(DEFAULT_GRASPS, **dict(spec.grasp_settings))
        if spec.placed_support is not None:
            grasps = replace(grasps, approach_elevations_deg=approach_tilts(prior))
        return replace(cls(prior, grasps=grasps,
                           refine=RefineConfig(rounds=c.refine_rounds, max_z=c.max_z),
                           tsdf=TSDFConfig(resolution=res, voxel_size=voxel),
                           press=spec.press, hide_support=spec.views_hide_support,
                           view_on_content=spec.views_on_content,
                           places_on_floor=spec.places_on_floor,
                           distinct_places=spec.distinct_places,
                           shell_on_support=spec.shell_on_support,
                           placed_support=spec.placed_support,
                           seat_search=SeatSearchConfig() if spec.seat_capture_scale else None),
                       **changes)

    def distance(self, intr: Intrinsics) -> float:
        """The views' distance (m) behind their target for views of intrinsics ``intr``."""
        if self.view_distance is not None:
            return self.view_distance
        return float(self.tsdf.voxel_size * intr.fy)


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
    press: float = 0.0
    """How far (m) past the expected contact placements go (:attr:`CandidateConfig.press`)."""
    floor_z: float | None = None
    """Views show nothing below this world height (m); None: everything
    (:attr:`CandidateConfig.hide_support`)."""
    seat_gap: float = 0.0
    """Extra gap (m) the seating leaves short of the expected contact
    (:attr:`p2p_data.tasks.base.Task.seat_gap`)."""
    places_on_floor: bool = False
    """Only pixels that see the target region's floor are ranked
    (:attr:`CandidateConfig.places_on_floor`)."""
    distinct_places: bool = False
    """Where no ranked placement is admissible, the best distinct places are ranked
    (:attr:`CandidateConfig.distinct_places`)."""
    side_margin: float = 0.0
    """Gap (m) a placement should leave to the scene beside it, across ``a_insert``
    (:attr:`p2p_data.tasks.base.Task.side_margin`, :func:`p2p_models.pick2place.seating.
    side_clear`); 0: none asked."""
    placed_support: float | None = None
    """Where placing must leave the object standing, how far (m) inside its base a chosen
    placement should put the modelled object's centre of mass
    (:attr:`CandidateConfig.placed_support`, :meth:`placed_margin`); None: not asked."""
    seat_captures: CaptureSet | None = None
    """The episode's finer captures (:attr:`p2p_data.tasks.agent_input.AgentInput.
    seat_captures`), where :attr:`seat_search` asks for them."""
    seat_search: SeatSearchConfig | None = None
    """How a chosen placement is seated on :attr:`seat_scene`
    (:mod:`p2p_models.pick2place.seat_search`); None: on :attr:`scene`."""
    support_z: float | None = None
    """World height (m) of the surface the object lay on when seen
    (:attr:`p2p_data.tasks.agent_input.AgentInput.support_z`)."""

    def seat_scene(self, centre: np.ndarray) -> TSDFScene | None:
        """The finer captures' surface within :attr:`SeatSearchConfig.crop` m of ``centre``
        (3,) (m, world) fused at :attr:`seat_search`'s voxel size (about 1 s on block
        insertion; all of it, 3 s); None without them."""
        if self.seat_search is None or self.seat_captures is None:
            return None
        scene = TSDFScene(TSDFSceneConfig(voxel_size=self.seat_search.voxel_size,
                                          block_count=SEAT_BLOCKS))
        scene.fit(within(self.seat_captures, centre, self.seat_search.crop))
        return scene

    @cached_property
    def seat_points(self) -> np.ndarray:
        """(N, 3) the object as its view saw it, swept down to the support it lies on (the
        shell's front, each point copied every :attr:`SeatSearchConfig.point_grid` m down
        to :attr:`support_z`: not the shell's back, which a learned shell guesses, 4-6 mm
        off on the L-block along the view's oblique rays, enough to seat it beside its
        slot), in the volume frame O (m), one a ``point_grid`` cell; without a support,
        the shell's front and back."""
        cell = self.seat_search.point_grid if self.seat_search else 0.001
        front, back = self.shell.points("world")
        if self.support_z is None:
            pts = np.concatenate([front, back])
        else:
            pts = swept_down(front, self.support_z, cell)
        T_O_world = invert_transform(self.T_world_C @ self.tsdf.T_cam_O)
        return thinned(pts @ T_O_world[:3, :3].T + T_O_world[:3, 3], cell)

    @cached_property
    def hull(self) -> np.ndarray:
        """(M, 3) the modelled object's convex hull vertices, world axes at the pick, less
        their centre of mass (:func:`p2p_models.pick2place.standing.centred_hull`, m)."""
        return centred_hull(np.concatenate(self.shell.points("world")))

    def placed_margin(self, T_pick: np.ndarray, T_place: np.ndarray) -> float:
        """How far (m) inside its base the modelled object stands when picked at ``T_pick``
        and placed at ``T_place`` (4, 4, world); negative where it tips over
        (:func:`p2p_models.pick2place.standing.placement_margin`)."""
        return placement_margin(self.hull, T_pick[:3, :3], T_place[:3, :3])

    def view_depth(self, T_world_V: np.ndarray) -> np.ndarray:
        """(H, W) float32 depth (m) of a placement view at ``T_world_V``, 0 = nothing (and
        nothing below :attr:`floor_z`)."""
        return _view_depth(self.scene, self.intrinsics, T_world_V, self.floor_z)

    @property
    def T_world_C(self) -> np.ndarray:
        return self.shell.T_world_cam

    def render(self, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(T_world_V, depth (H, W))`` of one more view, along ``d``."""
        T = view_pose(self.view_target, d, self.view_distance)
        return T, self.view_depth(T)

    def render_patch(self, centre: np.ndarray, d: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, Intrinsics]:
        """``(T_world_P, depth (H, W), intrinsics)``: a narrow view along ``d`` with
        ``centre`` (3,) on its axis, ``PATCH_DISTANCE`` m back, ``PATCH_SIZE`` m across there
        (nearly parallel rays, for seating a placement:
        :func:`p2p_models.object.conversion.seat_along`)."""
        T = view_pose(centre, d, PATCH_DISTANCE)
        fov = float(np.degrees(2 * np.arctan(PATCH_SIZE / 2 / PATCH_DISTANCE)))
        intr = Intrinsics.from_fov(PATCH_PIXELS, PATCH_PIXELS, fov)
        return T, self.scene.render_depth(intr, T), intr


def approach_tilts(prior: DirectionPrior, step_deg: float = 5.0) -> tuple[float, ...]:
    """The prior's directions' angles below the horizontal (degrees, ascending), rounded to
    ``step_deg``, once each: the approaches whose grasps keep the object's rest when placed
    along them (:mod:`p2p_models.object.grasps`, step 3). The shelf: 0, 5, ..., 35."""
    down = np.degrees(np.arcsin(np.clip(-prior.directions()[:, 2], 0.0, 1.0)))
    return tuple(float(e) for e in np.unique(np.round(down / step_deg) * step_deg))


def pick_candidates(shell: Shell, inp: AgentInput, cfg: CandidateConfig,
                    rng: np.random.Generator) -> list[Grasp]:
    """The picks of the scene's end effector on ``shell`` (module docstring, step 2)."""
    keep = None
    if cfg.placed_support is not None:
        keep = stands(centred_hull(np.concatenate(shell.points("world"))),
                      cfg.directions.directions(), cfg.placed_support)
    samplers = {"parallel-jaw": lambda: sample_grasps(shell, inp.support_z, rng, cfg.grasps,
                                                         inp.support_box, keep),
                "suction": lambda: sample_suction_grasps(shell, inp.support_z, rng,
                                                         cfg.suction)}
    if inp.end_effector not in samplers:
        raise UserError(f"Pick2Place has no pick sampler for the {inp.end_effector!r} end "
                        f"effector; one of {', '.join(samplers)}")
    return samplers[inp.end_effector]()


def _predictor(inp: AgentInput, cfg: CandidateConfig) -> ShellPredictor:
    make = shell_factory(cfg.shell, cfg.shell_checkpoint)
    return make(inp.truth.mesh_world, inp.object_camera.T_world_cam)


def _scene(cfg: CandidateConfig) -> SceneRepresentation:
    if cfg.scene == "tsdf":
        return TSDFScene()
    from p2p_models.scene.nerf import NeRFScene

    return NeRFScene()


def make_candidates(inp: AgentInput, cfg: CandidateConfig, rng: np.random.Generator,
                    shell_predictor: ShellPredictor | None = None, with_picks: bool = True
                    ) -> Candidates:
    """The episode's candidates (module docstring); grasp sampling draws from ``rng``.
    Without ``with_picks`` no grasp is sampled (``grasps`` empty; nothing drawn from
    ``rng``): what labelling stored attempts needs, which bring their own ``T_pick``, at a
    quarter of the cost on the shelf (8.9 s against 33.2 s for two episodes)."""
    cam = inp.object_camera
    shell = reconstruct(shell_predictor or _predictor(inp, cfg), inp.object_depth,
                        inp.object_mask, cam.intrinsics, cam.T_world_cam)
    if cfg.shell_on_support:
        shell = clip_below(shell, inp.support_z - SUPPORT_CLIP)
    tsdf = shell_tsdf(shell, cfg.tsdf)
    grasps = pick_candidates(shell, inp, cfg, rng) if with_picks else []
    volumes = (grasp_tsdfs(tsdf, grasps, cam.T_world_cam[:3, :3]) if grasps
               else torch.zeros((0, *tsdf.values.shape)))
    scene = _scene(cfg)
    scene.fit(inp.captures)
    dirs = cfg.directions.directions()
    intr = inp.captures.intrinsics
    distance = cfg.distance(intr)
    target = view_target(inp, shell, cfg)
    views = np.stack([view_pose(target, d, distance) for d in dirs])
    floor = inp.support_z + SUPPORT_MARGIN if cfg.hide_support else None
    depths = np.stack([_view_depth(scene, intr, T, floor) for T in views])
    return Candidates(shell, tsdf, grasps, volumes, scene, intr, dirs, views, depths,
                      target, distance, cfg.press, floor, get_task(inp.task).seat_gap,
                      cfg.places_on_floor, cfg.distinct_places,
                      side_margin(inp.task, cfg.shell), cfg.placed_support,
                      inp.seat_captures if cfg.seat_search else None, cfg.seat_search,
                      inp.support_z)


def within(cap: CaptureSet, centre: np.ndarray, radius: float) -> CaptureSet:
    """``cap`` with every depth pixel whose surface point lies more than ``radius`` m from
    ``centre`` (3,) (m, world) set to 0 (nothing seen there)."""
    depth = cap.depth.copy()
    for view, T in zip(depth, cap.T_world_cam, strict=True):
        points, uv = depth_to_world_points(view, cap.intrinsics, T)
        far = np.linalg.norm(points - centre, axis=1) > radius
        u, v = np.rint(uv[far]).astype(int).T
        view[v, u] = 0.0
    return replace(cap, depth=depth)


def swept_down(points: np.ndarray, floor_z: float, step: float) -> np.ndarray:
    """(M, 3) ``points`` (N, 3, world) and their copies every ``step`` m straight down to
    world height ``floor_z`` (m; a point below it is kept as it is)."""
    levels = np.arange(0.0, max(float(points[:, 2].max() - floor_z), 0.0) + step, step)
    z = points[:, 2:3] - levels[None]
    keep = (z >= floor_z - 1e-9) | (levels[None] == 0)
    out = np.broadcast_to(points[:, None], (len(points), len(levels), 3)).copy()
    out[..., 2] = np.maximum(z, np.minimum(floor_z, points[:, 2:3]))
    return out[keep]


def side_margin(task: str, shell: str) -> float:
    """The gap (m) placements of ``task`` should leave beside the object on a ``shell``
    predictor's model: the task's :attr:`p2p_data.tasks.base.Task.side_margin`, plus its
    :attr:`p2p_data.tasks.base.Task.learned_shell_margin` on a learned shell."""
    spec = get_task(task)
    return spec.side_margin + (spec.learned_shell_margin if shell == "learned" else 0.0)


def view_target(inp: AgentInput, shell: Shell, cfg: CandidateConfig) -> np.ndarray:
    """(3,) the point (m, world) the views look at: the task's view target, or with
    ``view_on_content`` the captured content's centre away from the object's shell
    (the task's target where nothing else is seen)."""
    if cfg.view_on_content:
        cap = inp.captures
        front, back = shell.points("world")
        centre = content_centre(cap.depth, cap.intrinsics, cap.T_world_cam,
                                inp.support_z + SUPPORT_MARGIN, np.concatenate([front, back]))
        if centre is not None:
            return centre
    return np.asarray(inp.view_target, float)
