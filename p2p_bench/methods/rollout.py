"""One decision of any method and its execution in the simulator, for evaluation and
exploration.

:func:`rollout` builds the task scene of an episode seed, gives the agent what it may see
(:mod:`p2p_data.tasks.agent_input`) and asks its decider (:data:`Decider`) for an attempt.
Pick2Place's decider (:func:`model_decider`) makes the episode's candidates
(:mod:`p2p_models.pick2place.candidates`), ranks every placement with the model
(:func:`p2p_models.pick2place.policy.rank_placements`) and takes the best one the task's
workspace admits (the limited-workspace ball: the gripper's TCP at
pick and at place inside it) that, where the task's instruction is a target region (the
shelf), puts the object as the agent models it (its TSDF's inside voxels) inside the region
(:func:`in_region`), or, with probability ``epsilon``, a uniformly random valid
pixel of a random (view, grasp) map (exploration). The attempt then runs in a world rebuilt
from the scene's snapshot (:func:`p2p_data.tasks.run_attempt`).

Directions are refined coarse to fine where the task asks for it
(:mod:`p2p_models.pick2place.refinement`): Pick2Place scores the coarse views, renders
rings of new views around its best directions, and ranks the placements of its 16
best-scoring views.

The rungs above the method, on the same seeds:

* ``oracle`` (:func:`demonstrator_decider`): the task's demonstrator, from ground truth
  (``AgentInput.truth.demonstration``); what the task allows at all.
* ``oracle-choice`` (:func:`oracle_choice_decider`): ground truth choosing among
  Pick2Place's own candidates (the same picks, coarse views, refinement and placement
  rule). Block insertion: :mod:`p2p_models.pick2place.ground_truth` scores the views and
  the placements by how near they put the object to the goal. The shelf, with no goal
  pose: :func:`proposed_placements` draws ``ORACLE_PROPOSALS`` seated placements from the
  (view, grasp, pixel) triples of a pixel tier and the task's ground-truth chooser picks
  one (:func:`_truth_choice`). The ceiling of the action
  space: no trained model choosing among these candidates can beat it (up to the walls'
  guidance of a block released near the slot).

``decision_s`` is the agent's time from its input to its action: shell, TSDF, grasps, scene
fit, views and scoring; not the simulator's rendering of the captures.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.camera import depth_to_world_points
from p2p_data.errors import UserError
from p2p_data.geometry import OrientedBox, invert_transform, transform_points
from p2p_data.sim.attempt import Attempt, Outcome
from p2p_data.sim.workspace import Workspace
from p2p_data.sim.world import SimEnv
from p2p_data.tasks import TaskConfig, build_scene, run_attempt
from p2p_data.tasks.agent_input import AgentInput, from_scene
from p2p_models.object.conversion import object_rotation, pixel_ray, place_from_pixel
from p2p_models.object.shell import ShellPredictor
from p2p_models.object.tsdf import ObjectTooLarge
from p2p_models.pick2place.candidates import (
    FLOOR_ABOVE,
    FLOOR_BELOW,
    CandidateConfig,
    Candidates,
    RefineConfig,
    make_candidates,
)
from p2p_models.pick2place.ensemble import PlaceModel
from p2p_models.pick2place.ground_truth import GoalScorer
from p2p_models.pick2place.labels import CLEARANCE
from p2p_models.pick2place.policy import (
    Placement,
    best_feasible,
    rank_placements,
    score_maps,
)
from p2p_models.pick2place.refinement import model_view_scores, refine, top_views
from p2p_models.pick2place.seat_search import seat_search
from p2p_models.pick2place.seating import rests_low, seat, side_clear

POLICY_STREAM = 0x706F6C31
"""Second word of the policy's Generator seed (grasp sampling, exploration)."""
NO_PLACEMENT = "no_feasible_placement"
"""The reason recorded when no ranked placement is admissible (or no grasp was found)."""
REGION_TOL = 0.005
"""Metres the modelled object may stick out of an instruction's target region (the shelf's
``region_tol``)."""
OBJECT_TOO_LARGE = "object_exceeds_volume"
"""The reason recorded when the object does not fit Pick2Place's TSDF volume
(:class:`p2p_models.object.tsdf.ObjectTooLarge`): the policy cannot act on it, a failure."""


