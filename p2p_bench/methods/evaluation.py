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
either), empty elsewhere; and ``detail``, what the outcome measured (:func:`outcome_detail`:
which bodies met and how deep, how far a grasped object slipped, how far a released one
moved), for reading where success is lost. Rows go to a CSV, with the run's config beside it
(``.json``: the config, and the SHA-256 of the checkpoint and of the shell UNet decided
with, so a row names the bytes it came from whatever path they are at later), and the
summary gives the success rate with its 95% Wilson interval.

A long evaluation resumes: each finished episode's row is appended to a journal beside the
output (:func:`journal_path`, one JSON line each after a first line naming the run: its
config and the SHA-256 of the checkpoint and shell), and a rerun with the same run takes
those rows and runs only the episodes after them (each episode's scene and policy draws
come from its own seed, so the rows are those of an uninterrupted run but for
``decision_s``). A journal of another run is set aside (renamed ``.stale``), never pooled.
The journal is removed once the CSV is written; the config records how many rows it gave.
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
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
from p2p_data.version import environment, package_version
from p2p_models.checkpoints import file_sha256
from p2p_models.pick2place.candidates import CandidateConfig

METHODS = tuple(REGISTRY)
"""The methods ``--method`` takes (the registry :data:`p2p_bench.methods.METHODS`, in its
order); ``oracle`` and ``oracle-choice`` (:mod:`p2p_bench.methods.oracle`) need no
checkpoint."""
COLUMNS = ("method", "table", "setting", "n_demos", "train_seed", "episode", "episode_seed",
           "success", "reason", "decision_s", "ravens_success", "strict_success", "detail")
LEGACY_COLUMNS = (COLUMNS[:-2], COLUMNS[:-1])
"""Headers of rows written before ``strict_success`` (2026-12-21) and before ``detail``
(2026-12-23): read with those empty."""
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


def evaluate(cfg: EvalConfig, checkpoint: Path | None, out: Path, progress: bool = True,
             stop_at: float | None = None) -> list[dict[str, Any]] | None:
    """Run every test episode (module docstring); rows written to ``out`` (CSV), resuming
    from ``out``'s journal where a run of the same config and files was cut off.
    ``stop_at``: a :func:`time.monotonic` time after which no episode is started; None
    (nothing written but the journal) when that left episodes to run."""
    decider, ckpt = get_method(cfg.method).decider(
        cfg.task, checkpoint, Path(cfg.shell_checkpoint) if cfg.shell_checkpoint else None)
    gen = cfg.gen_config()
    task_cfg = gen.task_config()
    lib = gen.task_spec.library(task_cfg) or ObjectLibrary("hull")
    run = {"eval": to_dict(cfg), "checkpoint_sha256": _sha(checkpoint),
           "shell_sha256": _sha(cfg.shell_checkpoint)}
    journal = Journal(journal_path(Path(out)), run)
    rows = [{"detail": "", **r} for r in journal.rows[:cfg.episodes]]
    bar = tqdm(range(len(rows), cfg.episodes), desc=f"evaluate {cfg.task} {gen.setting}",
               unit="ep", disable=not progress, initial=len(rows), total=cfg.episodes)
    for i in bar:
        if stop_at is not None and time.monotonic() > stop_at:
            bar.close()
            return None
        seed = episode_seed(cfg.seed, cfg.task, cfg.split, i)
        r = rollout(decider, cfg.task, task_cfg, seed, lib)
        details = r.outcome.details if r.outcome is not None else {}
        rows.append({"method": cfg.method, "table": cfg.task, "setting": gen.setting,
                     "n_demos": ckpt["training"].get("n_demos", ""),
                     "train_seed": ckpt["seeds"].get("train", ""), "episode": i,
                     "episode_seed": seed, "success": int(r.success), "reason": r.reason,
                     "decision_s": round(r.decision_s, 3),
                     **{k: "" if k not in details else int(details[k]) for k in CRITERIA},
                     "detail": outcome_detail(details)})
        journal.append(rows[-1])
        bar.set_postfix(success=f"{sum(x['success'] for x in rows)}/{len(rows)}")
    write_rows(out, rows, {"eval": run["eval"],
                           "checkpoint": None if checkpoint is None else str(checkpoint),
                           "checkpoint_sha256": run["checkpoint_sha256"],
                           "shell_sha256": run["shell_sha256"],
                           "candidates": ckpt.get("candidates",
                                                  to_dict(CandidateConfig.for_task(cfg.task))),
                           "package_version": package_version(),
                           "environment": environment(),
                           "resumed_episodes": min(len(journal.rows), cfg.episodes)})
    journal.path.unlink(missing_ok=True)
    return rows


def outcome_detail(details: dict[str, Any]) -> str:
    """One line of what an outcome measured: the execution's own text (contacts with body
    ids and depth in m, slip), else the released object's motion (m, degrees); a virtual
    gripper's recorded contact after a ``;``."""
    text = str(details.get("detail", ""))
    if not text and "moved" in details:
        text = f"moved {details['moved']:.4f} m, turned {details['turned_deg']:.1f} deg"
        if "others_moved" in details:
            text += (f"; others moved {details['others_moved']:.4f} m, turned "
                     f"{details['others_turned_deg']:.1f} deg")
    touched = details.get("gripper_contact", "")
    return f"{text}; {touched}" if touched else text


def journal_path(out: Path) -> Path:
    """The journal of an evaluation into ``out`` (module docstring)."""
    return out.with_name(out.name + ".episodes.jsonl")


class Journal:
    """An evaluation's finished rows, one JSON line each, after a line naming the run
    (module docstring); ``rows``: those a cut-off run of the same ``run`` left."""

    def __init__(self, path: Path, run: dict[str, Any]) -> None:
        self.path, self.rows = path, []
        run = json.loads(json.dumps(run))  # as read back: tuples are lists
        if path.exists():
            lines = path.read_text().splitlines()
            if lines and json.loads(lines[0]) == run:
                # a line cut off mid-write (the run killed there) is not a row
                self.rows = [json.loads(x) for x in lines[1:] if x.endswith("}")]
            else:
                os.replace(path, path.with_name(path.name + ".stale"))
        if not self.rows:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(run) + "\n")
        elif not lines[-1].endswith("}"):
            path.write_text("\n".join([lines[0], *map(json.dumps, self.rows)]) + "\n")

    def append(self, row: dict[str, Any]) -> None:
        with open(self.path, "a") as f:
            f.write(json.dumps(row) + "\n")
            f.flush()
            os.fsync(f.fileno())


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
