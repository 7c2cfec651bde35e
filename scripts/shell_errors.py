"""How far the learned shell's exit depth is from the true shell's on stored episodes' objects.

No simulation: for each stored episode, the object view's depth and mask go to the learned
UNet (a ``p2p-bench train-shell`` checkpoint) and to the oracle (the true mesh ray-cast
through the mask); printed per episode: the mean and 90th percentile of the exit-depth error
over the mask (mm) and the object's true mean thickness along the view (mm). What the
learned-shell row of Table I decides on, against its oracle-shell ablation::

    python scripts/shell_errors.py results/cpu/checkpoints/shell_unet.pt /tmp/block-id-test \\
        --task block-insertion --episodes 0:10
"""

from __future__ import annotations

import argparse

import numpy as np

from p2p_bench.methods.trainer import open_training_data
from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.tasks.agent_input import from_store
from p2p_models.object.shell import OracleShell, reconstruct
from p2p_models.object.shell_net import LearnedShell


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("shell_checkpoint")
    ap.add_argument("store", help="an episode store (p2p-gen)")
    ap.add_argument("--task", default="block-insertion")
    ap.add_argument("--episodes", default="0:10", help="a:b, the store's episodes a to b-1")
    args = ap.parse_args()
    a, b = (int(x) for x in args.episodes.split(":"))
    store = open_training_data([args.store], args.task, -1).stores[0]
    learned, lib, means = LearnedShell.from_checkpoint(args.shell_checkpoint), \
        ObjectLibrary("hull"), []
    for i in range(a, b):
        inp = from_store(store, i, lib)
        cam = inp.object_camera
        shells = [reconstruct(p, inp.object_depth, inp.object_mask, cam.intrinsics,
                              cam.T_world_cam)
                  for p in (learned, OracleShell(inp.truth.mesh_world, cam.T_world_cam))]
        m = shells[1].mask
        err = 1000 * np.abs(shells[0].exit[m] - shells[1].exit[m])
        thick = 1000 * float(np.mean(shells[1].exit[m] - shells[1].entry[m]))
        means.append(float(err.mean()))
        print(f"episode {i}: exit error {err.mean():.1f} mm mean, {np.percentile(err, 90):.1f} "
              f"mm 90th percentile; true thickness {thick:.1f} mm mean over "
              f"{int(m.sum())} pixels", flush=True)
    print(f"median of the episodes' mean exit error: {np.median(means):.1f} mm")


if __name__ == "__main__":
    main()
