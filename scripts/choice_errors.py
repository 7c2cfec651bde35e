"""How far a Pick2Place checkpoint's choice lands from each stored demonstration's goal.

No simulation: for stored block-insertion episodes, the checkpoint decides as in
``p2p-bench evaluate`` (the same candidates, refinement and ranking; every placement
admissible), and the chosen placement's object pose is compared with where the
demonstration put the object: the insertion direction's angle to the demonstration's, the
orientation error and the position error across the insertion direction. This is the
"on its own training scenes" rung of the ladder seen as geometry, seconds per episode::

    p2p-gen --task block-insertion --n 100 --split train --out /tmp/block-train
    python scripts/choice_errors.py CHECKPOINT /tmp/block-train --episodes 0:10

``ok`` marks a choice within 4 degrees and 3 mm (the slot's clearance is 3 mm).
"""

from __future__ import annotations

import argparse

import numpy as np

from p2p_bench.methods.pick2place import trained_candidates
from p2p_bench.methods.rollout import check_model_fits, decide
from p2p_bench.methods.trainer import open_training_data
from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.geometry import invert_transform, rotation_angle_deg
from p2p_data.store.episodes import read_arrays
from p2p_data.tasks.agent_input import from_store
from p2p_models.checkpoints import load_placer
from p2p_models.pick2place.candidates import make_candidates
from p2p_models.pick2place.policy import Placement

TASK = "block-insertion"


class _Anywhere:
    """A workspace that admits every placement."""

    def contains(self, pts: np.ndarray) -> np.ndarray:
        return np.ones(len(pts), bool)


def errors(p: Placement, T_goal_O: np.ndarray, d_demo: np.ndarray) -> dict[str, float]:
    """Direction (degrees off the demonstration's), orientation (degrees) and lateral (mm)
    errors of placement ``p`` against the goal pose of the object's volume frame."""
    off = p.T_world_O[:3, 3] - T_goal_O[:3, 3]
    d = p.a_insert
    return {"dir": float(np.degrees(np.arccos(np.clip(d @ d_demo, -1.0, 1.0)))),
            "rot": float(rotation_angle_deg(p.T_world_O[:3, :3], T_goal_O[:3, :3])),
            "lat": 1000.0 * float(np.linalg.norm(off - (off @ d) * d))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint")
    ap.add_argument("store", help="a block-insertion store of demonstrations (p2p-gen)")
    ap.add_argument("--episodes", default="0:10", help="a:b, the store's episodes a to b-1")
    ap.add_argument("--no-refine-peak", action="store_true",
                    help="place at the map's argmax pixel, not refined within its grid cell")
    args = ap.parse_args()
    a, b = (int(x) for x in args.episodes.split(":"))
    model, meta = load_placer(args.checkpoint)
    store = open_training_data([args.store], TASK, -1).stores[0]
    cfg, lib, oks = trained_candidates(TASK, meta["training"]), ObjectLibrary("hull"), []
    for i in range(a, b):
        inp = from_store(store, i, lib)
        c = make_candidates(inp, cfg, np.random.default_rng([inp.seed, 0]))
        check_model_fits(model, c)
        att = read_arrays(store, i, ["attempts/T_pick", "attempts/T_place", "attempts/a_insert"])
        T0 = inp.truth.T_world_object0
        T_placed = att["attempts/T_place"][0] @ invert_transform(att["attempts/T_pick"][0]) @ T0
        T_goal_O = T_placed @ invert_transform(T0) @ c.T_world_C @ c.tsdf.T_cam_O
        p, _, _ = decide(model, c, _Anywhere(), np.random.default_rng(0), refine_cfg=cfg.refine,
                         refine_peak=not args.no_refine_peak)
        if p is None:
            print(f"episode {i}: no placement")
            oks.append(False)
            continue
        e = errors(p, T_goal_O, att["attempts/a_insert"][0])
        oks.append(e["rot"] <= 4 and e["lat"] <= 3)
        print(f"episode {i}: direction {e['dir']:.1f} deg, orientation {e['rot']:.1f} deg, "
              f"lateral {e['lat']:.1f} mm{'  ok' if oks[-1] else ''}", flush=True)
    print(f"{sum(oks)}/{len(oks)} within 4 degrees and 3 mm")


if __name__ == "__main__":
    main()
