"""Can TransporterNet-SE(3)'s action space hold the shelf's successful attempts?

TransporterNet-SE(3) picks top-down only: a stored pick is projected to the top-down pick
of the same yaw at the same TCP, and its place recomputed so that the object makes the same
motion (:func:`p2p_models.baselines.transporter_labels.project_pick`); its ``a_insert`` is
the place pose's palm normal. This replays, from each scene's snapshot, every successful
attempt of a trials round's store twice: as stored (a control: it should succeed again) and
as the baseline's labels turn it (what the baseline learns to do), and counts the outcomes.

    python scripts/transporter_action_space.py --trials results/cpu/trials/shelf --round 0
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

import numpy as np

from p2p_bench.methods.trials import round_dir, round_seed
from p2p_data.generation.config import GenConfig
from p2p_data.generation.episode import record_episode
from p2p_data.sim.attempt import Attempt
from p2p_data.store.episodes import committed_episodes, open_store, read_arrays
from p2p_data.tasks import run_attempt
from p2p_models.baselines.transporter_labels import project_pick


def _successes(store, i: int) -> list[Attempt]:
    a = read_arrays(store, i, ["attempts/T_pick", "attempts/a_insert", "attempts/T_place",
                               "attempts/reward"])
    return [Attempt(P, d, Q) for P, d, Q, r in zip(a["attempts/T_pick"], a["attempts/a_insert"],
                                                    a["attempts/T_place"], a["attempts/reward"],
                                                    strict=True) if float(r) == 1]


class Replay:
    """An attempt source replaying given attempts as stored and as projected."""

    def __init__(self, wins: list[Attempt], tally: dict[str, Counter]) -> None:
        self.wins, self.tally = wins, tally

    def __call__(self, scene, n, rng):
        for w in self.wins:
            self.tally["stored"][run_attempt(scene, w).reason] += 1
            P, Q = project_pick(w.T_pick, w.T_place)
            self.tally["top-down"][run_attempt(scene, Attempt(P, Q[:3, 2].copy(), Q)).reason] += 1
        return []


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=Path, required=True, help="a p2p-bench trials folder")
    ap.add_argument("--round", type=int, default=0)
    ap.add_argument("--seed", type=int, default=0, help="the trials run's seed")
    args = ap.parse_args()
    store = open_store(round_dir(args.trials, args.round) / "store", mode="r")
    cfg = GenConfig(task="shelf", n=len(committed_episodes(store)), split="train",
                    seed=round_seed(args.seed, args.round), attempts=1)
    tally: dict[str, Counter] = {"stored": Counter(), "top-down": Counter()}
    tilt = []
    for i in sorted(committed_episodes(store)):
        wins = _successes(store, i)
        if wins:
            tilt += [float(np.degrees(np.arccos(np.clip(-w.T_pick[2, 2], -1, 1))))
                     for w in wins]
            record_episode(cfg, i, source=Replay(wins, tally))
            print(f"episode {i}: {dict(tally['stored'])} | {dict(tally['top-down'])}",
                  flush=True)
    print(f"successful attempts: {len(tilt)}; pick approach from straight down: median "
          f"{np.median(tilt):.1f} deg, {sum(t <= 10 for t in tilt)} within 10 deg")
    for k, c in tally.items():
        print(f"{k}: {c.get('success', 0)}/{sum(c.values())} succeed; {dict(c)}")


if __name__ == "__main__":
    main()
