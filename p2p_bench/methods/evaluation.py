"""``p2p-bench evaluate``: a trained method on fixed test seeds, one result row per episode.

Test episodes are those of the ``test`` split (:func:`p2p_data.seeding.episode_seed`), which
never share a seed with training episodes; episode ``i`` is the same scene whatever else
runs (``split="train"`` runs the training split's instead: a checkpoint on the scenes it
learnt from). Methods (:data:`METHODS`): a Pick2Place, GT-State MLP or TransporterNet-SE(3)
checkpoint (Pick2Place on the learned shell of a ``--shell-checkpoint``, or
``pick2place-oracle-shell``, the same checkpoint on the true shell), ``oracle`` (the task's
demonstrator) or ``oracle-choice`` (ground truth's choice among Pick2Place's candidates).

Each row (:data:`COLUMNS`) holds the method, the table (task), the setting, the number of
demonstrations and the training seed (from the checkpoint), the episode index and seed,
success (0/1), the outcome's reason (:data:`p2p_data.store.schema.REASONS`, or
:data:`p2p_bench.methods.rollout.NO_PLACEMENT`), the decision time (s), and the task's
second criterion (:data:`CRITERIA`): Ravens' looser one for block insertion
(``ravens_success``), the strict one for the shelf (``strict_success``: no gripper contact
either), empty elsewhere. Rows go to a CSV, with the run's config beside it
(``.json``: the config, and the SHA-256 of the checkpoint and of the shell UNet decided
with, so a row names the bytes it came from whatever path they are at later), and the
summary gives the success rate with its 95% Wilson interval.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from p2p_bench.methods import METHODS as REGISTRY
from p2p_bench.methods import get_method
from p2p_bench.methods.rollout import rollout
from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.config import require, to_dict
from p2p_data.generation.config import GenConfig
from p2p_data.seeding import episode_seed
from p2p_data.version import package_version
from p2p_models.checkpoints import file_sha256
from p2p_models.pick2place.candidates import CandidateConfig

METHODS = tuple(REGISTRY)
"""The methods ``--method`` takes (the registry :data:`p2p_bench.methods.METHODS`, in its
order); ``oracle`` and ``oracle-choice`` (:mod:`p2p_bench.methods.oracle`) need no
checkpoint."""
COLUMNS = ("method", "table", "setting", "n_demos", "train_seed", "episode", "episode_seed",
           "success", "reason", "decision_s", "ravens_success", "strict_success")
LEGACY_COLUMNS = COLUMNS[:-1]
"""Rows written before ``strict_success`` (2026-12-21): read with it empty."""
CRITERIA = ("ravens_success", "strict_success")
"""A task's second criterion beside ``success``, from the outcome's details where it has one
(block insertion: Ravens' looser one; the shelf: the strict one, no gripper contact either);
empty elsewhere."""


@dataclass(frozen=True)
class EvalConfig:
    """Which test episodes: task, setting, how many, base seed."""

    task: str = "block-insertion"
    setting: str = ""
    episodes: int = 20
    seed: int = 0
    method: str = "pick2place"
    test_set: str = ""
    """The test episodes' object set where the task has one (shelf: ``ycb-like`` or
    ``ycb``); empty: the task's default."""
    ycb_root: str = ""
    split: str = "test"
    """``test`` (the table's episodes) or ``train``: the training split's first episodes,
    the scenes a demonstration-trained checkpoint learnt from (the ladder's rung between
    ``oracle-choice`` and the test scenes)."""
    shell_checkpoint: str = ""
    """The learned shell's UNet (``p2p-bench train-shell``) for a method that decides on it
    (Pick2Place); empty for every other (:meth:`Method.check_shell_checkpoint`)."""

    def __post_init__(self) -> None:
        require(self.episodes >= 1, f"episodes must be >= 1, got {self.episodes}")
        require(self.split in ("test", "train"), f"split must be test or train, got "
                f"{self.split!r}")
        require(self.method in METHODS, f"method must be one of {METHODS}, got "
                f"{self.method!r}")
        self.gen_config()  # validates task, setting and test set
        get_method(self.method).check_task(self.task)

    def gen_config(self) -> GenConfig:
        return GenConfig(task=self.task, n=self.episodes, split=self.split, setting=self.setting,
                         seed=self.seed, test_set=self.test_set, ycb_root=self.ycb_root)


