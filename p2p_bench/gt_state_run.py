"""The GT-State MLP baseline through ``p2p-bench train`` and ``evaluate``.

Training data, from the same stores as Pick2Place: each successful block-insertion
demonstration, and each successful stored shelf attempt, gives one (features, action) pair
(:mod:`p2p_models.gt_state`): the bodies' ground-truth initial poses, and the attempt's pick
and place. Acting: the features of the episode's ground truth through the net, its action
executed as it is (the baseline proposes one action; the workspace is the simulator's to
refuse).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from p2p_bench.rollout import Choice, Decider
from p2p_bench.training import first_episodes
from p2p_data.agent_input import AgentInput, from_store
from p2p_data.attempt import Attempt
from p2p_data.errors import UserError
from p2p_data.object_library import ObjectLibrary
from p2p_data.store import Store, open_store, read_arrays
from p2p_data.workspace import Workspace
from p2p_models.checkpoints import DatasetIdentity, save_gt_state
from p2p_models.gt_state import (
    GTStateConfig,
    GTStateMLP,
    GTStateTrainConfig,
    action_of,
    featurise,
    fit_gt_state,
    poses_of,
)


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
                   lr: float = GTStateTrainConfig.lr) -> dict[str, Any]:
    """Fit the baseline on the stores' successful attempts; write its checkpoint."""
    start = time.perf_counter()
    cfg = model_cfg or GTStateConfig()
    xs, ys, idents, n_eps = [], [], [], 0
    for path in data:
        store = open_store(path, mode="r")
        x, y, n = collect_pairs(store, first_episodes(store, episodes), cfg, progress)
        xs.append(x)
        ys.append(y)
        n_eps += n
        idents.append(DatasetIdentity(str(store.path), store.attrs["config_sha256"], n))
    x, y = np.concatenate(xs), np.concatenate(ys)
    if len(x) == 0:
        raise UserError(f"no successful attempt to learn from in {', '.join(data)}")
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        model = GTStateMLP(cfg)
    train = GTStateTrainConfig(steps=steps, lr=lr)
    losses = fit_gt_state(model, x, y, train, np.random.default_rng([seed, 0x67747374]))
    metrics = {"episodes": n_eps, "samples": len(x), "first_loss": losses[0],
               "final_loss": float(np.mean(losses[-50:])), "seconds": time.perf_counter() - start}
    save_gt_state(out, model, {"train": seed}, idents,
                  {"method": "gt-state", "n_demos": n_eps, "steps": steps, "data": list(data),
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
