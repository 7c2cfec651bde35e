"""Trial and error for a task learned from sparse reward (the shelf): rounds of attempts that
Pick2Place chooses among its own candidates, stored as datasets, the model retrained on all.

As the paper, without demonstrations: a round

1. **collects**: ``scenes`` new training scenes (train split, generation base seed
   :func:`round_seed`), ``attempts`` per scene, each from the scene's snapshot
   (:class:`PolicyAttempts` as generation's attempt source,
   :class:`p2p_data.generation.episode.AttemptSource`). The episode's candidates are made
   once (shell, TSDF, grasps, views) and every placement is scored in one batched pass
   (:func:`p2p_models.pick2place.policy.rank_placements`); each attempt is, with probability
   ``epsilon`` or while there is no model yet (round 0), a random candidate placement at a
   pixel whose surface faces up (:func:`upward_pixels`: a support to set the object on), else
   the next of the model's ranked placements (``apart_px`` from the ones of the same view
   and grasp already tried); either way one that, seated, is admissible in the workspace and
   puts the object, as the agent models it, inside the target region (the instruction,
   :attr:`p2p_data.tasks.agent_input.AgentInput.target_region`: :func:`in_region`);
2. **trains** Pick2Place afresh on every round's store so far (``p2p-bench train``'s
   labelling and held-out plateau: :func:`p2p_bench.methods.pick2place.train_pick2place`),
   the next round's policy.

A run may go on from another's rounds (``prior``: its folder): their stores are this run's
first rounds, read only, and its own rounds are numbered after them (new scenes: the round
number sets their seed), the first one's policy ``policy`` (any Pick2Place checkpoint or
ensemble, e.g. one trained on the prior stores on this run's learned shell) or else the
prior run's last checkpoint. Training relabels every store on this run's shell.

``rounds.csv`` in the output folder has one row per round: attempts, successes (the paper's
criterion) and strict successes, the positive rate, the model's own (greedy) attempts and
their successes, ``first_choice`` (scenes whose first greedy attempt succeeded: the model's
choice as evaluation makes it, on training scenes), the total so far, the checkpoint. The
last round's checkpoint is the final model; the stores are the data the baselines learn
from too. A rerun resumes: a round whose store is complete and checkpoint written is kept.
"""

from __future__ import annotations

import csv
import functools
import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from p2p_bench.methods.rollout import admissible, in_region, placement_at, ranked_pixels
from p2p_data.config import require, to_dict
from p2p_data.errors import UserError
from p2p_data.generation.config import GenConfig
from p2p_data.generation.generate import RunOptions, generate
from p2p_data.geometry import OrientedBox
from p2p_data.sim.attempt import Attempt, Outcome
from p2p_data.store.episodes import committed_episodes, open_store, read_arrays
from p2p_data.tasks import Scene, get_task, run_attempt
from p2p_data.tasks.agent_input import from_scene
from p2p_models.checkpoints import file_sha256, load_placer
from p2p_models.object.shell_net import LearnedShell
from p2p_models.object.tsdf import ObjectTooLarge
from p2p_models.pick2place.affordance import view_normals
from p2p_models.pick2place.candidates import CandidateConfig, Candidates, make_candidates
from p2p_models.pick2place.labels import CLEARANCE
from p2p_models.pick2place.policy import Placement, rank_placements
from p2p_models.pick2place.seating import seat
from p2p_models.plateau import PlateauConfig

SUPPORT_DEG = 30.0
"""An exploratory placement's pixel sees a surface facing up within this angle: a support
(the board, the top of a clutter object), not a wall the object would float against."""
LABELS = "labels"
"""The run's label cache (:mod:`p2p_bench.methods.label_cache`), not committed."""
CHOSEN = "chosen"
"""An attempt's outcome detail: ``explore`` (a random candidate) or ``greedy`` (the model's
next ranked placement)."""
ROUNDS_CSV = "rounds.csv"
ROUND_COLUMNS = ("round", "scenes", "attempts", "successes", "strict_successes",
                 "solved_scenes", "positive_rate", "greedy_attempts", "greedy_successes",
                 "first_choice", "total_successes", "policy", "checkpoint")


def round_seed(seed: int, r: int) -> int:
    """Generation base seed of round ``r``'s scenes: never a store's default base seed 0, and
    different for every (seed, round) with ``r`` < 100."""
    return 1000 + 100 * seed + r


