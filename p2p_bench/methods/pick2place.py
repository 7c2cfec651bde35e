"""``p2p-bench train``: fit the Pick2Place affordance model and write its checkpoint.

Data sources, one loop (:func:`p2p_models.pick2place.training.train_affordance`):

* **stored episodes** (``data``): a block-insertion store's demonstrations give behaviour
  cloning labels (:func:`p2p_models.pick2place.labels.demo_labels`: the placement the demonstrator
  reached, as up to ``max_labels`` of the policy's own (grasp, direction) pairs, with
  negatives); a shelf store's attempts give trial-and-error labels with their sparse reward
  (:func:`p2p_models.pick2place.labels.attempt_label`). ``episodes`` takes the first N committed
  episodes (the benchmark's number of demos); failed demonstrations are skipped and counted.
  Training runs until the loss on held-out episodes (the last ``holdout`` share of them)
  plateaus (:mod:`p2p_models.plateau`, at most ``plateau.max_steps`` steps; with one episode
  exactly that many), then, with ``refit``, a fresh model trains on every episode for the
  best step count. The loss log beside the checkpoint holds both curves. With
  ``refit_of`` the search is an earlier run's (:func:`searched_checkpoint`) and only the
  refit runs: a training split over two bounded runs.
* **online trial and error** (``online_episodes``): after the offline steps, each episode of
  the train split (seeds from index ``ONLINE_OFFSET`` on, apart from the stored ones) is
  decided epsilon-greedily (:mod:`p2p_bench.methods.rollout`), executed in the simulator, labelled
  by its reward, added to the replay buffer, and followed by ``updates_per_episode`` steps.

Every draw comes from Generators seeded by ``seed``; the checkpoint
(:mod:`p2p_models.checkpoints`) holds the weights, this config, the seed, the stores'
identities and the training metrics.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from p2p_bench.methods.base import Method, TrainRequest, need_checkpoint
from p2p_bench.methods.label_cache import cached
from p2p_bench.methods.rollout import Decider, model_decider, rollout
from p2p_bench.methods.trainer import (
    StepBar,
    TrainingData,
    first_episodes,
    loss_log_path,
    loss_metrics,
    open_training_data,
    seeded,
    write_loss_log,
)
from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.config import require, to_dict
from p2p_data.errors import UserError
from p2p_data.generation.config import GenConfig
from p2p_data.geometry import invert_transform
from p2p_data.seeding import episode_seed
from p2p_data.store.episodes import Store, read_arrays
from p2p_data.tasks import TASKS, get_task
from p2p_data.tasks.agent_input import from_store
from p2p_models.checkpoints import file_sha256, load_affordance, load_placer, save_affordance
from p2p_models.object.shell_net import LearnedShell, check_framing
from p2p_models.pick2place.affordance import AffordanceConfig, AffordanceModel
from p2p_models.pick2place.candidates import CandidateConfig, Candidates, make_candidates
from p2p_models.pick2place.data_parallel import current_world, process_group
from p2p_models.pick2place.labels import attempt_label, demo_labels
from p2p_models.pick2place.training import (
    AffordanceTrainConfig,
    MapSample,
    attempt_sample,
    demo_sample,
    fit_affordance,
    heldout_loss,
    mining,
    train_affordance,
)
from p2p_models.plateau import Plateau, PlateauConfig

ONLINE_OFFSET = 1_000_000
"""First train-split episode index of online trial and error."""
DATA_STREAM = 0x64617431


@dataclass(frozen=True)
class TrainRunConfig:
    """What ``p2p-bench train`` does (module docstring)."""

    task: str = "block-insertion"
    data: tuple[str, ...] = ()
    episodes: int = -1
    """Stored episodes used per store, the first ones; -1: all committed."""
    seed: int = 0
    optim: AffordanceTrainConfig = field(default_factory=AffordanceTrainConfig)
    model: AffordanceConfig = field(default_factory=lambda: AffordanceConfig(object_stride=2))
    """The model trained (its object volume resolution and focal length set by
    :meth:`model_config`); new models encode the object at a quarter of the first design's
    cost (:attr:`p2p_models.pick2place.affordance.AffordanceConfig.object_stride`)."""
    plateau: PlateauConfig = field(default_factory=PlateauConfig)
    """When offline training stops (:mod:`p2p_models.plateau`); ``optim.steps`` is unused
    there (it is the online updates' step count)."""
    holdout: float = 0.2
    """Share of the stored episodes (the last ones, at least one where there are two or
    more) held out to find the plateau; none with one episode (``plateau.max_steps`` then)."""
    holdout_max: int = 5
    """At most this many episodes held out: every held-out evaluation mines their negatives
    (:func:`p2p_models.pick2place.training.heldout_loss`), which for 20 of 100 demos would
    cost more than the 50 steps between evaluations."""
    refit: bool = True
    """After the plateau, train afresh on every episode for the best step count."""
    max_labels: int = 2
    max_error_deg: float = 4.0
    occupied: int = 1
    """Views with the goal already taken given to each demonstration's sample as negatives
    (:func:`p2p_models.pick2place.training.occupied_views`); 0: none (checkpoints made
    before 2026-12-17's second stop)."""
    normals: bool = True
    """The view encoder also sees surface normals
    (:attr:`p2p_models.pick2place.affordance.AffordanceConfig.focal_px`)."""
    online_episodes: int = 0
    online_setting: str = "full"
    epsilon: float = 0.3
    updates_per_episode: int = 10
    init: str = ""
    """A checkpoint whose weights the fit starts from (empty: fresh weights): a training
    that stopped on ``plateau.max_steps`` continues in a later bounded run
    (:func:`initial_model`); no refit then."""
    refit_of: str = ""
    """A checkpoint of this run's settings trained with ``--no-refit`` whose held-out search
    gives the step count: only the refit runs, a fresh model on every episode for that
    checkpoint's best step count (:func:`searched_checkpoint`); empty: search here."""
    shell_checkpoint: str = ""
    """The UNet (``p2p-bench train-shell``) whose learned shell the training candidates are
    built on, as at evaluation (:attr:`Pick2Place.shell`); empty: the true mesh's shell."""
    label_cache: str = ""
    """A folder keeping each store's labelled samples (:mod:`p2p_bench.methods.label_cache`),
    so a later training on the same stores and settings skips their labelling; empty:
    none."""

    def __post_init__(self) -> None:
        require(self.task in TASKS, f"task must be one of {', '.join(TASKS)}, got "
                f"{self.task!r}")
        require(self.episodes == -1 or self.episodes >= 1, "episodes must be >= 1 (or -1)")
        require(bool(self.data) or self.online_episodes > 0, "nothing to train on: give "
                "--data STORE (p2p-gen makes one) or --online N")
        require(0.0 <= self.epsilon <= 1.0, f"epsilon must be in [0, 1], got {self.epsilon}")
        require(0.0 <= self.holdout < 1.0, f"holdout must be in [0, 1), got {self.holdout}")
        require(self.holdout_max >= 1, f"holdout_max must be >= 1, got {self.holdout_max}")
        require(self.occupied >= 0, f"occupied must be >= 0, got {self.occupied}")
        require(self.online_episodes >= 0 and self.updates_per_episode >= 0,
                "online_episodes and updates_per_episode must be >= 0")
        require(not (self.init and self.refit), "a continued training (--init) keeps the "
                "fit's best weights: add --no-refit")
        require(not (self.refit_of and (self.init or not self.refit)), "--refit-of runs "
                "the refit of an earlier search: drop --init and --no-refit")
        require(not self.shell_checkpoint or Path(self.shell_checkpoint).is_file(),
                f"--shell-checkpoint {self.shell_checkpoint}: no such file (p2p-bench "
                f"train-shell makes one)")

    def candidates(self) -> CandidateConfig:
        """The task's candidates, on the learned shell of ``shell_checkpoint`` if given."""
        if not self.shell_checkpoint:
            return CandidateConfig.for_task(self.task)
        return CandidateConfig.for_task(self.task, shell="learned",
                                        shell_checkpoint=self.shell_checkpoint)

    def model_config(self) -> AffordanceConfig:
        """``model`` with the task's object volume resolution and, with ``normals``, the
        focal length (px) of the task's default captures, which the views share."""
        focal = get_task(self.task).capture().intrinsics.fy if self.normals else 0.0
        return replace(self.model, tsdf_resolution=self.candidates().tsdf.resolution,
                       focal_px=focal)


@dataclass
class Collected:
    """Samples made from stored data, per episode, and what was skipped."""

    by_episode: list[list[MapSample]] = field(default_factory=list)
    episodes: int = 0
    failed_demos: int = 0
    unlabelled: int = 0


def _demo_samples(c: Candidates, a: dict[str, np.ndarray], T0: np.ndarray,
                  cfg: TrainRunConfig, rng: np.random.Generator) -> list[MapSample] | None:
    if float(a["attempts/reward"][0]) != 1.0:
        return None
    T_placed = a["attempts/T_place"][0] @ invert_transform(a["attempts/T_pick"][0]) @ T0
    labels = demo_labels(c, T0, T_placed, cfg.max_error_deg, cfg.max_labels, max_miss=0.012)
    T_O0 = c.T_world_C @ c.tsdf.T_cam_O
    T_goal_O = T_placed @ invert_transform(T0) @ T_O0
    return [demo_sample(c, lab, T_goal_O, rng, n_occupied=cfg.occupied) for lab in labels]


def _attempt_samples(c: Candidates, a: dict[str, np.ndarray]) -> list[MapSample]:
    """One sample per stored attempt; empty slots (reason -1: the explorer found fewer
    attempts than the store has room for) are skipped."""
    out = []
    for T_pick, d, T_place, r, why in zip(a["attempts/T_pick"], a["attempts/a_insert"],
                                          a["attempts/T_place"], a["attempts/reward"],
                                          a["attempts/reason"], strict=True):
        if int(why) < 0:
            continue
        lab = attempt_label(c, T_pick, d, T_place, float(r))
        if lab is not None:
            out.append(attempt_sample(lab))
    return out


def collect_stored(store: Store, cfg: TrainRunConfig, progress: bool = True) -> Collected:
    """Samples from a store's first episodes (module docstring)."""
    if store.attrs["task"] != cfg.task:
        raise UserError(f"{store.path} holds {store.attrs['task']} episodes, not {cfg.task}")
    from_demos = get_task(cfg.task).learns_from_demos
    if "attempts/reward" not in store.arrays:
        raise UserError(f"{store.path} stores no attempts to learn from; make it with "
                        f"p2p-gen --attempts K (K >= 1)")
    out, lib = Collected(), ObjectLibrary("hull")
    for i in tqdm(first_episodes(store, cfg.episodes), desc="labelling episodes", unit="ep",
                  disable=not progress):
        inp = from_store(store, i, lib)
        c = make_candidates(inp, cfg.candidates(), np.random.default_rng([inp.seed, DATA_STREAM]),
                            with_picks=from_demos)  # attempts bring their own picks
        a = read_arrays(store, i, [k for k in store.arrays if k.startswith("attempts/")])
        rng = np.random.default_rng([cfg.seed, i, DATA_STREAM])
        made = (_demo_samples(c, a, inp.truth.T_world_object0, cfg, rng) if from_demos
                else _attempt_samples(c, a))
        out.episodes += 1
        if made is None:
            out.failed_demos += 1
            continue
        out.unlabelled += not made
        if made:
            out.by_episode.append(made)
    return out


def _online(model: AffordanceModel, buffer: list[MapSample], cfg: TrainRunConfig,
            rng: np.random.Generator, progress: bool) -> dict[str, int]:
    task_cfg = GenConfig(task=cfg.task, n=1, setting=cfg.online_setting).task_config()
    lib, stats = ObjectLibrary("hull"), {"episodes": 0, "successes": 0, "labelled": 0}
    bar = tqdm(range(cfg.online_episodes), desc="trial and error", unit="ep",
               disable=not progress)
    for e in bar:
        seed = episode_seed(cfg.seed, cfg.task, "train", ONLINE_OFFSET + e)
        r = rollout(model_decider(model, cfg.candidates(), cfg.epsilon), cfg.task, task_cfg,
                    seed, lib)
        stats["episodes"] += 1
        stats["successes"] += r.success
        p, c = r.choice.placement, r.choice.candidates
        if p is not None and c is not None and r.outcome is not None:
            lab = attempt_label(c, p.T_pick, p.a_insert, p.T_place, r.outcome.reward)
            if lab is not None:
                buffer.append(attempt_sample(lab))
                stats["labelled"] += 1
        if buffer and cfg.updates_per_episode:
            steps = replace(cfg.optim, steps=cfg.updates_per_episode)
            train_affordance(model, buffer, steps, rng)
        bar.set_postfix(success=f"{stats['successes']}/{stats['episodes']}")
    return stats


def _label_settings(cfg: TrainRunConfig) -> dict[str, Any]:
    """What a store's labels depend on besides the store (:func:`label_key`): the shell by
    its UNet's digest, not where the file lies; the training seed only where demonstrations
    draw their negatives from it (an attempt's label draws nothing), so models of other
    seeds train on one trial-and-error labelling."""
    mine = to_dict(cfg)
    keys = ("task", "episodes", "max_labels", "max_error_deg", "occupied")
    if get_task(cfg.task).learns_from_demos:
        keys += ("seed",)
    return {**{k: mine[k] for k in keys},
            "candidates": _without_shell(to_dict(cfg.candidates())),
            "shell": cfg.candidates().shell,
            "shell_sha256": file_sha256(cfg.shell_checkpoint) if cfg.shell_checkpoint else ""}


def labelled_episodes(cfg: TrainRunConfig, progress: bool = True) -> list[list[MapSample]]:
    """Every labelled stored episode of ``cfg.data`` (a list of samples each), as training
    sees them, read from ``cfg.label_cache`` where it holds them."""
    return _collect(open_training_data(cfg.data, cfg.task, cfg.episodes), cfg, progress)[0]


def _collect(data: TrainingData, cfg: TrainRunConfig, progress: bool
             ) -> tuple[list[list[MapSample]], dict[str, int]]:
    episodes: list[list[MapSample]] = []
    counts = {"episodes": 0, "failed_demos": 0, "unlabelled": 0}
    for store in data.stores:
        got = (cached(cfg.label_cache, store, _label_settings(cfg),
                      lambda st=store: collect_stored(st, cfg, progress))
               if cfg.label_cache else collect_stored(store, cfg, progress))
        episodes += got.by_episode
        for k in counts:
            counts[k] += getattr(got, k)
    if not episodes and not cfg.online_episodes:
        raise UserError(f"no labelled placement in {', '.join(cfg.data)}: {counts['episodes']} "
                        f"episodes, {counts['failed_demos']} failed demonstrations, "
                        f"{counts['unlabelled']} without a usable label; use more episodes")
    return episodes, counts


def split_heldout(episodes: list[list[MapSample]], share: float, at_most: int | None = None
                  ) -> tuple[list[MapSample], list[MapSample]]:
    """(train, held-out) samples: the last ``share`` of the episodes held out (at least one
    where there are two or more; none of one; at most ``at_most``)."""
    k = 0 if len(episodes) < 2 or share == 0 else max(1, round(share * len(episodes)))
    k = k if at_most is None else min(k, at_most)
    flat = [s for ep in episodes[: len(episodes) - k] for s in ep]
    return flat, [s for ep in episodes[len(episodes) - k:] for s in ep]


@dataclass(frozen=True)
class Fitted:
    """What :func:`_fit` made: the model kept, the fit's losses and plateau record, the
    refit's losses (None: no refit) and the check that chose between the two models."""

    model: AffordanceModel
    losses: list[float]
    watch: Plateau
    refit: list[float] | None = None
    check: dict[str, Any] | None = None
    """``fit`` and ``refit``: each model's :func:`heldout_loss` on every episode; ``kept``:
    which model was kept."""
    search: dict[str, Any] | None = None
    """With ``refit_of``: that checkpoint's path and plateau record (the fit ran there)."""


def initial_model(cfg: TrainRunConfig) -> AffordanceModel:
    """Fresh weights from ``cfg.seed``, or ``cfg.init``'s, which must have been trained for
    the same task with the same model and candidates (else its weights mean something else)."""
    if not cfg.init:
        return seeded(cfg.seed, lambda: AffordanceModel(cfg.model_config()))
    if not Path(cfg.init).is_file():
        raise UserError(f"--init {cfg.init}: no such checkpoint")
    if not loss_log_path(Path(cfg.init)).is_file():  # checked now, not after the training
        raise UserError(f"--init {cfg.init}: no loss log beside it "
                        f"({loss_log_path(Path(cfg.init)).name}) to continue")
    model, ckpt = load_affordance(Path(cfg.init))
    tr = ckpt["training"]
    same = (tr.get("task") == cfg.task and ckpt["config"] == to_dict(cfg.model_config())
            and tr.get("candidates") == to_dict(cfg.candidates()))
    if not same:
        raise UserError(f"--init {cfg.init} was trained for another task, model or candidates "
                        f"than this run's; continue a checkpoint of the same settings")
    return model.train()


def _fit(episodes: list[list[MapSample]], cfg: TrainRunConfig, progress: bool) -> Fitted:
    """The model fitted to the stored episodes: training until the held-out plateau, then,
    with ``cfg.refit``, a fresh model trained on every episode for the best step count. The
    refit is kept only when its loss on every episode (negatives mined for it) is no higher
    than the fit's best weights': a refit that ends just after a loss spike (hard-negative
    mining at a high learning rate) is worse even on the episodes it trained on, where the fit
    model saw only the ones not held out."""
    train, held = split_heldout(episodes, cfg.holdout, cfg.holdout_max)
    model = initial_model(cfg)
    rng = np.random.default_rng([cfg.seed, 0x7472616E])
    bar = StepBar(cfg.plateau.max_steps, "training", progress)
    losses, watch = fit_affordance(model, train, held, cfg.optim, cfg.plateau, rng, bar,
                                   mine_first=bool(cfg.init))
    bar.close()
    if not (cfg.refit and held and watch.best_step > 0):
        return Fitted(model, losses, watch)
    every = [s for ep in episodes for s in ep]
    again, refit, check = _refit(model, every, watch.best_step, cfg, progress)
    return Fitted(again if check["kept"] == "refit" else model, losses, watch, refit, check)


def _refit(model: AffordanceModel, every: list[MapSample], steps: int, cfg: TrainRunConfig,
           progress: bool) -> tuple[AffordanceModel, list[float], dict[str, Any]]:
    """A fresh model trained on ``every`` sample for ``steps``, its losses, and the check
    of it against the fit's best weights ``model`` (:func:`_fit`)."""
    again = seeded(cfg.seed, lambda: AffordanceModel(cfg.model_config()))
    bar = StepBar(steps, "refit on all", progress)
    refit = train_affordance(again, every, replace(cfg.optim, steps=steps),
                             np.random.default_rng([cfg.seed, 0x72656669]), bar,
                             mining(again, every, cfg.optim.mine_every, cfg.optim.mine_samples,
                                    np.random.default_rng([cfg.seed, 0x6D696E65])))
    bar.close()
    check = {"fit": heldout_loss(model, every), "refit": heldout_loss(again, every)}
    check["kept"] = "refit" if check["refit"] <= check["fit"] else "fit"
    return again, refit, check


def _without_shell(candidates: dict[str, Any] | None) -> dict[str, Any]:
    """A candidates record less the shell it was built on."""
    return {k: v for k, v in (candidates or {}).items()
            if k not in ("shell", "shell_checkpoint")}


SEARCH_KEYS = ("task", "episodes", "seed", "optim", "holdout", "holdout_max", "max_labels",
               "max_error_deg", "occupied", "normals")
"""The ``TrainRunConfig`` fields a ``refit_of`` checkpoint must share with the refit (with
its model, candidates and stores): what changes the held-out search's best step."""


def searched_checkpoint(cfg: TrainRunConfig, data: TrainingData) -> tuple[AffordanceModel,
                                                                          dict[str, Any]]:
    """``cfg.refit_of``'s best held-out weights and checkpoint: trained with ``--no-refit``
    on the same stores (configs and episode counts), settings (:data:`SEARCH_KEYS`), model
    and candidates, with a held-out search that found a best step; else one line why not.
    The search may have been made on another object shell (the true one, for a refit on the
    learned shell): its step count is a property of the demos and optimiser, and the
    refit's record keeps both shells (``training.shell_checkpoint``, ``search_shell``)."""
    path = Path(cfg.refit_of)
    if not path.is_file() or not loss_log_path(path).is_file():
        raise UserError(f"--refit-of {path}: no such checkpoint with its loss log; give one "
                        f"written by p2p-bench train --no-refit")
    model, ckpt = load_affordance(path)
    tr, mine = ckpt["training"], to_dict(cfg)
    stores = [(d.config_sha256, d.episodes) for d in ckpt["datasets"]]
    same = (all(tr.get(k) == mine[k] for k in SEARCH_KEYS)
            and stores == [(d.config_sha256, d.episodes) for d in data.identities]
            and ckpt["config"] == to_dict(cfg.model_config())
            and _without_shell(tr.get("candidates")) == _without_shell(to_dict(cfg.candidates())))
    if not same:
        raise UserError(f"--refit-of {path} was trained on other stores or settings than "
                        f"this run's; refit a search of the same data, demos, model and "
                        f"optimiser")
    if tr.get("refit") or tr.get("init") or not ckpt["metrics"]["stop"].get("best_step"):
        raise UserError(f"--refit-of {path}: not a held-out search of its own (refit, "
                        f"continued, or no held-out episodes); give a --no-refit checkpoint")
    return model, ckpt


def _refit_searched(episodes: list[list[MapSample]], cfg: TrainRunConfig,
                    searched: tuple[AffordanceModel, dict[str, Any]], progress: bool) -> Fitted:
    """:func:`_fit` with the search taken from ``cfg.refit_of`` (``searched``:
    :func:`searched_checkpoint`'s answer): only the refit runs."""
    model, ckpt = searched
    stop = ckpt["metrics"]["stop"]
    every = [s for ep in episodes for s in ep]
    again, refit, check = _refit(model, every, int(stop["best_step"]), cfg, progress)
    shell = (ckpt["training"].get("candidates") or {}).get("shell", "oracle")
    return Fitted(again if check["kept"] == "refit" else model, [], Plateau(cfg.plateau),
                  refit, check, search={"checkpoint": cfg.refit_of, "stop": stop,
                                        "shell": shell})


def train_pick2place(cfg: TrainRunConfig, out: Path, progress: bool = True) -> dict[str, Any]:
    """Train (module docstring), write the checkpoint to ``out``; the metrics. Under
    torchrun the optimiser steps are shared among the processes and rank 0 writes the
    checkpoint (:mod:`p2p_models.pick2place.data_parallel`)."""
    start = time.perf_counter()
    world = current_world()
    if world.size > 1 and cfg.online_episodes:
        raise UserError("online trial and error runs in one process; drop --online or run "
                        "without torchrun")
    progress = progress and world.is_main
    data = open_training_data(cfg.data, cfg.task, cfg.episodes)
    # checked before the labelling (minutes), not after it
    searched = searched_checkpoint(cfg, data) if cfg.refit_of else None
    episodes, counts = _collect(data, cfg, progress)
    if searched is not None and episodes:
        fitted = _refit_searched(episodes, cfg, searched, progress)
    else:
        fitted = (_fit(episodes, cfg, progress) if episodes else Fitted(
            seeded(cfg.seed, lambda: AffordanceModel(cfg.model_config())), [],
            Plateau(cfg.plateau)))
    model, losses, watch, refit = fitted.model, fitted.losses, fitted.watch, fitted.refit
    buffer = [s for ep in episodes for s in ep]
    rng = np.random.default_rng([cfg.seed, 0x6F6E6C6E])
    online = _online(model, buffer, cfg, rng, progress) if cfg.online_episodes else {}
    kept_refit = refit is not None and (fitted.check or {}).get("kept") == "refit"
    earlier = cfg.init or cfg.refit_of
    before = loss_log_path(Path(earlier)) if earlier else None
    search = fitted.search or {}
    metrics = loss_metrics(refit if kept_refit else losses, start, **counts,
                           samples=len(buffer), online=online, processes=world.size,
                           stop=search.get("stop") or watch.summary(len(losses)),
                           refit=refit is not None, refit_check=fitted.check,
                           init=_init_record(cfg.init),
                           refit_of=search.get("checkpoint"), search_shell=search.get("shell"))
    if world.is_main:
        write_loss_log(out, losses, dict(watch.curve), refit, kept_refit, before)
        n_demos = counts["episodes"] if cfg.data else 0
        save_affordance(out, model, {"train": cfg.seed}, data.identities,
                        {**to_dict(cfg), "n_demos": n_demos,
                         "candidates": to_dict(cfg.candidates()),
                         "shell_sha256": (file_sha256(cfg.shell_checkpoint)
                                          if cfg.shell_checkpoint else "")}, metrics)
    return metrics


def _init_record(init: str) -> dict[str, Any] | None:
    """What a continued training records of the checkpoint it started from: its path and
    the offline steps that checkpoint had taken in all (its own continuations included)."""
    if not init:
        return None
    _, ckpt = load_affordance(Path(init))
    m = ckpt["metrics"]
    earlier = (m.get("init") or {}).get("total_steps", 0)
    return {"checkpoint": str(init), "total_steps": earlier + m["stop"]["steps"]}


def _refit_text(m: dict[str, Any]) -> str:
    """How a checkpoint's refit ended, for :meth:`Pick2Place.describe`."""
    if not m["refit"]:
        return ""
    c = m.get("refit_check")
    if not c:
        return "; refit on all episodes for that many"
    where = f" (searched by {m['refit_of']})" if m.get("refit_of") else ""
    return (f"; refit on all episodes for that many{where}, loss on all {c['refit']:.3f} "
            f"against the fit's {c['fit']:.3f}: kept the {c['kept']}")


def trained_candidates(task: str, training: dict[str, Any]) -> CandidateConfig:
    """The task's candidates as a checkpoint's ``training`` record says it was trained
    with them: one from before views could hide the support
    (:attr:`CandidateConfig.hide_support`) saw it, one from before they could look at the
    content (:attr:`CandidateConfig.view_on_content`) looked at the task's target."""
    saved = training.get("candidates") or {}
    return CandidateConfig.for_task(task, hide_support=bool(saved.get("hide_support", False)),
                                    view_on_content=bool(saved.get("view_on_content", False)))


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.3f}"


