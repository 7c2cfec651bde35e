"""How far the true object reaches past a shell's model of it, on the side the object view
sees and the side it does not, on shelf scenes:
``python scripts/shell_sides.py --split test --episodes 30 --shell CKPT [CKPT ...]``.

Builds each episode's scene from its seed, renders the object view as the task does, and
models the object as Pick2Place's candidates do (the shell cut at the support, its TSDF's
inside-voxel centres); for ``--directions`` random unit directions ``u`` it takes the true
mesh's support function less the model's plus half a voxel, ``max(x . u) - max(y . u) -
voxel / 2`` (mm; positive: the object reaches past the model), and splits the directions by
whether they face the view's camera (``u . (camera - centre) > 0``: seen) or not (unseen).
Prints the pooled median and percentiles per predictor (the oracle, then each checkpoint).
"""

from __future__ import annotations

import argparse

import numpy as np
from shelf_views import scene_arguments, seen_objects

from p2p_data.geometry import transform_points
from p2p_data.tasks import get_task
from p2p_models.object.predictors import shell_factory
from p2p_models.object.shell import clip_below, reconstruct
from p2p_models.object.tsdf import shell_tsdf
from p2p_models.pick2place.candidates import SUPPORT_CLIP, CandidateConfig


def model_points(make, seen, cfg: CandidateConfig) -> np.ndarray:
    """(N, 3) world inside-voxel centres of the object's model from ``make``'s shell."""
    view = seen.view
    cam = view.camera
    shell = reconstruct(make(seen.mesh_world, cam.T_world_cam), view.depth, view.mask,
                        cam.intrinsics, cam.T_world_cam)
    shell = clip_below(shell, get_task("shelf").support_z - SUPPORT_CLIP)
    tsdf = shell_tsdf(shell, cfg.tsdf)
    return transform_points(cam.T_world_cam @ tsdf.T_cam_O, tsdf.inside_points())


def side_gaps(seen, points: np.ndarray, dirs: np.ndarray, voxel: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """(seen, unseen) support-function gaps (mm) of the model ``points`` along ``dirs``."""
    true = (seen.mesh_world.vertices @ dirs.T).max(axis=0)
    gap = 1000 * (true - (points @ dirs.T).max(axis=0) - voxel / 2)
    faces = dirs @ (seen.view.camera.T_world_cam[:3, 3] - seen.centre) > 0
    return gap[faces], gap[~faces]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    scene_arguments(ap, 30)
    ap.add_argument("--shell", nargs="+", required=True, help="learned shell checkpoints")
    ap.add_argument("--directions", type=int, default=400)
    args = ap.parse_args()
    cfg = CandidateConfig.for_task("shelf")
    rng = np.random.default_rng(0)
    dirs = rng.normal(size=(args.directions, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    names = ["oracle", *args.shell]
    makers = [shell_factory("oracle"), *(shell_factory("learned", c) for c in args.shell)]
    pooled = {n: ([], []) for n in names}
    for seen in seen_objects(args):
        for name, make in zip(names, makers, strict=True):
            s, u = side_gaps(seen, model_points(make, seen, cfg), dirs, cfg.tsdf.voxel_size)
            pooled[name][0].append(s)
            pooled[name][1].append(u)
        print(f"{args.split} {seen.episode} {seen.key}: unseen median " + ", ".join(
            f"{n} {np.median(pooled[n][1][-1]):.1f}" for n in names) + " mm", flush=True)
    for name in names:
        s, u = (np.concatenate(x) for x in pooled[name])
        print(f"{name}: seen median / p90 / p99 " + " / ".join(
            f"{v:.1f}" for v in np.percentile(s, [50, 90, 99])) + " mm; unseen median / "
            "p75 / p90 / p99 " + " / ".join(f"{v:.1f}" for v in
                                          np.percentile(u, [50, 75, 90, 99])) + " mm")


if __name__ == "__main__":
    main()
