"""Benchmark: each scene representation's depth along insertion directions, against the oracle.

For ``episodes`` test scenes of each task (built from their seeds, so the simulator's world is
at hand for the oracle), every backend is fitted to the scene's 24 captures and renders depth
for 16 insertion directions it never saw (:mod:`p2p_models.scene.views`: shelf, a 40 degree
cone around +y, never upward; block insertion, around the fixture's slot, into it), each
view 0.6 m back from the target along ``-d``, at the capture resolution (the NeRF at half of
it, its "low resolution"; the oracle then renders at the same size). Against the oracle's
render of the same view, over pixels where the oracle sees a surface nearer than 2 m:

* median absolute depth error (mm), and the share of pixels within 1 cm (an empty render
  pixel counts as wrong);
* time to fit plus the 16 renders (s), per scene.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from p2p_data.config import require
from p2p_data.seeding import episode_seed
from p2p_data.sim.world import SimConfig, SimEnv
from p2p_data.tasks import TASKS, Scene, build_scene, observe
from p2p_models.scene.nerf import NeRFConfig, NeRFScene
from p2p_models.scene.representation import OracleScene, SceneRepresentation, TSDFScene
from p2p_models.scene.views import insertion_directions, view_pose

BACKENDS: dict[str, Callable[[ScenesBenchConfig], SceneRepresentation]] = {
    "tsdf": lambda cfg: TSDFScene(),
    "nerf": lambda cfg: NeRFScene(NeRFConfig(seconds=cfg.nerf_seconds)),
}
DOWNSAMPLE = {"tsdf": 1, "nerf": 2}
"""Render size divisor per backend: the NeRF renders (and is scored) at half resolution."""


@dataclass(frozen=True)
class ScenesBenchConfig:
    """Scenes per task, backends, directions per scene."""

    episodes: int = 3
    backends: tuple[str, ...] = ("tsdf",)
    directions: int = 16
    distance: float = 0.6
    nerf_seconds: float = 240.0
    """CPU fitting budget of the NeRF per scene (s)."""
    seed: int = 0

    def __post_init__(self) -> None:
        require(self.episodes >= 1 and self.directions >= 1, "episodes, directions >= 1")
        unknown = sorted(set(self.backends) - set(BACKENDS))
        require(not unknown, f"unknown backends {unknown}; known: {sorted(BACKENDS)}")


@dataclass(frozen=True)
class SceneScore:
    task: str
    backend: str
    median_mm: float
    within_1cm: float
    seconds: float


def scene_directions(scene: Scene, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Target point (3,) and ``n`` insertion directions (n, 3) of a task scene."""
    point, axis, half_angle, max_z = scene.placement_cone
    return point, insertion_directions(axis, half_angle, n, max_z=max_z)


def _score(depth: np.ndarray, truth: np.ndarray) -> np.ndarray:
    valid = (truth > 0) & (truth < 2.0)
    return np.abs(np.where(depth > 0, depth, np.inf)[valid] - truth[valid])


def score_scene(scene: Scene, backends: tuple[str, ...], cfg: ScenesBenchConfig
                ) -> dict[str, tuple[np.ndarray, float]]:
    """Per backend: the absolute errors over every direction's valid pixels, and seconds."""
    caps = observe(scene).captures
    target, dirs = scene_directions(scene, cfg.directions)
    views = [view_pose(target, d, cfg.distance) for d in dirs]
    oracle = OracleScene(scene.snapshot, caps.near, caps.far)
    h, w = caps.intrinsics.height, caps.intrinsics.width
    truths = {k: [oracle.render_depth(caps.intrinsics, T, h // k, w // k) for T in views]
              for k in {DOWNSAMPLE[b] for b in backends}}
    oracle.close()
    out = {}
    for name in backends:
        k = DOWNSAMPLE[name]
        start = time.perf_counter()
        rep = BACKENDS[name](cfg)
        rep.fit(caps)
        renders = [rep.render_depth(caps.intrinsics, T, h // k, w // k) for T in views]
        seconds = time.perf_counter() - start
        out[name] = (np.concatenate([_score(d, t) for d, t in zip(renders, truths[k],
                                                                  strict=True)]), seconds)
    return out


def run_scenes_bench(cfg: ScenesBenchConfig, progress: bool | None = None
                     ) -> list[SceneScore]:
    """Every task's scores (module docstring); ``progress``: a bar over scenes with the rate
    (None: only on a terminal)."""
    rows = []
    bar = tqdm(total=len(TASKS) * cfg.episodes, desc="scenes", unit="scene",
               disable=None if progress is None else not progress)
    for task, spec in TASKS.items():
        task_cfg = spec.config(spec.settings[0], spec.capture(), SimConfig())
        errs: dict[str, list[np.ndarray]] = {b: [] for b in cfg.backends}
        secs: dict[str, list[float]] = {b: [] for b in cfg.backends}
        for i in range(cfg.episodes):
            bar.set_postfix(task=task)
            with SimEnv(task_cfg.sim) as env:
                scene = build_scene(env, task_cfg, episode_seed(cfg.seed, task, "test", i))
                for name, (e, s) in score_scene(scene, cfg.backends, cfg).items():
                    errs[name].append(e)
                    secs[name].append(s)
            bar.update()
        for name in cfg.backends:
            e = np.concatenate(errs[name])
            rows.append(SceneScore(task, name, 1000 * float(np.median(e)),
                                   float(np.mean(e < 0.01)), float(np.mean(secs[name]))))
    bar.close()
    return rows


def format_scene_scores(rows: list[SceneScore]) -> str:
    lines = ["task             backend  median error (mm)  within 1 cm  fit + 16 renders (s)"]
    lines += [f"{r.task:<16} {r.backend:<8} {r.median_mm:17.2f}  {100 * r.within_1cm:10.1f}%"
              f"  {r.seconds:20.2f}" for r in rows]
    return "\n".join(lines)