@dataclass(frozen=True, eq=False)
class Choice:
    """A decider's action, whether it explored, and (Pick2Place) the placement and the
    candidates it came from."""

    attempt: Attempt | None
    explored: bool = False
    placement: Placement | None = None
    candidates: Candidates | None = None
    reason: str = NO_PLACEMENT
    """Why there is no attempt, when there is none."""


Decider = Callable[[AgentInput, Workspace, np.random.Generator], Choice]
"""Chooses an episode's action from what the agent sees, under the task's workspace."""


@dataclass(frozen=True, eq=False)
class Rollout:
    """One episode's decision and outcome."""

    seed: int
    agent_input: AgentInput
    choice: Choice
    outcome: Outcome | None
    reason: str
    decision_s: float

    @property
    def success(self) -> bool:
        return self.outcome is not None and self.outcome.reward == 1


def admissible(workspace: Workspace):
    """The constraint of a workspace on placements: TCP inside at pick and at place."""
    def ok(p: Placement) -> bool:
        return bool(workspace.contains(np.stack([p.T_pick[:3, 3], p.T_place[:3, 3]])).all())
    return ok


def in_region(c: Candidates, region: OrientedBox | None, swept: bool = False):
    """Whether a placement puts the object, as the agent models it (its TSDF's inside
    voxels, grown by one voxel edge: :func:`admitted_half`), inside ``region`` (within the
    task's tolerance; always, without a region);
    ``swept``: whether some shift along its ``a_insert`` would (:func:`shift_range`), the
    test a placement must pass before seating, which moves it only along ``a_insert``."""
    inside = c.tsdf.inside_points()

    def ok(p: Placement) -> bool:
        if region is None:
            return True
        T_box_world = invert_transform(region.T_world_box)
        local = transform_points(T_box_world @ p.T_world_O, inside)
        half = admitted_half(c, region)
        if not swept:
            return bool((np.abs(local) <= half).all())
        low, high = shift_range(local.min(axis=0), local.max(axis=0),
                                T_box_world[:3, :3] @ p.a_insert, half)
        return bool(low <= high)
    return ok


def admitted_half(c: Candidates, region: OrientedBox) -> np.ndarray:
    """(3,) half extents (m, the region's frame) that the modelled object's inside-voxel
    centres must keep within: the region's, plus ``REGION_TOL``, less one voxel edge. The
    object's surface lies up to about a voxel past the centres of the voxels inside it; on
    the true shell, at the placements round 10's checkpoint chose in 4 fully accessible test
    episodes that ended ``outside_target`` (9, 10, 26, 31), the true hull reached 3.3-9.1 mm
    past them out of the region's open front, while the centres kept within the 5 mm
    tolerance."""
    return region.half_extents + REGION_TOL - c.tsdf.config.voxel_size


