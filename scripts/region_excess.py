"""Where a chosen shelf placement lies against the target region, modelled and true:
``python scripts/region_excess.py --method pick2place-oracle-shell --episodes 9,10,26,31``.

For each fully accessible test episode (``episode_seed(seed, "shelf", "test", i)``) the
checkpoint decides as ``p2p-bench evaluate`` does, then prints, per face of the region
(-x -y -z +x +y +z of its box frame; +y points into the shelf), how far (mm, positive:
outside) the object's true convex hull and the agent's model (its TSDF's inside-voxel
centres) reach past that face at the planned pose, and where the executed attempt released
the object against that pose. The shelf counts a placement ``outside_target`` where the
true hull passes a face by more than its 5 mm tolerance (``ShelfConfig.region_tol``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from p2p_bench.methods import get_method
from p2p_bench.methods.rollout import POLICY_STREAM
from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.generation.config import GenConfig
from p2p_data.geometry import OrientedBox, invert_transform, transform_points
from p2p_data.seeding import episode_seed
from p2p_data.sim.attempt import execute
from p2p_data.sim.world import SimEnv
from p2p_data.tasks import build_scene
from p2p_data.tasks.agent_input import from_scene


def face_excess(region: OrientedBox, points: np.ndarray) -> np.ndarray:
    """(6,) mm: how far ``points`` (N, 3, world) reach past each face (-x -y -z +x +y +z)."""
    local = transform_points(invert_transform(region.T_world_box), points)
    lo = (-region.half_extents - local).max(axis=0)
    hi = (local - region.half_extents).max(axis=0)
    return np.round(np.concatenate([lo, hi]) * 1000, 1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--method", default="pick2place",
                    choices=["pick2place", "pick2place-oracle-shell"])
    ap.add_argument("--checkpoint", default="results/cpu/trials/shelf/round-10/pick2place.pt")
    ap.add_argument("--shell-checkpoint", default="results/cpu/checkpoints/shell_unet-fill70.pt")
    ap.add_argument("--episodes", default="9,10,26,31", help="test episode indices, a,b,c")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    np.set_printoptions(suppress=True)
    shell = Path(a.shell_checkpoint) if a.method == "pick2place" else None
    decider, _ = get_method(a.method).decider("shelf", Path(a.checkpoint), shell)
    gen = GenConfig(task="shelf", n=1, split="test", setting="full", seed=a.seed)
    tc = gen.task_config()
    lib = gen.task_spec.library(tc) or ObjectLibrary("hull")
    for ep in (int(x) for x in a.episodes.split(",")):
        seed = episode_seed(a.seed, "shelf", "test", ep)
        with SimEnv(tc.sim) as env:
            scene = build_scene(env, tc, seed, lib)
            ch = decider(from_scene(scene, "shelf"), scene.workspace,
                         np.random.default_rng([seed, POLICY_STREAM]))
        print(f"episode {ep}: {scene.target_object.key}", flush=True)
        if ch.attempt is None:
            print(f"  no attempt ({ch.reason})")
            continue
        att, hull = ch.attempt, scene.target_object.mesh.convex_hull.vertices
        T_obj = att.T_place @ invert_transform(att.T_pick) @ scene.T_world_target0
        model = transform_points(ch.placement.T_world_O, ch.candidates.tsdf.inside_points())
        true = face_excess(scene.region, transform_points(T_obj, hull))
        print(f"  planned, true hull past each face (mm): {true}")
        print(f"  planned, model past each face (mm):     {face_excess(scene.region, model)}")
        with SimEnv.from_snapshot(scene.snapshot) as env2:
            ex = execute(env2, scene.gripper.in_env(env2), scene.target, att,
                         scene.config.attempt, scene.workspace)
        if ex.T_release is None:
            print(f"  executed: {ex.failure} ({ex.detail})")
            continue
        moved = 1000 * np.linalg.norm(ex.T_release[:3, 3] - T_obj[:3, 3])
        print(f"  executed: released {moved:.1f} mm from the planned pose, stopped "
              f"{1000 * ex.stopped_early:.1f} mm short; true hull past each face (mm): "
              f"{face_excess(scene.region, transform_points(ex.T_release, hull))}", flush=True)


if __name__ == "__main__":
    main()