@dataclass(frozen=True)
class PolicyAttempts:
    """Pick2Place's attempts in a scene (module docstring, step 1); picklable: the checkpoint
    is loaded once per process. ``checkpoint`` empty: every attempt is random (round 0)."""

    task: str = "shelf"
    checkpoint: str = ""
    shell_checkpoint: str = ""
    """The learned shell's UNet the candidates are built on; empty: the true mesh's shell."""
    epsilon: float = 0.3
    top: int = 400
    """The model's best placements a scene's greedy attempts are drawn from, in order. Not
    evaluation's choice exactly (:func:`p2p_bench.methods.rollout.decide`: the best of
    ``REGION_TOP`` = 2000 still in the region once seated): here the model's choice is
    tried even where seating slides it out of the region, so that it learns from that
    failure, and ``first_choice`` counts such a scene as a failure where evaluation would
    have taken the next placement."""
    apart_px: int = 6
    support_deg: float | None = SUPPORT_DEG
    """Exploratory pixels see a surface facing up within this angle (:func:`upward_pixels`);
    None: any valid pixel."""

    def __post_init__(self) -> None:
        require(0.0 <= self.epsilon <= 1.0, f"epsilon must be in [0, 1], got {self.epsilon}")
        require(self.top >= 1 and self.apart_px >= 0, "top must be >= 1, apart_px >= 0")

    @property
    def name(self) -> str:
        """What chose the attempts (the store's ``attempts_by``)."""
        who = (f"pick2place {file_sha256(self.checkpoint)[:12]} epsilon {self.epsilon:g}"
               if self.checkpoint else "pick2place untrained (random candidates)")
        shell = (f"learned shell {file_sha256(self.shell_checkpoint)[:12]}"
                 if self.shell_checkpoint else "oracle shell")
        return f"{who}, {shell}"

    def candidate_config(self) -> CandidateConfig:
        if not self.shell_checkpoint:
            return CandidateConfig.for_task(self.task)
        return CandidateConfig.for_task(self.task, shell="learned",
                                        shell_checkpoint=self.shell_checkpoint)

    def __call__(self, scene: Scene, n: int, rng: np.random.Generator
                 ) -> list[tuple[Attempt, Outcome]]:
        model, predictor = _loaded(self.checkpoint, self.shell_checkpoint)
        inp = from_scene(scene, self.task)
        try:
            c = make_candidates(inp, self.candidate_config(), rng, predictor)
        except ObjectTooLarge:
            return []
        ws, region = admissible(scene.workspace), in_region(c, inp.target_region)

        def ok(p: Placement) -> bool:
            return ws(p) and region(p)
        pixels = ranked_pixels(c, inp.target_region)
        swept = in_region(c, inp.target_region, swept=True)  # before seating
        greedy = (ranked_distinct(model, c, swept, self.top, self.apart_px, pixels)
                  if model is not None else [])
        # drawn over every upward pixel, then kept where in the region: drawing only from
        # region_pixels' (any grasp) over-weights tight spots (rounds 3-5: 8-10% of random
        # attempts succeeded, against 11-14% in rounds 0-2)
        up = upward_pixels(c, self.support_deg)
        out: list[tuple[Attempt, Outcome]] = []
        tries = 0  # a random draw may be inadmissible: a few more tries
        while len(out) < n and (greedy or tries < 4 * n):
            # out of random tries: the ranked list's rest only
            explore = not greedy or (tries < 4 * n and rng.random() < self.epsilon)
            tries += explore
            p = (region_placement(c, inp.target_region, rng, up=up) if explore
                 else seat(greedy.pop(0), c, CLEARANCE, c.press))
            if p is None or not ok(p):  # seated out of the region or the workspace
                continue
            attempt = Attempt(p.T_pick, p.a_insert, p.T_place)
            o = run_attempt(scene, attempt)
            out.append((attempt, replace(o, details={**o.details, CHOSEN: (
                "explore" if explore else "greedy")})))
        return out


@functools.lru_cache(maxsize=2)
def _loaded(checkpoint: str, shell_checkpoint: str):
    model = load_placer(Path(checkpoint))[0] if checkpoint else None  # or an ensemble
    shell = LearnedShell.from_checkpoint(Path(shell_checkpoint)) if shell_checkpoint else None
    return model, shell