def shift_range(lo: np.ndarray, hi: np.ndarray, d: np.ndarray, half: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """``(t_min, t_max)``, each (...): the shifts t (m) along the unit direction ``d`` (3,)
    that put a point set whose per-axis least and greatest coordinates are ``lo`` and
    ``hi`` (..., 3) inside the box of half extents ``half`` (3,), all in the box's frame;
    no shift does where ``t_min > t_max``."""
    d = np.asarray(d, float)
    flat = np.abs(d) < 1e-12
    safe = np.where(flat, 1.0, d)
    a, b = (-half - lo) / safe, (half - hi) / safe  # the bounds of t from each face
    low, high = np.where(d > 0, a, b), np.where(d > 0, b, a)
    fits = (lo >= -half) & (hi <= half)  # along an axis d does not move: as it lies
    low = np.where(flat, np.where(fits, -np.inf, np.inf), low)
    high = np.where(flat, np.where(fits, np.inf, -np.inf), high)
    return low.max(axis=-1), high.min(axis=-1)


REGION_TOP = 2000
"""Placements ranked where a target region constrains the choice: the best few hundred can
lie at one spot of the region's edge that seating slides out of (an untrained model's 200
best did, on one training scene)."""


def region_pixels(c: Candidates, region: OrientedBox | None, swept: bool = False
                  ) -> np.ndarray | None:
    """(V, K, H, W) bool: for each view, grasp and pixel, whether the placement there (as
    :func:`p2p_models.object.conversion.place_from_pixel` makes it, before seating) puts the
    object as the agent models it inside ``region``, or, ``swept``, would with some shift
    along the view's direction (as seating moves it): :func:`in_region` for every pixel at
    once (:func:`region_masks`); None without a region. The instruction names the region,
    so ranking only these pixels uses nothing more than the agent is told."""
    masks = region_masks(c, region)
    return None if masks is None else masks[int(swept)]


def region_masks(c: Candidates, region: OrientedBox | None
                 ) -> tuple[np.ndarray, np.ndarray] | None:
    """``(as_placed, swept)``, each (V, K, H, W) bool, in one pass (:func:`region_pixels`):
    the object's extent in the region's frame is the same about every pixel's hit for one
    view and grasp, and a placement lies in the region as placed where the range of shifts
    along the view's direction that put it there (:func:`shift_range`) holds 0; None
    without a region or without grasps."""
    if region is None or not c.grasps:
        return None
    inside = c.tsdf.inside_points()
    T_box_world = invert_transform(region.T_world_box)
    half = admitted_half(c, region)
    placed = np.zeros((len(c.views), len(c.grasps), *c.depths.shape[1:]), bool)
    swept = placed.copy()
    for vi, (depth, T_world_V) in enumerate(zip(c.depths, c.views, strict=True)):
        lo, hi = _object_bounds(c, T_world_V, inside, T_box_world)
        points, uv = depth_to_world_points(depth, c.intrinsics, T_world_V)
        local = transform_points(T_box_world, points)[None]  # (1, N, 3)
        low, high = shift_range(local + lo[:, None], local + hi[:, None],
                                T_box_world[:3, :3] @ T_world_V[:3, 2], half)  # (K, N)
        uv = uv.astype(int)
        placed[vi][:, uv[:, 1], uv[:, 0]] = (low <= 0.0) & (high >= 0.0)
        swept[vi][:, uv[:, 1], uv[:, 0]] = low <= high
    return placed, swept


def floor_pixels(c: Candidates, region: OrientedBox) -> np.ndarray:
    """(V, H, W) bool: the pixels whose perceived surface lies within ``FLOOR_BELOW`` m under
    and ``FLOOR_ABOVE`` m over ``region``'s floor (its lowest corner's world z): where the
    object would be set down on the board, not on the clutter."""
    floor_z = float(region.corners()[:, 2].min())
    out = np.zeros(c.depths.shape, bool)
    for vi, (depth, T_world_V) in enumerate(zip(c.depths, c.views, strict=True)):
        points, uv = depth_to_world_points(depth, c.intrinsics, T_world_V)
        uv = uv.astype(int)
        out[vi, uv[:, 1], uv[:, 0]] = ((points[:, 2] >= floor_z - FLOOR_BELOW)
                                       & (points[:, 2] <= floor_z + FLOOR_ABOVE))
    return out


def pixel_tiers(c: Candidates, region: OrientedBox | None) -> list[np.ndarray | None]:
    """The (V, K, H, W) bool pixel sets ranked for each view and grasp, in turn: those whose
    placement lies in ``region`` as it starts (:func:`region_pixels`), then those that some
    shift along the view's direction puts there (swept: seating moves a placement along it,
    a median 5-9 cm back on the first 6 test scenes, and a large object that sticks into
    the board before seating may fit once seated); where the candidates place on the floor
    (:attr:`Candidates.places_on_floor`), both first over the pixels that see the region's
    floor (:func:`floor_pixels`); [None] without a region (every pixel that sees
    something). The swept pixels come after: ranked first, they halved round 10's
    successes on its training scenes (10 -> 5 of 32), its model having learnt from
    placements that start in the region."""
    masks = region_masks(c, region)
    if masks is None:
        return [None]
    strict, swept = masks
    if not c.places_on_floor:
        return [strict, swept]
    floor = floor_pixels(c, region)[:, None]
    return [strict & floor, swept & floor, strict, swept]


def ranked_pixels(c: Candidates, region: OrientedBox | None) -> np.ndarray | None:
    """(V, K, H, W) bool: the pixels ranked first (:func:`pixel_tiers`)."""
    return pixel_tiers(c, region)[0]


def _object_bounds(c: Candidates, T_world_V: np.ndarray, inside: np.ndarray,
                   T_box_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(K, 3) each: per grasp, the least and greatest region-frame offset of the modelled
    object's inside points from the pixel's hit, placed from view ``T_world_V``."""
    T_world_O0 = c.T_world_C @ c.tsdf.T_cam_O
    uv = (c.intrinsics.cx, c.intrinsics.cy)
    hit = T_world_V[:3, :3] @ pixel_ray(uv, c.intrinsics) + T_world_V[:3, 3]  # depth 1 m
    lo, hi = [], []
    for g in c.grasps:
        _, T_world_O = place_from_pixel(uv, 1.0, c.intrinsics, T_world_V, g.T_world_G,
                                        T_world_O0, inside, CLEARANCE)
        off = (transform_points(T_world_O, inside) - hit) @ T_box_world[:3, :3].T
        lo.append(off.min(axis=0))
        hi.append(off.max(axis=0))
    return np.array(lo), np.array(hi)


def random_placement(c: Candidates, rng: np.random.Generator) -> Placement | None:
    """A uniformly random valid pixel of a random (view, grasp) map, as a placement."""
    if not c.grasps:
        return None
    vi, gi = int(rng.integers(len(c.views))), int(rng.integers(len(c.grasps)))
    ys, xs = np.nonzero(c.depths[vi] > 0)
    if len(xs) == 0:
        return None
    k = int(rng.integers(len(xs)))
    return placement_at(c, vi, gi, (int(xs[k]), int(ys[k])))


def placement_at(c: Candidates, vi: int, gi: int, uv: tuple[int, int]) -> Placement:
    """The placement of grasp ``gi`` at pixel ``uv`` (u, v) of view ``vi`` (unscored)."""
    x, y = uv
    T_pick = c.grasps[gi].T_world_G
    T_world_O0 = c.T_world_C @ c.tsdf.T_cam_O
    T_place, T_world_O = place_from_pixel((x, y), float(c.depths[vi, y, x]), c.intrinsics,
                                          c.views[vi], T_pick, T_world_O0,
                                          c.tsdf.inside_points(), CLEARANCE)
    return Placement(float("nan"), vi, gi, (x, y), c.views[vi][:3, 2].copy(),
                     object_rotation(T_pick[:3, :3], T_place[:3, :3]), T_pick, T_place,
                     T_world_O)


def decide(model: PlaceModel, c: Candidates, workspace: Workspace,
           rng: np.random.Generator, epsilon: float = 0.0, top: int = 200,
           refine_cfg: RefineConfig | None = None, ranked_views: int = 16,
           refine_peak: bool = True, region: OrientedBox | None = None
           ) -> tuple[Placement | None, bool, Candidates]:
    """The chosen placement (module docstring), whether it was an exploratory one, and the
    candidates it indexes (with the refined views, restricted to the ``ranked_views`` best,
    when ``refine_cfg`` has rounds); ``refine_peak``: positions refined within the map's
    grid cell (:func:`p2p_models.pick2place.policy.refined_pixel`); with a target
    ``region``, only pixels whose placement the region may admit are ranked
    (:func:`pixel_tiers`), at whole pixels (a refined position leaves
    the pixel the region admitted: on the round-2 shelf checkpoint's best 400 it put every
    one outside the region), and the
    choice is the best one in the region once seated. Where the candidates say so,
    the region's floor is ranked first (:func:`ranked_pixels`), the whole region only where
    no placement on the floor is admissible (3 of round 0's 32 training scenes and 6 of the
    first 13 test scenes had none with round 10's checkpoint); in each, the placements that
    start in the region first, then those that seating may put there (:func:`pixel_tiers`);
    and in each of those, where none of the ``REGION_TOP`` is admissible, the best of as
    many distinct places, each with its best grasp (:attr:`Candidates.distinct_places`)."""
    if epsilon > 0 and rng.random() < epsilon:
        return random_placement(c, rng), True, c
    kernels = model.object(c.grasp_volumes) if c.grasps else None
    if refine_cfg is not None and refine_cfg.rounds and kernels is not None:
        c, scores = refine(c, model_view_scores(model, kernels), refine_cfg)
        c = top_views(c, scores, ranked_views)
    ws, inside = admissible(workspace), in_region(c, region)
    maps = (score_maps(model, c.depths, kernels)
            if region is not None and kernels is not None else None)  # every tier ranks them

    def ranked(pixels: np.ndarray | None, distinct: bool = False) -> list[Placement]:
        return rank_placements(model, c.depths, c.views, c.intrinsics, c.grasps, c.tsdf,
                               c.T_world_C, top=top if region is None else REGION_TOP,
                               clearance=CLEARANCE, volumes=c.grasp_volumes,
                               kernels=kernels, refine_peak=refine_peak and region is None,
                               pixels=pixels, one_grasp_per_pixel=distinct, maps=maps)
    if region is None:  # seated by _choice
        return best_feasible(ranked(None), lambda p: ws(p) and inside(p)), False, c
    return _region_choice(ranked, c, region, lambda p: ws(p) and inside(p)), False, c


def _region_choice(ranked: Callable[[np.ndarray | None, bool], list[Placement]],
                   c: Candidates, region: OrientedBox, ok: Callable[[Placement], bool]
                   ) -> Placement | None:
    """:func:`decide`'s choice where a target region constrains it: the first placement
    that ``ok`` admits once seated and that :func:`settles` (:func:`_first_seated`), of
    ``ranked(pixels, distinct)``, over :func:`pixel_tiers` in turn, each at every grasp
    then at distinct places, as the candidates say (:func:`decide`'s docstring); where none
    settles in any, the fallback of the first that admits one. Once one is admitted, at
    most ``SEAT_BUDGET`` more placements are seated in all (each a render of the scene);
    until then, as many as it takes."""
    prefer, fallback, budget = settles(c, region), None, SeatBudget(SEAT_BUDGET)
    for pixels in pixel_tiers(c, region):
        for distinct in (False, True)[:1 + c.distinct_places]:
            if budget.armed and budget.left <= 0:
                return fallback
            chosen, settled = _first_seated(ranked(pixels, distinct), c, ok, prefer, budget)
            if settled:
                return chosen
            fallback = chosen if fallback is None else fallback
    return fallback


SEAT_BUDGET = 600
"""Placements :func:`_region_choice` seats at most, over every tier, once it has a
fallback (about 5 ms each: a narrow render of the scene). Searching every tier for one
that settles, unbounded, seated 4560 on a test scene (episode 2) where none did, 27 of its
decision's 41 s."""


@dataclass
class SeatBudget:
    """How many more placements a decision may seat (:data:`SEAT_BUDGET`) once ``armed``:
    once some placement is admitted (the fallback)."""

    left: int
    armed: bool = False


SIDE_LOOK = 50
"""Admissible placements, best first, searched for one that :func:`settles` accepts before
the best admissible one is taken as it is (:func:`_first_seated`)."""


def settles(c: Candidates, region: OrientedBox | None) -> Callable[[Placement], bool]:
    """Whether a seated placement looks set to stay where it is put, as the agent models
    it: it stands (:func:`stands_placed`), leaves the task's side margin
    (:func:`p2p_models.pick2place.seating.side_clear`) and, where the candidates place on
    the region's floor, rests low over it
    (:func:`p2p_models.pick2place.seating.rests_low`)."""
    floor_z = (float(region.corners()[:, 2].min())
               if region is not None and c.places_on_floor else None)

    def ok(p: Placement) -> bool:
        return (stands_placed(p, c) and side_clear(p, c)
                and (floor_z is None or rests_low(p, c, floor_z)))
    return ok


def stands_placed(p: Placement, c: Candidates) -> bool:
    """Whether the placement leaves the modelled object standing
    :attr:`Candidates.placed_support` m inside its base (:meth:`Candidates.placed_margin`);
    always where the candidates do not ask it."""
    return c.placed_support is None or c.placed_margin(p.T_pick, p.T_place) >= c.placed_support


def _first_seated(ranked: list[Placement], c: Candidates, ok: Callable[[Placement], bool],
                  prefer: Callable[[Placement], bool] | None = None,
                  budget: SeatBudget | None = None) -> tuple[Placement | None, bool]:
    """``(placement, settled)``: the best of ``ranked`` that ``ok`` admits once seated
    (seating moves it along its ``a_insert``, in or out of the region) and that ``prefer``
    accepts seated (:func:`settles`), as ranked, and True; where none of the first
    ``SIDE_LOOK`` admitted is, the best admitted one that stands (:func:`stands_placed`),
    else the best admitted, and False. Once there is a fallback, placements that would tip
    over are passed by unseated (standing depends on the rotation only). Once ``budget``
    is armed (a fallback found here or in an earlier call), each seating spends one of it
    and, none left, the search stops there (None: no bound).
    :func:`_choice` seats the chosen one again."""
    first, upright, looked = None, None, 0
    for p in ranked:
        armed = budget is not None and budget.armed
        standing = stands_placed(p, c)
        if (first is not None or armed) and not standing:
            continue
        if armed:
            if budget.left <= 0:
                break
            budget.left -= 1
        seated = seat(p, c, CLEARANCE, c.press)
        if not ok(seated):
            continue
        if prefer is None or prefer(seated):
            return p, True
        first = p if first is None else first
        if budget is not None:
            budget.armed = True
        upright = p if upright is None and standing else upright
        looked += 1
        if looked >= SIDE_LOOK:
            break
    return (upright or first), False


def _choice(p: Placement | None, c: Candidates, explored: bool = False) -> Choice:
    """The attempt of a chosen placement, seated by its contact along ``a_insert``: where the
    candidates have a finer scene, at the roll and offset where it slides deepest on it
    (:func:`p2p_models.pick2place.seat_search.seat_search`), else where it is
    (:func:`p2p_models.pick2place.seating.seat`)."""
    if p is None:
        return Choice(None, explored, None, c)
    searched = seat_search(p, c, CLEARANCE, c.press)
    p = seat(p, c, CLEARANCE, c.press) if searched is p else searched
    return Choice(Attempt(p.T_pick, p.a_insert, p.T_place), explored, p, c)


def check_model_fits(model: PlaceModel, c: Candidates) -> None:
    """A one-line error where the model was trained for other object volumes or views."""
    r, cfg = c.tsdf.values.shape[0], model.cfg
    if cfg.tsdf_resolution != r:
        raise UserError(f"the checkpoint's model takes {cfg.tsdf_resolution}^3 object "
                        f"volumes; this task's candidates are {r}^3: retrain it with "
                        f"p2p-bench train")
    if cfg.focal_px and abs(cfg.focal_px - c.intrinsics.fy) > 1e-3:
        raise UserError(f"the checkpoint's model was trained on views of focal length "
                        f"{cfg.focal_px:.2f} px; these captures give {c.intrinsics.fy:.2f} px: "
                        f"capture at the task's default resolution or retrain")


def model_decider(model: PlaceModel, cand_cfg: CandidateConfig, epsilon: float = 0.0,
                  shell_predictor: ShellPredictor | None = None) -> Decider:
    """The Pick2Place policy: the episode's candidates, then :func:`decide`."""
    def choose(inp: AgentInput, ws: Workspace, rng: np.random.Generator) -> Choice:
        try:
            c = make_candidates(inp, cand_cfg, rng, shell_predictor)
        except ObjectTooLarge:
            return Choice(None, reason=OBJECT_TOO_LARGE)
        check_model_fits(model, c)
        p, explored, c = decide(model, c, ws, rng, epsilon, refine_cfg=cand_cfg.refine,
                                region=inp.target_region)
        return _choice(p, c, explored)
    return choose


ORACLE_PROPOSALS = 2000
"""Placements per pixel tier that ``oracle-choice`` proposes to ground truth where the task
has no goal pose (:func:`proposed_placements`): as many as Pick2Place ranks in a region
(``REGION_TOP``)."""


def proposed_placements(c: Candidates, ok: Callable[[Placement], bool],
                        pixels: np.ndarray | None, rng: np.random.Generator,
                        n: int = ORACLE_PROPOSALS) -> list[Placement]:
    """Seated placements for ground truth to choose among, where no goal pose scores them:
    ``n`` (view, grasp, pixel) drawn uniformly without replacement from ``pixels`` ((V, K,
    H, W) bool, one of :func:`pixel_tiers`; None: every pixel of every map that sees
    something), each seated and kept where ``ok`` admits it (:func:`decide`'s admission)."""
    if pixels is None:
        pixels = np.broadcast_to((c.depths > 0)[:, None],
                                 (len(c.views), len(c.grasps), *c.depths.shape[1:]))
    flat = np.flatnonzero(pixels)
    picks = flat[rng.choice(len(flat), size=min(n, len(flat)), replace=False)]
    out = []
    for vi, gi, y, x in zip(*np.unravel_index(np.sort(picks), pixels.shape), strict=True):
        p = seat(placement_at(c, int(vi), int(gi), (int(x), int(y))), c, CLEARANCE, c.press)
        if ok(p):
            out.append(p)
    return out


def _truth_choice(c: Candidates, inp: AgentInput, ws: Workspace,
                  rng: np.random.Generator) -> Choice:
    """Ground truth's choice among :func:`proposed_placements`, tier by tier of
    :func:`pixel_tiers` (the region's floor first, as :func:`decide` ranks them), by the
    task's :meth:`p2p_data.tasks.base.Task.choose_among` (the shelf: the planner's checks
    on the true meshes, then the simulator); the first tier where it chooses one wins. The
    proposals are seated already, so the choice is executed as it is."""
    in_ws, inside = admissible(ws), in_region(c, inp.target_region)

    def ok(p: Placement) -> bool:
        return in_ws(p) and inside(p)
    for pixels in pixel_tiers(c, inp.target_region):
        proposed = proposed_placements(c, ok, pixels, rng)
        i = inp.truth.choose([Attempt(p.T_pick, p.a_insert, p.T_place) for p in proposed])
        if i is not None:
            p = proposed[i]
            return Choice(Attempt(p.T_pick, p.a_insert, p.T_place), False, p, c)
    return Choice(None, False, None, c)


def oracle_choice_decider(cand_cfg: CandidateConfig) -> Decider:
    """Ground truth's choice among the candidates (module docstring): by the goal pose
    where the task has one (block insertion), else by the task's ground-truth chooser
    (the shelf: :func:`_truth_choice`)."""
    def choose(inp: AgentInput, ws: Workspace, rng: np.random.Generator) -> Choice:
        try:
            c = make_candidates(inp, cand_cfg, rng)
        except ObjectTooLarge:
            return Choice(None, reason=OBJECT_TOO_LARGE)
        if not c.grasps:
            return _choice(None, c)
        if inp.truth.T_world_goal is None:
            return _truth_choice(c, inp, ws, rng)
        goal = GoalScorer(c, inp.truth.T_world_object0, inp.truth.T_world_goal)
        c, _ = refine(c, goal.view_scores, cand_cfg.refine)
        T_O0, inside = c.T_world_C @ c.tsdf.T_cam_O, c.tsdf.inside_points()
        for g in goal.ranked(c):
            T_pick, (u, v) = c.grasps[g.grasp].T_world_G, g.uv
            T_place, T_world_O = place_from_pixel(g.uv, float(c.depths[g.view, v, u]),
                                                  c.intrinsics, c.views[g.view], T_pick,
                                                  T_O0, inside, CLEARANCE)
            p = Placement(-g.error, g.view, g.grasp, g.uv, c.directions[g.view].copy(),
                          object_rotation(T_pick[:3, :3], T_place[:3, :3]), T_pick, T_place,
                          T_world_O)
            if admissible(ws)(p):
                return _choice(p, c)
        return _choice(None, c)
    return choose


def demonstrator_decider() -> Decider:
    """The task's demonstrator (``oracle``): its attempt from the episode's ground truth."""
    def choose(inp: AgentInput, ws: Workspace, rng: np.random.Generator) -> Choice:
        attempt = inp.truth.demonstration()
        return Choice(attempt, reason="" if attempt else NO_PLACEMENT)
    return choose


def rollout(decider: Decider, task: str, task_cfg: TaskConfig, seed: int,
            library: ObjectLibrary | None = None) -> Rollout:
    """Decide and execute episode ``seed`` (module docstring)."""
    rng = np.random.default_rng([seed, POLICY_STREAM])
    with SimEnv(task_cfg.sim) as env:
        scene = build_scene(env, task_cfg, seed, library)
        inp = from_scene(scene, task)
        start = time.perf_counter()
        choice = decider(inp, scene.workspace, rng)
        decision = time.perf_counter() - start
        if choice.attempt is None:
            return Rollout(seed, inp, choice, None, choice.reason, decision)
        outcome = run_attempt(scene, choice.attempt)
    return Rollout(seed, inp, choice, outcome, outcome.reason, decision)
