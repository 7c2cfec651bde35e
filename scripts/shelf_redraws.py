"""How often shelf scene generation redraws, and why: ``python scripts/shelf_redraws.py
--split test --episodes 50``.

Builds each episode's scene from its seed (``p2p_data.tasks`` registry, nothing rendered)
and prints per episode the draws rejected (``resamples``), those of them in which the
ground-truth planner found no placement (``unsolvable_redraws``) and the build time, then
the totals: the redraw rate the dataset card quotes.
"""

from __future__ import annotations

import argparse
import time

from tqdm import tqdm

from p2p_data.seeding import episode_seed
from p2p_data.sim.world import SimConfig, SimEnv
from p2p_data.tasks import get_task


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--split", default="test", choices=("train", "test"))
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0, help="base seed")
    args = ap.parse_args()
    task = get_task("shelf")
    cfg = task.config("full", task.capture(), SimConfig())
    lib = task.library(cfg)
    draws = unsolvable = 0
    times = []
    for i in tqdm(range(args.episodes), desc=f"shelf {args.split}", unit="scene"):
        t = time.perf_counter()
        with SimEnv(cfg.sim) as env:
            scene = task.build_scene(env, cfg, episode_seed(args.seed, "shelf", args.split, i),
                                     lib)
        times.append(time.perf_counter() - t)
        draws += scene.resamples + 1
        unsolvable += scene.unsolvable
        tqdm.write(f"{i} {scene.target_object.key}: {scene.resamples} redrawn, "
                   f"{scene.unsolvable} of them without a placement, {times[-1]:.1f} s")
    n = args.episodes
    print(f"{args.split}: {n} scenes from {draws} draws; {draws - n} redrawn "
          f"({unsolvable} without a placement: {100 * unsolvable / draws:.1f}% of draws, "
          f"{unsolvable / n:.2f} per scene); build {sorted(times)[n // 2]:.1f} s median, "
          f"{max(times):.1f} s max")


if __name__ == "__main__":
    main()
