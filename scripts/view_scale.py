"""How far each stored block-insertion slot lies from the camera of a view along its normal.

The object kernel matches the scene's scale at one distance (a pixel spans one voxel at
the views' ``view_distance``, :mod:`p2p_models.pick2place.candidates`); this prints where
the demonstrated slot (the goal's position) sits along the demonstrated insertion direction,
measured from that direction's view camera, for views looking at the task's fixed target
and for views looking at the captured content (``view_on_content``), and how far the slot
lies off the content view's axis::

    p2p-gen --task block-insertion --n 100 --split train --out /tmp/block-train
    python scripts/view_scale.py /tmp/block-train --episodes 0:20
"""

from __future__ import annotations

import argparse

import numpy as np

from p2p_bench.methods.trainer import open_training_data
from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.store.episodes import read_arrays
from p2p_data.tasks.agent_input import from_store
from p2p_models.object.shell import reconstruct
from p2p_models.pick2place.candidates import CandidateConfig, _predictor, view_target

TASK = "block-insertion"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("store")
    ap.add_argument("--episodes", default="0:20", help="a:b")
    args = ap.parse_args()
    store = open_training_data([args.store], TASK, -1).stores[0]
    cfg = CandidateConfig.for_task(TASK, view_on_content=True)
    a, b = (int(x) for x in args.episodes.split(":"))
    lib, rows = ObjectLibrary("hull"), []
    for i in range(a, b):
        inp = from_store(store, i, lib)
        cam = inp.object_camera
        shell = reconstruct(_predictor(inp, cfg), inp.object_depth, inp.object_mask,
                            cam.intrinsics, cam.T_world_cam)
        arr = read_arrays(store, i, ["target/T_world_goal", "attempts/a_insert"])
        goal, d = arr["target/T_world_goal"][:3, 3], arr["attempts/a_insert"][0]
        distance = cfg.distance(inp.captures.intrinsics)
        fixed, content = np.asarray(inp.view_target, float), view_target(inp, shell, cfg)
        off = goal - content
        rows.append((distance + (goal - fixed) @ d, distance + off @ d,
                     np.linalg.norm(off - (off @ d) * d)))
    r = np.array(rows)
    q = [0, 10, 50, 90, 100]
    print(f"{args.store} episodes {a}:{b}, views {distance:.3f} m behind their target; "
          f"percentiles {q}")
    for col, what in enumerate(("slot distance from the camera, fixed target (m)",
                                "slot distance from the camera, content target (m)",
                                "slot off the content view's axis (m)")):
        print(f"  {what:52s}{np.round(np.percentile(r[:, col], q), 3)}")

if __name__ == "__main__":
    main()