def ranked_distinct(model, c: Candidates, ok, top: int, apart_px: int,
                    pixels: np.ndarray | None = None) -> list[Placement]:
    """The model's ``top`` ranked placements that ``ok`` admits, leaving out any within
    ``apart_px`` pixels of a better one of the same view and grasp; only at ``pixels``
    (V, K, H, W) bool where given (:func:`p2p_bench.methods.rollout.ranked_pixels`), then
    at whole pixels (as :func:`p2p_bench.methods.rollout.decide`)."""
    ranked = rank_placements(model, c.depths, c.views, c.intrinsics, c.grasps, c.tsdf,
                             c.T_world_C, top=top, clearance=CLEARANCE,
                             volumes=c.grasp_volumes, pixels=pixels,
                             refine_peak=pixels is None)
    kept: list[Placement] = []
    for p in ranked:
        if not ok(p):
            continue
        if any(q.view == p.view and q.grasp == p.grasp
               and max(abs(q.uv[0] - p.uv[0]), abs(q.uv[1] - p.uv[1])) <= apart_px
               for q in kept):
            continue
        kept.append(p)
    return kept


def upward_pixels(c: Candidates, min_up_deg: float | None = SUPPORT_DEG) -> list[np.ndarray]:
    """Per view, the (N, 2) pixels (u, v) whose reconstructed surface faces up, its normal
    within ``min_up_deg`` of world +z (:func:`p2p_models.pick2place.affordance.view_normals`):
    where an object can be set down; every pixel that sees something for None."""
    if min_up_deg is None:
        return [np.argwhere(d > 0)[:, ::-1] for d in c.depths]
    n_xy = view_normals(torch.from_numpy(c.depths), c.intrinsics.fy).numpy()  # (V, 2, H, W)
    n_z = -np.sqrt(np.clip(1.0 - (n_xy ** 2).sum(axis=1), 0.0, 1.0))  # facing the camera
    n_view = np.stack([n_xy[:, 0], n_xy[:, 1], n_z], axis=1)
    up = np.einsum("vj,vjhw->vhw", c.views[:, 2, :3], n_view)  # world z of the normal
    ok = (up >= np.cos(np.radians(min_up_deg))) & (np.abs(n_xy).sum(axis=1) > 0)
    return [np.argwhere(o)[:, ::-1] for o in ok]


def region_placement(c: Candidates, region: OrientedBox | None, rng: np.random.Generator,
                     tries: int = 256, up: list[np.ndarray] | None = None
                     ) -> Placement | None:
    """A random seated placement (:func:`p2p_models.pick2place.seating.seat`): a random
    view, grasp and one of the view's :func:`upward_pixels` (``up``, when already made),
    that puts the object, as the agent models it, inside ``region`` once seated
    (:func:`in_region`); the first of ``tries`` draws that does, else None."""
    ok, up = in_region(c, region), up if up is not None else upward_pixels(c)
    could = in_region(c, region, swept=True)  # the draws worth seating
    if not c.grasps:
        return None
    for _ in range(tries):
        vi = int(rng.integers(len(c.views)))
        if len(up[vi]) == 0:
            continue
        u, v = up[vi][int(rng.integers(len(up[vi])))]
        p = placement_at(c, vi, int(rng.integers(len(c.grasps))), (int(u), int(v)))
        if could(p):
            p = seat(p, c, CLEARANCE, c.press)
            if ok(p):
                return p
    return None


@dataclass(frozen=True)
class TrialsConfig:
    """The rounds (module docstring)."""

    task: str = "shelf"
    rounds: int = 4
    scenes: int = 32
    attempts: int = 16
    epsilon: float = 0.3
    seed: int = 0
    shell_checkpoint: str = ""
    workers: int = 1
    plateau: PlateauConfig = field(default_factory=PlateauConfig)
    """When each round's training stops (its held-out plateau, at most ``max_steps``)."""
    prior: str = ""
    """Another trials run's folder whose rounds come first (module docstring); empty: none."""
    policy: str = ""
    """The first round's policy checkpoint where there is a prior run; empty: its last."""

    def __post_init__(self) -> None:
        require(not get_task(self.task).learns_from_demos, f"{self.task} learns from "
                f"demonstrations; trial and error is for a task of sparse reward (shelf)")
        require(1 <= self.rounds < 100, f"rounds must be in 1..99, got {self.rounds}")
        require(self.scenes >= 1, f"scenes must be >= 1, got {self.scenes}")
        require(1 <= self.attempts <= get_task(self.task).max_attempts,
                f"attempts must be in 1..{get_task(self.task).max_attempts}")
        require(0.0 <= self.epsilon <= 1.0, f"epsilon must be in [0, 1], got {self.epsilon}")
        require(not self.shell_checkpoint or Path(self.shell_checkpoint).is_file(),
                f"--shell-checkpoint {self.shell_checkpoint}: no such file (p2p-bench "
                f"train-shell makes one)")
        require(not self.prior or (Path(self.prior) / "trials.json").is_file(),
                f"--from {self.prior}: not a trials run's folder (no trials.json)")
        require(not self.policy or bool(self.prior), "--policy chooses the first round "
                "after a prior run's: give --from DIR too")
        require(not self.policy or Path(self.policy).is_file(),
                f"--policy {self.policy}: no such checkpoint (p2p-bench train makes one)")


