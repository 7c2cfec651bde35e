"""The TransporterNet-SE(3) baseline through ``p2p-bench train`` and ``evaluate``.

Training data, from the same stores as Pick2Place and the GT-State MLP: each stored episode's
heightmap (fused from its 24 captures, :mod:`p2p_models.heightmap`) with each of its
successful attempts (block-insertion demos; shelf attempts with reward 1). Acting: the
heightmap of the episode's captures through the networks
(:func:`p2p_models.transporter_policy.act`), the action executed as it is.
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
from p2p_data.config import to_dict
from p2p_data.errors import UserError
from p2p_data.object_library import ObjectLibrary
from p2p_data.store import Store, open_store, read_arrays
from p2p_data.workspace import Workspace
from p2p_models.checkpoints import DatasetIdentity, save_transporter
from p2p_models.heightmap import HeightmapConfig, fuse
from p2p_models.transporter import TransporterConfig, TransporterSE3
from p2p_models.transporter_policy import act
from p2p_models.transporter_training import (
    ActionSample,
    TransporterTrainConfig,
    fit_transporter,
)

SEED_STREAM = 0x74726E73
"""Second word of the training Generator's seed."""


def collect_samples(store: Store, episodes: list[int], hm: HeightmapConfig,
                    progress: bool = True) -> list[ActionSample]:
    """One sample per successful attempt of the episodes (module docstring)."""
    out, lib = [], ObjectLibrary("hull")
    for i in tqdm(episodes, desc="heightmaps", unit="ep", disable=not progress):
        a = read_arrays(store, i, ["attempts/T_pick", "attempts/T_place", "attempts/reward"])
        wins = [(P, Q) for P, Q, r in zip(a["attempts/T_pick"], a["attempts/T_place"],
                                          a["attempts/reward"], strict=True) if float(r) == 1]
        if not wins:
            continue
        image = fuse(from_store(store, i, lib).captures, hm).image()
        out += [ActionSample(image, P, Q) for P, Q in wins]
    return out


def train_transporter(data: list[str], task: str, episodes: int, seed: int,
                      train: TransporterTrainConfig, out: Path,
                      model_cfg: TransporterConfig | None = None, progress: bool = True
                      ) -> dict[str, Any]:
    """Fit the baseline on the stores' successful attempts; write its checkpoint."""
    start = time.perf_counter()
    hm = HeightmapConfig.for_task(task)
    samples, idents, n_eps = [], [], 0
    for path in data:
        store = open_store(path, mode="r")
        if store.attrs["task"] != task:
            raise UserError(f"{path} holds {store.attrs['task']} episodes, not {task}")
        ids = first_episodes(store, episodes)
        samples += collect_samples(store, ids, hm, progress)
        n_eps += len(ids)
        idents.append(DatasetIdentity(str(store.path), store.attrs["config_sha256"], len(ids)))
    if not samples:
        raise UserError(f"no successful attempt to learn from in {', '.join(data)}")
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        model = TransporterSE3(model_cfg)
    bar = tqdm(total=train.steps, desc="transporter", unit="step", disable=not progress)

    def step(i: int, loss: float) -> None:
        bar.update(1)
        if i % 20 == 0:
            bar.set_postfix(loss=f"{loss:.2f}")

    losses = fit_transporter(model, samples, hm, train, np.random.default_rng([seed, SEED_STREAM]),
                             step)
    bar.close()
    metrics = {"episodes": n_eps, "samples": len(samples),
               "first_loss": float(np.mean(losses[:20])),
               "final_loss": float(np.mean(losses[-50:])),
               "seconds": time.perf_counter() - start}
    save_transporter(out, model, {"train": seed}, idents,
                     {"method": "transporter", "task": task, "n_demos": n_eps,
                      "data": list(data), "heightmap": to_dict(hm),
                      "optim": to_dict(train)}, metrics)
    return metrics


def transporter_decider(model: TransporterSE3, task: str) -> Decider:
    """The baseline's one action for an episode."""
    hm = HeightmapConfig.for_task(task)

    def choose(inp: AgentInput, ws: Workspace, rng: np.random.Generator) -> Choice:
        T_pick, a_insert, T_place = act(model, fuse(inp.captures, hm))
        return Choice(Attempt(T_pick, a_insert, T_place))
    return choose
