"""What the shelf's measuring scripts share: the arguments that name scenes, and each scene's
object seen as the task sees it (``object_view_share.py``, ``shell_bottom.py``)."""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from dataclasses import dataclass, replace

import numpy as np
import trimesh

from p2p_data.seeding import episode_seed
from p2p_data.sim.object_view import ObjectView, object_view
from p2p_data.sim.world import SimConfig, SimEnv
from p2p_data.tasks import get_task
from p2p_data.tasks.shelf_scene import ShelfTaskConfig


def scene_arguments(ap: argparse.ArgumentParser, episodes: int) -> None:
    """``--split``, ``--episodes`` (default ``episodes``) and ``--seed`` (the base seed)."""
    ap.add_argument("--split", default="test", choices=("train", "test"))
    ap.add_argument("--episodes", type=int, default=episodes)
    ap.add_argument("--seed", type=int, default=0, help="base seed")


def shelf_config() -> ShelfTaskConfig:
    """The fully accessible shelf's task config (both settings' scenes are the same)."""
    task = get_task("shelf")
    return task.config("full", task.capture(), SimConfig())


@dataclass
class SeenObject:
    """A scene's object to place: its library key, its true mesh where it lies (world, m),
    its centre, and the task's object view of it (with ``unframed``, also the view from the
    fixed distance)."""

    episode: int
    key: str
    mesh_world: trimesh.Trimesh
    centre: np.ndarray
    view: ObjectView
    unframed: ObjectView | None = None


def seen_objects(args: argparse.Namespace, unframed: bool = False) -> Iterator[SeenObject]:
    """Each of ``args.episodes`` shelf scenes of ``args.split`` from base seed ``args.seed``,
    built from its seed as the task builds it, and its object as its object view sees it."""
    task, cfg = get_task("shelf"), shelf_config()
    lib = task.library(cfg)
    for i in range(args.episodes):
        with SimEnv(cfg.sim) as env:
            scene = task.build_scene(env, cfg, episode_seed(args.seed, "shelf", args.split, i),
                                     lib)
            T = env.pose(scene.target)
            mesh = scene.target_object.mesh.copy().apply_transform(T)
            view = object_view(env, scene.target, T[:3, 3], cfg.object_view)
            fixed = (object_view(env, scene.target, T[:3, 3], replace(cfg.object_view, fill=None))
                     if unframed else None)
        yield SeenObject(i, scene.target_object.key, mesh, T[:3, 3].copy(), view, fixed)