def _data_settings(cfg: dict[str, Any]) -> dict[str, Any]:
    """A saved trials config less what does not change its rounds: the collection's
    processes, how many rounds (a rerun with more extends the run) and where the learned
    shell's UNet lies (its SHA-256 counts, :func:`_saved`)."""
    out = {k: v for k, v in cfg.items() if k not in ("workers", "rounds", "shell_checkpoint",
                                                      "policy")}
    for k in ("prior", "policy_sha256"):  # saved before runs could go on from another's
        out.setdefault(k, "")
    if "shell_sha256" not in out:  # saved before the digest was
        path = cfg.get("shell_checkpoint", "")
        out["shell_sha256"] = file_sha256(path) if path and Path(path).is_file() else path
    return out


def _saved(cfg: TrialsConfig) -> dict[str, Any]:
    """What ``trials.json`` holds: the config and its UNet's SHA-256 (empty: true shell)."""
    sha = file_sha256(cfg.shell_checkpoint) if cfg.shell_checkpoint else ""
    policy = file_sha256(cfg.policy) if cfg.policy else ""
    return {**to_dict(cfg), "shell_sha256": sha, "policy_sha256": policy}


def prior_rounds(cfg: TrialsConfig) -> tuple[list[Path], str]:
    """The prior run's stores (this run's first rounds) and the first new round's policy
    (``cfg.policy``, else the prior run's last checkpoint); none and "" without a prior."""
    if not cfg.prior:
        return [], ""
    prior = Path(cfg.prior)
    n = json.loads((prior / "trials.json").read_text())["rounds"]
    stores = [s for s in round_stores(prior, n) if s.is_dir()]
    if len(stores) < n:
        raise UserError(f"--from {prior}: {n - len(stores)} of its {n} rounds' stores are "
                        f"missing; finish that run first")
    last = round_dir(prior, n - 1) / "pick2place.pt"
    return stores, cfg.policy or (str(last) if last.is_file() else "")


def round_dir(out: Path, r: int) -> Path:
    return out / f"round-{r}"


def round_stores(out: Path, rounds: int) -> tuple[Path, ...]:
    """The episode stores of a run's first ``rounds`` rounds (what every method trains on)."""
    return tuple(round_dir(Path(out), r) / "store" for r in range(rounds))


def store_counts(store_path: Path) -> dict[str, int | None]:
    """Scenes, attempts, successes and strict successes stored in a trials store (strict:
    each attempt's recorded ``strict_success``, :mod:`p2p_data.tasks.shelf_scene`);
    ``solved_scenes``, the scenes some attempt succeeded in (a floor under the ceiling of
    the policy's own candidates: what choosing among these attempts by their outcome would
    give); of the
    attempts the model chose (:data:`CHOSEN` ``greedy``), how many and how many succeeded,
    and ``first_choice``: the scenes whose first greedy attempt (the model's own choice, as
    in evaluation) succeeded, out of ``greedy_scenes``. Those three are None for a store
    whose attempts do not record what chose them (written before they did)."""
    store = open_store(store_path, mode="r")
    counts: dict[str, int | None] = dict.fromkeys(
        ("scenes", "attempts", "successes", "strict_successes", "solved_scenes",
         "greedy_attempts", "greedy_successes", "first_choice", "greedy_scenes"), 0)
    recorded = True
    for i, entry in sorted(committed_episodes(store).items()):
        a = read_arrays(store, i, ["attempts/reward", "attempts/reason"])
        used = a["attempts/reason"] >= 0
        details = [d.get("details") or {} for d in entry["meta"]["attempts"]]
        counts["scenes"] += 1
        counts["attempts"] += int(used.sum())
        counts["successes"] += int((a["attempts/reward"][used] == 1).sum())
        counts["strict_successes"] += sum(1 for d in details if d.get("strict_success"))
        counts["solved_scenes"] += int((a["attempts/reward"][used] == 1).any())
        recorded &= all(CHOSEN in d for d in details)
        rewards = a["attempts/reward"][used]
        greedy = [int(r) == 1 for d, r in zip(details, rewards, strict=True)
                  if d.get(CHOSEN) == "greedy"]
        counts["greedy_attempts"] += len(greedy)
        counts["greedy_successes"] += sum(greedy)
        counts["greedy_scenes"] += int(bool(greedy))
        counts["first_choice"] += int(bool(greedy) and greedy[0])
    if not recorded:
        counts.update(dict.fromkeys(("greedy_attempts", "greedy_successes", "first_choice",
                                     "greedy_scenes")))
    return counts


