"""How much of the shelf's object view the object fills, and whether its shell fits the TSDF:
``python scripts/object_view_share.py --split test --episodes 40``.

Builds each episode's scene from its seed (``p2p_data.tasks`` registry), renders the object
view as the task does (:mod:`p2p_data.sim.object_view`, framed when the task's ``fill`` is
set) and as a fixed view from ``distance`` (the task's view without framing), and prints per
episode the mask's share of the image's pixels for both, the framed camera's distance, and
the oracle shell's largest extent (the span :func:`p2p_models.object.tsdf.shell_tsdf`
checks against its volume); then the medians and the episodes whose shell does not fit the
task's object volume. With ``--shell CKPT`` it also reports the learned shell's extent.
"""

from __future__ import annotations

import argparse

import numpy as np
from shelf_views import scene_arguments, seen_objects
from tqdm import tqdm

from p2p_data.tasks import get_task
from p2p_models.object.predictors import shell_factory
from p2p_models.object.shell import reconstruct
from p2p_models.object.tsdf import TSDFConfig


def _extent(predictor, view) -> float:
    shell = reconstruct(predictor, view.depth, view.mask, view.camera.intrinsics,
                        view.camera.T_world_cam)
    pts = np.concatenate(shell.points())
    return float((pts.max(axis=0) - pts.min(axis=0)).max())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    scene_arguments(ap, 40)
    ap.add_argument("--shell", default=None, help="a learned shell checkpoint (train-shell)")
    args = ap.parse_args()
    res, voxel = get_task("shelf").object_volume
    tsdf = TSDFConfig(resolution=res, voxel_size=voxel)
    span = tsdf.resolution * tsdf.voxel_size - 2 * tsdf.truncation
    learned = shell_factory("learned", args.shell) if args.shell else None
    rows = []
    for seen in tqdm(seen_objects(args, unframed=True), total=args.episodes,
                     desc=f"shelf {args.split}", unit="scene"):
        framed, fixed, mesh = seen.view, seen.unframed, seen.mesh_world
        d = float(np.linalg.norm(framed.camera.T_world_cam[:3, 3] - seen.centre))
        oracle = _extent(shell_factory("oracle")(mesh, framed.camera.T_world_cam), framed)
        ext = _extent(learned(mesh, framed.camera.T_world_cam), framed) if learned else np.nan
        rows.append((fixed.mask.mean(), framed.mask.mean(), d, oracle, ext))
        tqdm.write(f"{seen.episode} {seen.key}: share {100 * rows[-1][0]:.1f}% fixed, "
                   f"{100 * rows[-1][1]:.1f}% framed at {d:.3f} m; shell extent oracle "
                   f"{oracle:.3f} m, learned {ext:.3f} m")
    r = np.array(rows)
    q = [0, 10, 50, 90, 100]
    print(f"shelf {args.split}, {len(r)} scenes, percentiles {q}; object volume "
          f"{res} x {1000 * voxel:g} mm holds {span:.3f} m")
    for col, what in enumerate(("mask share, fixed view (%)", "mask share, framed view (%)",
                                "framed distance (m)", "oracle shell extent (m)",
                                "learned shell extent (m)")):
        scale = 100 if col < 2 else 1
        print(f"  {what:32s}{np.round(np.percentile(scale * r[:, col], q), 3)}")
    for col, what in ((3, "oracle"), (4, "learned")):
        if np.isfinite(r[:, col]).all():
            print(f"  {what} shells over the volume: {int((r[:, col] > span).sum())} of {len(r)}")


if __name__ == "__main__":
    main()
