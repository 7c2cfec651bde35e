"""The GT-State MLP baseline through ``p2p-bench train`` and ``evaluate``.

Training data, from the same stores as Pick2Place: each successful block-insertion
demonstration, and each successful stored shelf attempt, gives one (features, action) pair
(:mod:`p2p_models.baselines.gt_state`): the bodies' ground-truth initial poses, and the
attempt's pick and place. Acting: the features of the episode's ground truth through the
net, its action executed as it is (the baseline proposes one action; the workspace is the
simulator's to refuse).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from p2p_bench.methods.base import Method, TrainRequest, need_checkpoint
from p2p_bench.methods.rollout import Choice, Decider
from p2p_bench.methods.trainer import loss_metrics, open_training_data, seeded, write_loss_log
from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.errors import UserError
from p2p_data.sim.attempt import Attempt
from p2p_data.sim.workspace import Workspace
from p2p_data.store.episodes import Store, open_store, read_arrays
from p2p_data.tasks.agent_input import AgentInput, from_store
from p2p_models.baselines.gt_state import (
    GTStateConfig,
    GTStateMLP,
    GTStateTrainConfig,
    action_of,
    featurise,
    fit_gt_state,
    poses_of,
)
from p2p_models.checkpoints import load_gt_state, save_gt_state


def state_features(inp: AgentInput, cfg: GTStateConfig) -> np.ndarray:
    return featurise(inp.truth.body_poses, inp.truth.body_kinds, cfg.max_objects)


def collect_pairs(store: Store, episodes: list[int], cfg: GTStateConfig,
                  progress: bool = True) -> tuple[np.ndarray, np.ndarray, int]:
    """Features (N, F), actions (N, 10) of the successful attempts, and the episodes read."""
    xs, ys, lib = [], [], ObjectLibrary("hull")
    for i in tqdm(episodes, desc="reading states", unit="ep", disable=not progress):
        inp = from_store(store, i, lib)
        a = read_arrays(store, i, ["attempts/T_pick", "attempts/T_place", "attempts/reward"])
        for T_pick, T_place, r in zip(a["attempts/T_pick"], a["attempts/T_place"],
                                      a["attempts/reward"], strict=True):
            if float(r) == 1.0:
                xs.append(state_features(inp, cfg))
                ys.append(action_of(T_pick, T_place))
    f = cfg.features
    return (np.stack(xs) if xs else np.zeros((0, f), np.float32),
            np.stack(ys) if ys else np.zeros((0, 10), np.float32), len(episodes))


def train_gt_state(data: list[str], episodes: int, seed: int, steps: int, out: Path,
                   model_cfg: GTStateConfig | None = None, progress: bool = True,
                   lr: float = GTStateTrainConfig.lr, task: str | None = None
                   ) -> dict[str, Any]:
    """Fit the baseline on the stores' successful attempts; write its checkpoint. ``task``:
    the stores' task (default: the first store's)."""
    start = time.perf_counter()
    cfg = model_cfg or GTStateConfig()
    task = task or open_store(data[0], mode="r").attrs["task"]
    stores = open_training_data(data, task, episodes)
    pairs = [collect_pairs(store, ids, cfg, progress) for store, ids in stores]
    x, y = np.concatenate([p[0] for p in pairs]), np.concatenate([p[1] for p in pairs])
    if len(x) == 0:
        raise UserError(f"no successful attempt to learn from in {', '.join(data)}")
    model = seeded(seed, lambda: GTStateMLP(cfg))
    train = GTStateTrainConfig(steps=steps, lr=lr)
    losses = fit_gt_state(model, x, y, train, np.random.default_rng([seed, 0x67747374]))
    metrics = loss_metrics(losses, start, episodes=stores.n_episodes, samples=len(x))
    write_loss_log(out, losses)
    save_gt_state(out, model, {"train": seed}, stores.identities,
                  {"method": "gt-state", "task": task, "n_demos": stores.n_episodes,
                   "steps": steps, "data": list(data),
                   "optim": {"steps": train.steps, "batch": train.batch, "lr": train.lr}},
                  metrics)
    return metrics


def gt_state_decider(model: GTStateMLP) -> Decider:
    """The baseline's one action for an episode."""
    def choose(inp: AgentInput, ws: Workspace, rng: np.random.Generator) -> Choice:
        x = torch.from_numpy(state_features(inp, model.cfg))[None]
        T_pick, a_insert, T_place = poses_of(model.act(x)[0].numpy())
        return Choice(Attempt(T_pick, a_insert / np.linalg.norm(a_insert), T_place))
    return choose


class GTState(Method):
    """GT-State MLP (Ravens' design): ground-truth poses in, one action out."""

    name = "gt-state"
    loss_name = "NLL"

    def defaults(self) -> dict[str, Any]:
        d = GTStateTrainConfig()
        return {"steps": d.steps, "lr": d.lr}

    def _train(self, req: TrainRequest, out: Path, progress: bool) -> dict[str, Any]:
        d = GTStateTrainConfig()
        steps = d.steps if req.steps is None else req.steps
        lr = d.lr if req.lr is None else req.lr
        return train_gt_state(list(req.data), req.episodes, req.seed, int(steps), out,
                              progress=progress, lr=lr, task=req.task)

    def decider(self, task: str, checkpoint: Path | None, shell_checkpoint: Path | None = None
                ) -> tuple[Decider, dict[str, Any]]:
        gt, ckpt = load_gt_state(need_checkpoint(self.name, checkpoint))
        return gt_state_decider(gt), ckpt