def _collect(cfg: TrialsConfig, r: int, policy: PolicyAttempts, out: Path,
             progress: bool) -> Path:
    store = round_dir(out, r) / "store"
    gen = GenConfig(task=cfg.task, n=cfg.scenes, split="train", seed=round_seed(cfg.seed, r),
                    attempts=cfg.attempts)
    generate(gen, RunOptions(store, workers=cfg.workers, resume=store.exists(),
                             progress=progress), policy)
    return store


def _train(cfg: TrialsConfig, r: int, stores: list[Path], out: Path, progress: bool
           ) -> tuple[str, str]:
    """Round ``r``'s checkpoint, trained on ``stores`` unless it exists, and "" ; or "" and
    why not where the stores hold no labelled attempt (every attempt failed before one was
    made, e.g. a shell with no feasible grasp): the next round explores at random again."""
    from p2p_bench.methods.pick2place import TrainRunConfig, train_pick2place

    ckpt = round_dir(out, r) / "pick2place.pt"
    if ckpt.exists():
        return str(ckpt), ""
    run = TrainRunConfig(task=cfg.task, data=tuple(str(s) for s in stores), seed=cfg.seed,
                         plateau=cfg.plateau, shell_checkpoint=cfg.shell_checkpoint,
                         label_cache=str(out / LABELS))
    part = ckpt.with_suffix(".part.pt")
    try:
        train_pick2place(run, part, progress)
    except UserError as exc:
        return "", f"not trained: {exc}"
    for p in part.parent.glob(part.stem + "*"):  # the checkpoint and its loss log
        p.rename(p.with_name(p.name.replace(".part", "")))
    return str(ckpt), ""


def run_trials(cfg: TrialsConfig, out: Path, progress: bool = True) -> list[dict[str, Any]]:
    """Every round (module docstring); the rows of ``rounds.csv``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    saved = out / "trials.json"
    before, now = (json.loads(saved.read_text()) if saved.exists() else None), _saved(cfg)
    if before is not None and _data_settings(before) != _data_settings(now):
        raise UserError(f"{out} holds rounds of another trials config (or shell UNet); "
                        f"choose another --out")
    if before is not None and cfg.rounds < before["rounds"]:
        raise UserError(f"{out} holds {before['rounds']} rounds; --rounds "
                        f"{cfg.rounds} would drop some: pass --rounds {before['rounds']} "
                        f"or more")
    stores, ckpt = prior_rounds(cfg)
    rows, total, first = [], 0, len(stores)  # total: this run's rounds' successes
    require(first + cfg.rounds < 100, f"rounds are numbered below 100; {first} prior and "
            f"{cfg.rounds} new rounds pass that")
    saved.write_text(json.dumps(now, indent=2, sort_keys=True) + "\n")
    for r in range(first, first + cfg.rounds):
        policy = PolicyAttempts(cfg.task, ckpt, cfg.shell_checkpoint,
                                1.0 if not ckpt else cfg.epsilon)
        stores.append(_collect(cfg, r, policy, out, progress))
        counts = store_counts(stores[-1])
        total += counts["successes"]
        ckpt, why = _train(cfg, r, stores, out, progress)
        rows.append(_row(r, counts, total, policy.name, ckpt or why))
        _write_rows(out / ROUNDS_CSV, rows)
    return rows


def _row(r: int, counts: dict[str, int | None], total: int, policy: str, ckpt: str
         ) -> dict[str, Any]:
    """One line of ``rounds.csv``; ``first_choice`` as "k/n" scenes, blank where the store
    did not record what chose its attempts."""
    first = ("" if counts["first_choice"] is None
             else f"{counts['first_choice']}/{counts['greedy_scenes']}")
    return {"round": r, **{k: counts[k] for k in ("scenes", "attempts", "successes",
                                                   "strict_successes", "solved_scenes",
                                                   "greedy_attempts", "greedy_successes")},
            "positive_rate": round(counts["successes"] / max(1, counts["attempts"]), 4),
            "first_choice": first, "total_successes": total, "policy": policy,
            "checkpoint": ckpt}


def _write_rows(path: Path, rows: list[dict[str, Any]]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=ROUND_COLUMNS)
        w.writeheader()
        w.writerows(rows)

