"""How deep a block slides along its insertion direction on the scene representation, over
lateral offsets from the demonstration's goal pose (block insertion).

No simulation: for stored episodes, the candidates are built as ``p2p-bench evaluate``
builds them (the checkpoint's training settings); a narrow patch is rendered along the
demonstration's ``a_insert`` through the goal pose's volume centre (``--size`` m across,
``--pixels`` px, so ``size / pixels`` m a pixel there), and the object's inside points,
moved across the direction by each offset of a (2k+1)^2 grid (1 mm apart), slide along it
to their first contact (:func:`p2p_models.object.conversion.contact_depth`). Printed per
episode: each offset's stop, in mm past the true seat (negative: short of it). A
reconstruction that resolves the slot stops the goal pose near 0 and offsets more than
the clearance (3 mm) well short; a flat grid says a search over offsets cannot find the
slot::

    p2p-gen --task block-insertion --n 10 --setting id --split test --out /tmp/block-id-test
    python scripts/slide_depth.py results/cpu/checkpoints/block-insertion/pick2place-n10-s0.pt \\
        /tmp/block-id-test --episodes 0:2
"""

from __future__ import annotations

import argparse

import numpy as np

from p2p_bench.methods.pick2place import trained_candidates
from p2p_bench.methods.trainer import open_training_data
from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.camera import Intrinsics
from p2p_data.geometry import invert_transform
from p2p_data.store.episodes import read_arrays
from p2p_data.tasks.agent_input import from_store
from p2p_models.checkpoints import load_placer
from p2p_models.object.conversion import contact_depth
from p2p_models.pick2place.candidates import PATCH_DISTANCE, Candidates, make_candidates
from p2p_models.scene.views import view_pose

TASK = "block-insertion"


def slide_grid(c: Candidates, T_goal_O: np.ndarray, d: np.ndarray, size: float, pixels: int,
               half: int) -> np.ndarray:
    """(2 half + 1, 2 half + 1) stops (m past the goal; rows: offset along the patch's y,
    columns: x, 1 mm apart) of the object's inside points slid along ``d``."""
    T = view_pose(T_goal_O[:3, 3], d, PATCH_DISTANCE)
    fov = float(np.degrees(2 * np.arctan(size / 2 / PATCH_DISTANCE)))
    intr = Intrinsics.from_fov(pixels, pixels, fov)
    patch = c.scene.render_depth(intr, T)
    q = c.tsdf.inside_points() @ (T[:3, :3].T @ T_goal_O[:3, :3]).T
    ray, offs = np.array([0.0, 0.0, 1.0]), np.arange(-half, half + 1) / 1000.0
    return np.array([[contact_depth(ray, q + np.array([dx, dy, 0.0]), patch, intr, 0.0)
                      for dx in offs] for dy in offs]) - PATCH_DISTANCE


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", help="a block-insertion Pick2Place checkpoint (its candidates)")
    ap.add_argument("store", help="a block-insertion store of demonstrations (p2p-gen)")
    ap.add_argument("--episodes", default="0:2", help="a:b, the store's episodes a to b-1")
    ap.add_argument("--size", type=float, default=0.12, help="patch width at the goal (m)")
    ap.add_argument("--pixels", type=int, default=240, help="patch pixels a side")
    ap.add_argument("--half", type=int, default=6, help="offsets -half..half mm")
    args = ap.parse_args()
    a, b = (int(x) for x in args.episodes.split(":"))
    _, meta = load_placer(args.checkpoint)
    store = open_training_data([args.store], TASK, -1).stores[0]
    cfg, lib = trained_candidates(TASK, meta["training"]), ObjectLibrary("hull")
    for i in range(a, b):
        inp = from_store(store, i, lib)
        c = make_candidates(inp, cfg, np.random.default_rng([inp.seed, 0]))
        att = read_arrays(store, i, ["attempts/T_pick", "attempts/T_place",
                                     "attempts/a_insert"])
        T0 = inp.truth.T_world_object0
        T_placed = att["attempts/T_place"][0] @ invert_transform(att["attempts/T_pick"][0]) @ T0
        T_goal_O = T_placed @ invert_transform(T0) @ c.T_world_C @ c.tsdf.T_cam_O
        g = 1000.0 * slide_grid(c, T_goal_O, att["attempts/a_insert"][0], args.size,
                                args.pixels, args.half)
        print(f"episode {i}: goal pose stops {g[args.half, args.half]:+.1f} mm; offsets "
              f"span {g.min():+.1f} to {g.max():+.1f} mm")
        print("\n".join("  " + " ".join(f"{v:+5.0f}" for v in row) for row in g), flush=True)


if __name__ == "__main__":
    main()
