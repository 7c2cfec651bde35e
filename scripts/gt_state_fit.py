"""How far a GT-State MLP checkpoint's action lands from each stored demonstration's.

No simulation: for stored episodes, the net's action from the episode's ground-truth poses
(as ``p2p-bench evaluate`` acts) against the demonstration's: the pick position's error per
world axis (mm, the median over episodes of its absolute value; a suction cup seals only on
the block's top face, so a pick more than about a centimetre off fails as
``grasp_failed``), and the place's position error (mm) and rotation error (degrees)::

    python scripts/gt_state_fit.py results/cpu/checkpoints/block-insertion/gt-state-n100-s0.pt \
        results/cpu/data/block-insertion-id-train --episodes 0:20
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from p2p_bench.methods.gt_state import collect_pairs
from p2p_data.geometry import rotation_angle_deg
from p2p_data.store.episodes import open_store
from p2p_models.baselines.gt_state import poses_of
from p2p_models.checkpoints import load_gt_state


def action_errors(checkpoint: Path, store: str, episodes: range
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pick position errors (N, 3) (mm, world axes), place position errors (N,) (mm) and
    place rotation errors (N,) (degrees) of the net against the successful attempts of
    ``episodes``."""
    net, _ = load_gt_state(checkpoint)
    x, y, _ = collect_pairs(open_store(store, mode="r"), list(episodes), net.cfg, False)
    with torch.no_grad():
        action = net.act(torch.from_numpy(x)).numpy()
    place = np.linalg.norm(action[:, 4:7] - y[:, 4:7], axis=1) * 1000.0
    turn = [rotation_angle_deg(poses_of(a)[2][:3, :3], poses_of(b)[2][:3, :3])
            for a, b in zip(action, y, strict=True)]
    return (action[:, :3] - y[:, :3]) * 1000.0, place, np.asarray(turn)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("store")
    ap.add_argument("--episodes", default="0:20", help="START:STOP of the stored episodes")
    args = ap.parse_args()
    a, b = (int(v) for v in args.episodes.split(":"))
    err, place, turn = action_errors(args.checkpoint, args.store, range(a, b))
    med = np.median(np.abs(err), axis=0)
    print(f"{len(err)} picks; median |error| x {med[0]:.1f} mm, y {med[1]:.1f} mm, "
          f"z {med[2]:.1f} mm; within 10 mm in xy: "
          f"{int((np.linalg.norm(err[:, :2], axis=1) <= 10).sum())}/{len(err)}")
    print(f"places; median error {np.median(place):.1f} mm, {np.median(turn):.1f} degrees; "
          f"within 3 mm and 4 degrees: {int(((place <= 3) & (turn <= 4)).sum())}/{len(err)}")


if __name__ == "__main__":
    main()
