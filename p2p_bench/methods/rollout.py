"""One decision of any method and its execution in the simulator, for evaluation and
exploration.

:func:`rollout` builds the task scene of an episode seed, gives the agent what it may see
(:mod:`p2p_data.tasks.agent_input`) and asks its decider (:data:`Decider`) for an attempt.
Pick2Place's decider (:func:`model_decider`) makes the episode's candidates
(:mod:`p2p_models.pick2place.candidates`), ranks every placement with the model
(:func:`p2p_models.pick2place.policy.rank_placements`) and takes the best one the task's
workspace admits (the limited-workspace ball: the gripper's TCP at
pick and at place inside it), or, with probability ``epsilon``, a uniformly random valid
pixel of a random (view, grasp) map (exploration). The attempt then runs in a world rebuilt
from the scene's snapshot (:func:`p2p_data.tasks.run_attempt`).

The ``oracle`` decider (:func:`oracle_decider`, block insertion only) replaces the model by
ground truth: of the labels the goal gives in this episode's candidates
(:func:`p2p_models.pick2place.labels.demo_labels`, within 20 degrees) it takes the one with the
least
rotation error. It shows what the candidates (grasps, directions, views, placement rule)
offer when the choice among them is right. It is no ceiling: the fixture's walls guide a
block released near the slot, so a placement further off can still end seated.

``decision_s`` is the agent's time from its input to its action: shell, TSDF, grasps, scene
fit, views and scoring; not the simulator's rendering of the captures.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.errors import UserError
from p2p_data.sim.attempt import Attempt, Outcome
from p2p_data.sim.workspace import Workspace
from p2p_data.sim.world import SimEnv
from p2p_data.tasks import TaskConfig, build_scene, run_attempt
from p2p_data.tasks.agent_input import AgentInput, from_scene
from p2p_models.object.conversion import object_rotation, place_from_pixel
from p2p_models.object.shell import ShellPredictor
from p2p_models.object.tsdf import ObjectTooLarge
from p2p_models.pick2place.affordance import AffordanceModel
from p2p_models.pick2place.candidates import CandidateConfig, Candidates, make_candidates
from p2p_models.pick2place.labels import CLEARANCE, demo_labels
from p2p_models.pick2place.policy import Placement, best_feasible, rank_placements

POLICY_STREAM = 0x706F6C31
"""Second word of the policy's Generator seed (grasp sampling, exploration)."""
NO_PLACEMENT = "no_feasible_placement"
"""The reason recorded when no ranked placement is admissible (or no grasp was found)."""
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


def random_placement(c: Candidates, rng: np.random.Generator) -> Placement | None:
    """A uniformly random valid pixel of a random (view, grasp) map, as a placement."""
    if not c.grasps:
        return None
    vi, gi = int(rng.integers(len(c.views))), int(rng.integers(len(c.grasps)))
    ys, xs = np.nonzero(c.depths[vi] > 0)
    if len(xs) == 0:
        return None
    k = int(rng.integers(len(xs)))
    x, y = int(xs[k]), int(ys[k])
    T_pick = c.grasps[gi].T_world_G
    T_world_O0 = c.T_world_C @ c.tsdf.T_cam_O
    T_place, T_world_O = place_from_pixel((x, y), float(c.depths[vi, y, x]), c.intrinsics,
                                          c.views[vi], T_pick, T_world_O0,
                                          c.tsdf.inside_points(), CLEARANCE)
    return Placement(float("nan"), vi, gi, (x, y), c.views[vi][:3, 2].copy(),
                     object_rotation(T_pick[:3, :3], T_place[:3, :3]), T_pick, T_place,
                     T_world_O)


def decide(model: AffordanceModel, c: Candidates, workspace: Workspace,
           rng: np.random.Generator, epsilon: float = 0.0, top: int = 200
           ) -> tuple[Placement | None, bool]:
    """The chosen placement (module docstring) and whether it was an exploratory one."""
    if epsilon > 0 and rng.random() < epsilon:
        return random_placement(c, rng), True
    ranked = rank_placements(model, c.depths, c.views, c.intrinsics, c.grasps, c.tsdf,
                             c.T_world_C, top=top, clearance=CLEARANCE,
                             volumes=c.grasp_volumes)
    return best_feasible(ranked, admissible(workspace)), False


def _choice(p: Placement | None, c: Candidates, explored: bool = False) -> Choice:
    attempt = None if p is None else Attempt(p.T_pick, p.a_insert, p.T_place)
    return Choice(attempt, explored, p, c)


def model_decider(model: AffordanceModel, cand_cfg: CandidateConfig, epsilon: float = 0.0,
                  shell_predictor: ShellPredictor | None = None) -> Decider:
    """The Pick2Place policy: the episode's candidates, then :func:`decide`."""
    def choose(inp: AgentInput, ws: Workspace, rng: np.random.Generator) -> Choice:
        try:
            c = make_candidates(inp, cand_cfg, rng, shell_predictor)
        except ObjectTooLarge:
            return Choice(None, reason=OBJECT_TOO_LARGE)
        p, explored = decide(model, c, ws, rng, epsilon)
        return _choice(p, c, explored)
    return choose


def oracle_decider(cand_cfg: CandidateConfig, max_error_deg: float = 20.0) -> Decider:
    """Ground truth's choice among the candidates (module docstring)."""
    def choose(inp: AgentInput, ws: Workspace, rng: np.random.Generator) -> Choice:
        if inp.truth.T_world_goal is None:
            raise UserError("the oracle needs a goal pose: block insertion only")
        c = make_candidates(inp, cand_cfg, rng)
        labels = demo_labels(c, inp.truth.T_world_object0, inp.truth.T_world_goal,
                             max_error_deg, max_labels=len(c.grasps))
        T_O0 = c.T_world_C @ c.tsdf.T_cam_O
        for lab in labels:
            u, v = lab.uv
            T_place, T_world_O = place_from_pixel(lab.uv, float(lab.depth[v, u]), c.intrinsics,
                                                  lab.T_world_V, lab.T_pick, T_O0,
                                                  c.tsdf.inside_points(), CLEARANCE)
            p = Placement(float("nan"), -1, -1, lab.uv, lab.d, object_rotation(
                lab.T_pick[:3, :3], T_place[:3, :3]), lab.T_pick, T_place, T_world_O)
            if admissible(ws)(p):
                return _choice(p, c)
        return _choice(None, c)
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
