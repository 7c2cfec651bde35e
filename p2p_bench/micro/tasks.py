"""Benchmark: time per episode of each task, split into scene building, rendering, attempts.

For each task (shelf placing, fully accessible; block insertion, ID) it builds ``episodes``
scenes from fixed test-split seeds at the default capture resolution, then times
* **settling**: building the scene and letting it come to rest (object meshes are prepared
  once per process; one warm-up episode, not counted, makes that cost not count either),
* **rendering**: the 24 captures plus the object view,
* **attempts**: ``attempts`` executions per episode (the oracle's for block insertion, the
  explorer's for shelf placing), each from the saved initial state.
All figures come from one run; compare the split, not seconds across machines.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.config import require
from p2p_data.seeding import episode_seed
from p2p_data.sim.attempt import Outcome
from p2p_data.sim.world import SimConfig, SimEnv
from p2p_data.tasks import TASKS, Scene, Task, TaskConfig, build_scene, observe
from p2p_data.viz.preview import save_capture_sheet


@dataclass(frozen=True)
class TaskBenchConfig:
    """Episodes per task, attempts per episode, base seed."""

    episodes: int = 3
    attempts: int = 5
    seed: int = 0
    sheets: Path | None = None
    """Folder to write each task's first timed episode's capture sheet (PNG) into."""

    def __post_init__(self) -> None:
        require(self.episodes >= 1 and self.attempts >= 1, "episodes and attempts must be >= 1")


@dataclass(frozen=True)
class TaskTiming:
    task: str
    episodes: int
    settle_s: float
    render_s: float
    attempts_s: float
    attempts: int
    successes: int


def _attempts(task: Task, scene: Scene, n: int, rng: np.random.Generator
              ) -> tuple[int, int]:
    """``n`` of the attempts the task stores (its demonstration, repeated, or exploration's
    random attempts, fewer if it finds none)."""
    outcomes: list[Outcome] = []
    while len(outcomes) < n:
        got = task.stored_attempts(scene, min(n - len(outcomes), task.max_attempts), rng)
        if not got:
            break
        outcomes += [o for _, o in got]
    return len(outcomes), sum(o.reward for o in outcomes)


def _episode(task: Task, cfg: TaskConfig, seed: int, n_attempts: int, lib: ObjectLibrary,
             sheet: Path | None = None) -> tuple[float, float, float, int, int]:
    with SimEnv(cfg.sim) as env:
        t0 = time.perf_counter()
        scene = build_scene(env, cfg, seed, lib)
        t1 = time.perf_counter()
        obs = observe(scene)
        t2 = time.perf_counter()
        if sheet is not None:
            sheet.parent.mkdir(parents=True, exist_ok=True)
            save_capture_sheet(obs.captures, sheet, title=f"{task.name} seed {seed}")
        n, ok = _attempts(task, scene, n_attempts, np.random.default_rng(seed))
        t3 = time.perf_counter()
    return t1 - t0, t2 - t1, t3 - t2, n, ok


def run_task_bench(cfg: TaskBenchConfig) -> list[TaskTiming]:
    """Timings per task (means per episode)."""
    rows = []
    lib = ObjectLibrary()
    for name, task in TASKS.items():
        task_cfg = task.config(task.settings[0], task.capture(), SimConfig())
        seeds = [episode_seed(cfg.seed, name, "test", i) for i in range(cfg.episodes + 1)]
        _episode(task, task_cfg, seeds[0], 1, lib)  # warm-up: object preparation, imports
        sheets = [cfg.sheets / f"{name}-test-episode1.png" if cfg.sheets and i == 0 else None
                  for i in range(cfg.episodes)]
        runs = np.array([_episode(task, task_cfg, s, cfg.attempts, lib, sheet)
                         for s, sheet in zip(seeds[1:], sheets, strict=True)])
        mean = runs.mean(axis=0)
        rows.append(TaskTiming(name, cfg.episodes, float(mean[0]), float(mean[1]),
                               float(mean[2]), int(runs[:, 3].sum()), int(runs[:, 4].sum())))
    return rows


def format_task_timings(rows: list[TaskTiming]) -> str:
    """A text table: seconds per episode in each phase and their shares."""
    head = (f"{'task':<17}{'episodes':>9}{'settle s':>10}{'render s':>10}{'attempts s':>12}"
            f"{'s/attempt':>11}{'share settle/render/attempts':>31}{'successes':>11}")
    lines = [head]
    for r in rows:
        total = r.settle_s + r.render_s + r.attempts_s
        share = "/".join(f"{100 * x / total:.0f}%" for x in (r.settle_s, r.render_s,
                                                             r.attempts_s))
        per = r.attempts_s * r.episodes / max(r.attempts, 1)
        lines.append(f"{r.task:<17}{r.episodes:>9}{r.settle_s:>10.2f}{r.render_s:>10.2f}"
                     f"{r.attempts_s:>12.2f}{per:>11.3f}{share:>31}"
                     f"{f'{r.successes}/{r.attempts}':>11}")
    return "\n".join(lines)
