"""How far under (or over) the true object's lowest point a shell's lowest point lies, on
shelf scenes: ``python scripts/shell_bottom.py --split test --episodes 30 --shell CKPT``.

Builds each episode's scene from its seed, renders the object view as the task does, and
reconstructs the object's shell from it with the oracle and with the learned UNet of
``--shell``; prints per scene the lowest shell point (entry or exit, world z) less the true
mesh's lowest vertex (mm: negative, the shell reaches under the object, into the support it
lies on), then the median and the 10th / 90th percentiles. ``--cut`` first cuts each shell
as Pick2Place's candidates do (:attr:`p2p_models.pick2place.candidates.CandidateConfig.
shell_on_support`).
"""

from __future__ import annotations

import argparse

import numpy as np
from shelf_views import scene_arguments, seen_objects

from p2p_data.tasks import get_task
from p2p_models.object.predictors import shell_factory
from p2p_models.object.shell import clip_below, reconstruct
from p2p_models.pick2place.candidates import SUPPORT_CLIP


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    scene_arguments(ap, 30)
    ap.add_argument("--shell", required=True, help="a learned shell checkpoint (train-shell)")
    ap.add_argument("--cut", action="store_true", help="cut the shells at the support")
    args = ap.parse_args()
    support_z = get_task("shelf").support_z
    learned = shell_factory("learned", args.shell)
    gaps = []
    for seen in seen_objects(args):
        view, mesh = seen.view, seen.mesh_world
        row = []
        for make in (shell_factory("oracle"), learned):
            shell = reconstruct(make(mesh, view.camera.T_world_cam), view.depth, view.mask,
                                view.camera.intrinsics, view.camera.T_world_cam)
            if args.cut:
                shell = clip_below(shell, support_z - SUPPORT_CLIP)
            lowest = min(p[:, 2].min() for p in shell.points("world"))
            row.append(1000 * (lowest - mesh.vertices[:, 2].min()))
        gaps.append(row)
        print(f"{args.split} {seen.episode} {seen.key}: lowest shell point less the "
              f"true lowest, oracle {row[0]:.1f} mm, learned {row[1]:.1f} mm", flush=True)
    g = np.array(gaps)
    for col, name in enumerate(("oracle", "learned")):
        lo, mid, hi = np.percentile(g[:, col], [10, 50, 90])
        print(f"{name}: median {mid:.1f} mm (10th {lo:.1f}, 90th {hi:.1f}); under the true "
              f"lowest by over 1 mm in {int((g[:, col] < -1).sum())} of {len(g)}")


if __name__ == "__main__":
    main()