def _given(value: float | None, default: float) -> float:
    """An override, or the default where none was given (0 stays 0, so the config refuses
    it)."""
    return default if value is None else value


class Pick2Place(Method):
    """The paper's method: behaviour cloning from stored demos, or trial and error from
    stored attempts and online episodes; under torchrun the steps are data-parallel."""

    name = "pick2place"
    learns_online = True
    continues = True
    shell = "learned"
    shell_of_training = True
    """Whether the learned shell must be the UNet's the checkpoint was trained on (a
    one-line error otherwise); :class:`Pick2PlaceOtherShell` lifts it, an ablation."""

    def defaults(self) -> dict[str, Any]:
        d = AffordanceTrainConfig()
        return {"steps": PlateauConfig().max_steps, "lr": d.lr, "batch": d.batch}

    def _train(self, req: TrainRequest, out: Path, progress: bool) -> dict[str, Any]:
        d = AffordanceTrainConfig()
        optim = AffordanceTrainConfig(batch=int(_given(req.batch, d.batch)),
                                      lr=_given(req.lr, d.lr),
                                      attempt_map=_given(req.attempt_map, d.attempt_map))
        plateau = PlateauConfig(max_steps=int(_given(req.steps, PlateauConfig().max_steps)))
        cfg = TrainRunConfig(task=req.task, data=req.data, episodes=req.episodes,
                             seed=req.seed, optim=optim, plateau=plateau, refit=req.refit,
                             online_episodes=req.online_episodes,
                             online_setting=req.online_setting, epsilon=req.epsilon,
                             updates_per_episode=req.updates_per_episode, init=req.init,
                             refit_of=req.refit_of, shell_checkpoint=req.shell_checkpoint,
                             label_cache=req.label_cache)
        with process_group() as world:
            metrics = train_pick2place(cfg, out, progress)
        return {**metrics, "is_main": world.is_main}

    def decider(self, task: str, checkpoint: Path | None, shell_checkpoint: Path | None = None
                ) -> tuple[Decider, dict[str, Any]]:
        """The checkpoint's policy on the object shell :attr:`shell` names: the learned
        UNet of ``shell_checkpoint`` (loaded once; it sees the object view's depth and mask
        only) or the true mesh."""
        model, ckpt = load_placer(need_checkpoint(self.name, checkpoint))
        self.check_shell_checkpoint(shell_checkpoint)
        trained_on = ckpt["training"].get("shell_sha256", "")
        if self.shell == "learned" and self.shell_of_training and trained_on \
                and file_sha256(str(shell_checkpoint)) != trained_on:
            raise UserError(f"{checkpoint} was trained on the learned shell of another UNet "
                            f"than --shell-checkpoint {shell_checkpoint}; give the one it "
                            f"was trained on (SHA-256 {trained_on[:12]}..., then at "
                            f"{ckpt['training']['shell_checkpoint']})")
        cand, predictor = trained_candidates(task, ckpt["training"]), None
        if self.shell == "learned":
            cand = replace(cand, shell="learned", shell_checkpoint=str(shell_checkpoint))
            predictor = LearnedShell.from_checkpoint(Path(str(shell_checkpoint)))
            check_framing(predictor.config, get_task(task).object_view().fill,
                          f"--shell-checkpoint {shell_checkpoint}")
        return (model_decider(model, cand, shell_predictor=predictor),
                {**ckpt, "candidates": to_dict(cand)})

    def describe(self, m: dict[str, Any], out: Path) -> str:
        stop = m["stop"]
        loss = ("no offline steps" if m["first_loss"] is None
                else f"loss {m['first_loss']:.3f} -> {m['final_loss']:.3f}; fit "
                     f"{stop['steps']} steps ({stop['stopped']}; best held-out "
                     f"{_fmt(stop['best_heldout_loss'])} at step {stop['best_step']})"
                     f"{_refit_text(m)}")
        if m.get("init"):
            loss += (f"; continued from {m['init']['checkpoint']} after its "
                     f"{m['init']['total_steps']} steps")
        online = m["online"]
        extra = (f"; online {online['successes']}/{online['episodes']} successes"
                 if online else "")
        return (f"{m['samples']} labelled maps from {m['episodes']} stored episodes "
                f"({m['failed_demos']} failed demos, {m['unlabelled']} without a label); "
                f"{loss}{extra}; {m['seconds']:.0f} s on {m['processes']} process(es); "
                f"checkpoint {out}")


class Pick2PlaceOtherShell(Pick2Place):
    """The ablation of the shell predictor: the same checkpoints decided on the learned
    shell of another UNet than the one they were trained on (``--shell-checkpoint``; the
    rows record its SHA-256 and the checkpoint its own), as ``pick2place-oracle-shell``
    decides them on the true shell."""

    name = "pick2place-other-shell"
    shell_of_training = False
    checkpoint_of = "pick2place"


class Pick2PlaceOracleShell(Pick2Place):
    """The ablation of Pick2Place's learned shell: the same checkpoints decided on the
    object's true shell (the mesh ray-cast through the object view's mask), which is how
    they were trained (labels and kernels from stored demonstrations)."""

    name = "pick2place-oracle-shell"
    shell = "oracle"
    checkpoint_of = "pick2place"