def wilson(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95% Wilson score interval of a success rate (fractions); (nan, nan) when n = 0."""
    if n == 0:
        return float("nan"), float("nan")
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def evaluate(cfg: EvalConfig, checkpoint: Path | None, out: Path, progress: bool = True
             ) -> list[dict[str, Any]]:
    """Run every test episode (module docstring); rows written to ``out`` (CSV)."""
    decider, ckpt = get_method(cfg.method).decider(
        cfg.task, checkpoint, Path(cfg.shell_checkpoint) if cfg.shell_checkpoint else None)
    gen = cfg.gen_config()
    task_cfg = gen.task_config()
    lib, rows = gen.task_spec.library(task_cfg) or ObjectLibrary("hull"), []
    bar = tqdm(range(cfg.episodes), desc=f"evaluate {cfg.task} {gen.setting}", unit="ep",
               disable=not progress)
    for i in bar:
        seed = episode_seed(cfg.seed, cfg.task, cfg.split, i)
        r = rollout(decider, cfg.task, task_cfg, seed, lib)
        details = r.outcome.details if r.outcome is not None else {}
        rows.append({"method": cfg.method, "table": cfg.task, "setting": gen.setting,
                     "n_demos": ckpt["training"].get("n_demos", ""),
                     "train_seed": ckpt["seeds"].get("train", ""), "episode": i,
                     "episode_seed": seed, "success": int(r.success), "reason": r.reason,
                     "decision_s": round(r.decision_s, 3),
                     **{k: "" if k not in details else int(details[k]) for k in CRITERIA}})
        bar.set_postfix(success=f"{sum(x['success'] for x in rows)}/{len(rows)}")
    write_rows(out, rows, {"eval": to_dict(cfg),
                           "checkpoint": None if checkpoint is None else str(checkpoint),
                           "checkpoint_sha256": _sha(checkpoint),
                           "shell_sha256": _sha(cfg.shell_checkpoint),
                           "candidates": ckpt.get("candidates",
                                                  to_dict(CandidateConfig.for_task(cfg.task))),
                           "package_version": package_version()})
    return rows


def _sha(path: Path | str | None) -> str | None:
    """The file's SHA-256, or None for no file: what the rows were decided with, whatever
    path it is at later."""
    return file_sha256(path) if path else None


def write_rows(out: Path, rows: list[dict[str, Any]], config: dict[str, Any]) -> None:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    out.with_suffix(".json").write_text(json.dumps(config, indent=2) + "\n")


def summarise(rows: list[dict[str, Any]]) -> str:
    n, k = len(rows), sum(int(r["success"]) for r in rows)
    lo, hi = wilson(k, n)
    reasons: dict[str, int] = {}
    for r in rows:
        reasons[r["reason"]] = reasons.get(r["reason"], 0) + 1
    t = np.array([float(r["decision_s"]) for r in rows])
    line = (f"success {k}/{n} = {100 * k / n:.1f}% (95% Wilson {100 * lo:.1f}-{100 * hi:.1f}%)"
            f"; decision {np.median(t):.2f} s median; outcomes: "
            + ", ".join(f"{a} {b}" for a, b in sorted(reasons.items())))
    for key, label in zip(CRITERIA, ("Ravens' criterion", "strict (no gripper contact)"),
                          strict=True):
        got = [int(r[key]) for r in rows if r.get(key, "") != ""]
        if got:
            line += f"; {label} {sum(got)}/{len(got)}"
    return line
