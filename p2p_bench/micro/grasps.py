"""Benchmark: do grasps sampled on a reconstructed shell lift the object in the simulator?

For each of ``objects`` items of each set (synthetic: train items; YCB-like: test items),
from a Generator seeded with ``[seed, set index, item index]``:

1. drop the object at a random orientation onto a floor (z = 0) and let it settle;
2. render the object view (:mod:`p2p_data.sim.object_view`; framed to ``fill`` of the image
   when set, as the shelf's) and reconstruct its shell with the
   chosen predictor (``oracle``: the true mesh ray-cast through the mask; ``learned``: the
   UNet of a checkpoint, from the depth image alone);
3. sample up to K diverse grasps on the shell (:func:`p2p_models.object.grasps.sample_grasps`);
4. execute ``per_object`` of them, drawn uniformly among the K, each in a world rebuilt from
   the settled scene's snapshot: approach, close, lift 10 cm, hold
   (:func:`p2p_data.sim.attempt.pick_and_lift`, the tasks' virtual gripper).

A trial is one executed grasp; it succeeds when the object is lifted and held without
slipping. Objects on which the sampler finds no feasible grasp (lying so that every width
across them exceeds the 85 mm opening, or only reachable from below the floor) run no trial;
they are counted, and listed by name, apart.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.assets.object_sets import object_names
from p2p_data.config import require
from p2p_data.geometry import make_transform, random_rotation
from p2p_data.sim.attempt import AttemptConfig, pick_and_lift
from p2p_data.sim.gripper import Gripper
from p2p_data.sim.object_view import ObjectViewConfig, object_view
from p2p_data.sim.world import SimConfig, SimEnv
from p2p_models.object.grasps import GraspConfig, sample_grasps
from p2p_models.object.predictors import ShellFactory, check_shell, shell_factory
from p2p_models.object.shell import reconstruct

SPLIT_OF_SET = {"synthetic": "train", "ycb-like": "test"}


@dataclass(frozen=True)
class GraspBenchConfig:
    """Objects per set, grasps executed per object, base seed."""

    objects: int = 30
    per_object: int = 4
    sets: tuple[str, ...] = ("synthetic", "ycb-like")
    seed: int = 0
    shell: str = "oracle"
    """``oracle`` (the true mesh ray cast) or ``learned`` (the UNet of ``checkpoint``)."""
    checkpoint: Path | None = None
    grasps: GraspConfig = field(default_factory=GraspConfig)
    fill: float | None = None
    """The object view's framing (:class:`p2p_data.sim.object_view.ObjectViewConfig`)."""

    def __post_init__(self) -> None:
        require(self.objects >= 1 and self.per_object >= 1, "objects and per_object >= 1")
        ObjectViewConfig(fill=self.fill)  # validates the framing
        check_shell(self.shell, self.checkpoint)
        require(all(s in SPLIT_OF_SET for s in self.sets), f"sets must be in {SPLIT_OF_SET}")


@dataclass(frozen=True)
class GraspTrials:
    """One set's outcome: executed grasps, lifts, failure reasons, objects without a grasp."""

    set_name: str
    objects: int
    trials: int
    lifted: int
    reasons: dict[str, int]
    no_grasp: tuple[str, ...]
    grasps_per_object: float
    seconds_per_object: float

    @property
    def rate(self) -> float:
        return self.lifted / self.trials if self.trials else float("nan")


def _settled_object(env: SimEnv, lib: ObjectLibrary, set_name: str, name: str,
                    rng: np.random.Generator) -> int:
    env.add_plane(0.0)
    obj = lib.get(set_name, name)
    body = lib.add(env, obj, make_transform(random_rotation(rng), (0.0, 0.0, 0.2)))
    env.settle(max_steps=2400)
    return body


def object_trials(set_name: str, name: str, rng: np.random.Generator, cfg: GraspBenchConfig,
                  lib: ObjectLibrary, make_shell: ShellFactory | None = None
                  ) -> tuple[int, list[str]]:
    """Grasps found on one object, and the outcome of each executed one ("lifted" or the
    failure reason); ``make_shell`` (default: the oracle) makes its shell predictor."""
    with SimEnv(SimConfig(renderer="tiny")) as env:
        body = _settled_object(env, lib, set_name, name, rng)
        gripper = Gripper(env)
        view = object_view(env, body, env.pose(body)[:3, 3], ObjectViewConfig(fill=cfg.fill))
        mesh = lib.get(set_name, name).mesh.copy().apply_transform(env.pose(body))
        shell_predictor = (make_shell or shell_factory("oracle"))(mesh, view.camera.T_world_cam)
        shell = reconstruct(shell_predictor, view.depth, view.mask, view.camera.intrinsics,
                            view.camera.T_world_cam)
        grasps = sample_grasps(shell, 0.0, rng, cfg.grasps)
        snap = env.snapshot()
    if not grasps:
        return 0, []
    picks = rng.choice(len(grasps), size=min(cfg.per_object, len(grasps)), replace=False)
    outcomes = []
    for k in picks:
        with SimEnv.from_snapshot(snap) as world:
            g = Gripper(world, bodies=gripper.bodies)
            ex = pick_and_lift(world, g, body, grasps[int(k)].T_world_G, AttemptConfig())
            outcomes.append("lifted" if ex.failure is None else ex.failure)
    return len(grasps), outcomes


def run_grasp_bench(cfg: GraspBenchConfig, progress: bool = True) -> list[GraspTrials]:
    """Every set's trials (module docstring)."""
    lib = ObjectLibrary("hull")
    make_shell = shell_factory(cfg.shell, cfg.checkpoint)
    rows = []
    for s_index, set_name in enumerate(cfg.sets):
        names = object_names(set_name, SPLIT_OF_SET[set_name], cfg.objects)
        outcomes: list[str] = []
        found, start = [], time.perf_counter()
        for i, name in enumerate(tqdm(names, desc=f"grasps {set_name}", unit="object",
                                      disable=not progress)):
            rng = np.random.default_rng([cfg.seed, s_index, i])
            n, out = object_trials(set_name, name, rng, cfg, lib, make_shell)
            found.append(n)
            outcomes += out
        counts = Counter(outcomes)
        none = tuple(nm for nm, n in zip(names, found, strict=True) if n == 0)
        rows.append(GraspTrials(set_name, len(names), len(outcomes), counts.pop("lifted", 0),
                                dict(counts), none, float(np.mean(found)),
                                (time.perf_counter() - start) / len(names)))
    return rows


def format_grasp_trials(rows: list[GraspTrials]) -> str:
    lines = ["set         objects  trials  lifted  rate    grasps/object  s/object  failures"]
    for r in rows:
        fails = ", ".join(f"{k} {v}" for k, v in sorted(r.reasons.items())) or "-"
        lines.append(f"{r.set_name:<11} {r.objects:7d}  {r.trials:6d}  {r.lifted:6d}  "
                     f"{100 * r.rate:5.1f}%  {r.grasps_per_object:13.1f}  "
                     f"{r.seconds_per_object:8.2f}  {fails}")
    for r in rows:
        if r.no_grasp:
            lines.append(f"{r.set_name}: no feasible grasp on {len(r.no_grasp)} of {r.objects} "
                         f"objects as they lay: {', '.join(r.no_grasp)}")
    return "\n".join(lines)
