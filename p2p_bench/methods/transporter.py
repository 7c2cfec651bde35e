"""The TransporterNet-SE(3) baseline through ``p2p-bench train`` and ``evaluate``.

Training data, from the same stores as Pick2Place and the GT-State MLP: each stored episode's
heightmap (fused from its 24 captures, :mod:`p2p_models.baselines.heightmap`) with each of its
successful attempts (block-insertion demos; shelf attempts with reward 1). Acting: the
heightmap of the episode's captures through the networks
(:func:`p2p_models.baselines.transporter_policy.act`), the action executed as it is.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from p2p_bench.methods.base import Method, TrainRequest, need_checkpoint
from p2p_bench.methods.rollout import Choice, Decider
from p2p_bench.methods.trainer import (
    StepBar,
    loss_metrics,
    open_training_data,
    seeded,
    write_loss_log,
)
from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.config import to_dict
from p2p_data.errors import UserError
from p2p_data.sim.attempt import Attempt
from p2p_data.sim.workspace import Workspace
from p2p_data.store.episodes import Store, read_arrays
from p2p_data.tasks.agent_input import AgentInput, from_store
from p2p_models.baselines.heightmap import HeightmapConfig, fuse
from p2p_models.baselines.transporter import TransporterConfig, TransporterSE3
from p2p_models.baselines.transporter_policy import act
from p2p_models.baselines.transporter_training import (
    ActionSample,
    TransporterTrainConfig,
    fit_transporter,
)
from p2p_models.checkpoints import load_transporter, save_transporter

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
    stores = open_training_data(data, task, episodes)
    samples = [s for store, ids in stores for s in collect_samples(store, ids, hm, progress)]
    if not samples:
        raise UserError(f"no successful attempt to learn from in {', '.join(data)}")
    model = seeded(seed, lambda: TransporterSE3(model_cfg))
    bar = StepBar(train.steps, "transporter", progress, digits=2)
    losses = fit_transporter(model, samples, hm, train, np.random.default_rng([seed, SEED_STREAM]),
                             bar)
    bar.close()
    metrics = loss_metrics(losses, start, episodes=stores.n_episodes, samples=len(samples))
    write_loss_log(out, losses)
    save_transporter(out, model, {"train": seed}, stores.identities,
                     {"method": "transporter", "task": task, "n_demos": stores.n_episodes,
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


class Transporter(Method):
    """TransporterNet-SE(3) (Ravens' 6DoF Transporter) on a top-down heightmap."""

    name = "transporter"

    def defaults(self) -> dict[str, Any]:
        d = TransporterTrainConfig()
        return {"steps": d.steps, "lr": d.lr}

    def _train(self, req: TrainRequest, out: Path, progress: bool) -> dict[str, Any]:
        d = TransporterTrainConfig()
        train = TransporterTrainConfig(steps=int(d.steps if req.steps is None else req.steps),
                                       lr=d.lr if req.lr is None else req.lr,
                                       augment=req.augment)
        return train_transporter(list(req.data), req.task, req.episodes, req.seed, train, out,
                                 progress=progress)

    def decider(self, task: str, checkpoint: Path | None, shell_checkpoint: Path | None = None
                ) -> tuple[Decider, dict[str, Any]]:
        checkpoint = need_checkpoint(self.name, checkpoint)
        tn, ckpt = load_transporter(checkpoint)
        trained = ckpt["training"].get("task")
        if trained != task:
            raise UserError(f"{checkpoint} was trained on {trained}, not {task}")
        return transporter_decider(tn, task), ckpt
