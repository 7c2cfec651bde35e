"""Train the learned shell predictor, and score shell predictors against the oracle.

``train-shell``: exact shells of synthetic training shapes (:mod:`p2p_models.object.shell_data`),
a UNet fitted to them (:mod:`p2p_models.object.shell_net`), the checkpoint saved with its configs.

``eval-shell``: on held-out objects (YCB-like test items by default, never seen in training),
for every predictor, against the oracle's exact shell:

* **exit-depth error**: mean absolute difference of exit depth over the mask's pixels (mm);
* **Chamfer distance**: symmetric mean nearest-neighbour distance between the predicted
  shell's points (entry and exit, camera frame) and the oracle's (mm).

Besides the network it scores two reference predictors, so its numbers mean something:
``entry`` (exit = entry: a zero-thickness shell, what the depth image alone gives) and
``mean-thickness`` (every pixel gets the training set's mean thickness).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from p2p_data.assets.object_sets import object_names
from p2p_data.camera import Intrinsics
from p2p_data.config import require
from p2p_models.object.shell import Shell
from p2p_models.object.shell_data import ShellDataConfig, ShellSamples, make_samples
from p2p_models.object.shell_net import (
    LearnedShell,
    ShellTrainConfig,
    load_checkpoint,
    save_checkpoint,
    train_shell,
)

DEFAULT_CHECKPOINT = Path("runs/shell/shell_unet.pt")


def run_train_shell(cfg: ShellTrainConfig, out: Path, progress: bool = True) -> dict:
    """Make the data, train, save; returns a summary (samples, first/last loss, seconds)."""
    start = time.perf_counter()
    samples = make_samples(cfg.data, progress=progress)
    net, losses = train_shell(samples, cfg, progress=progress)
    seconds = time.perf_counter() - start
    save_checkpoint(out, net, cfg, losses, samples, seconds)
    tail = max(1, len(losses) // 20)
    return {"samples": len(samples.names), "objects": len(set(samples.names)),
            "loss_first_m": float(np.mean(losses[:tail])),
            "loss_last_m": float(np.mean(losses[-tail:])), "seconds": seconds, "out": str(out)}


@dataclass(frozen=True)
class ShellScore:
    predictor: str
    exit_error_mm: float
    chamfer_mm: float


def _points(entry: np.ndarray, exit_: np.ndarray, mask: np.ndarray, intr: Intrinsics
            ) -> np.ndarray:
    """Entry and exit points (camera frame) of one sample's shell, stacked."""
    return np.concatenate(Shell(entry, exit_, mask, intr, np.eye(4)).points())


def chamfer(a: np.ndarray, b: np.ndarray) -> float:
    """Symmetric mean nearest-neighbour distance (m) between point sets (N, 3), (M, 3)."""
    return 0.5 * (float(cKDTree(b).query(a)[0].mean()) + float(cKDTree(a).query(b)[0].mean()))


def score_predictions(samples: ShellSamples, predictions: dict[str, np.ndarray]
                      ) -> list[ShellScore]:
    """Exit-depth error and Chamfer distance of each predictor's exit depths (N, S, S)."""
    rows = []
    for name, exits in predictions.items():
        err, cham = [], []
        for i, (e, x_true, x_pred, m) in enumerate(zip(samples.entry, samples.exit, exits,
                                                       samples.mask, strict=True)):
            intr = samples.intrinsics(i)
            err.append(np.abs(x_pred - x_true)[m].mean())
            cham.append(chamfer(_points(e, x_pred, m, intr), _points(e, x_true, m, intr)))
        rows.append(ShellScore(name, 1000 * float(np.mean(err)), 1000 * float(np.mean(cham))))
    return rows


def run_eval_shell(checkpoint: Path, data: ShellDataConfig, progress: bool = True
                   ) -> list[ShellScore]:
    """Score the checkpoint's UNet and the two references on ``data`` (module docstring)."""
    net, cfg, ckpt = load_checkpoint(checkpoint)
    overlap = set(ckpt["train_objects"]) & set(object_names(data.set_name, data.split,
                                                             data.objects))
    require(not overlap, f"evaluation objects seen in training: {sorted(overlap)[:5]}")
    samples = make_samples(replace(data, crop=cfg.data.crop), progress=progress)
    learned = LearnedShell(net, cfg.data.crop)
    unet = np.stack([learned.predict_exit(e, m, samples.intrinsics(i)) for i, (e, m) in
                     enumerate(zip(samples.entry, samples.mask, strict=True))])
    train_thick = float(ckpt["train_mean_thickness"])
    return score_predictions(samples, {
        "unet": unet, "entry": samples.entry,
        "mean-thickness": np.where(samples.mask, samples.entry + train_thick, 0.0)})


def format_scores(rows: list[ShellScore], data: ShellDataConfig) -> str:
    framed = "" if data.fill is None else (f", framed to {data.fill[0]:.2f}-{data.fill[1]:.2f}"
                                           " of the image")
    lines = [f"shells of {data.objects} {data.set_name} {data.split} objects x {data.views} "
             f"views ({data.orientation} orientations{framed}), against the oracle",
             "predictor        exit-depth error (mm)  Chamfer (mm)"]
    lines += [f"{r.predictor:<16} {r.exit_error_mm:21.2f}  {r.chamfer_mm:12.2f}" for r in rows]
    return "\n".join(lines)
