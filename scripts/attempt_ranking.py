"""How Pick2Place checkpoints rank the attempts tried in stored scenes (no simulator):
``python scripts/attempt_ranking.py --checkpoint A.pt [B.pt ...] --last 16
--label-cache DIR``.

The stores and labelling are the first checkpoint's training record's (its ``data``, shell
and settings); the scenes ranked are the last ``--last`` labelled episodes of those stores,
which a training with ``holdout_max`` >= that many held out
(:func:`p2p_bench.methods.pick2place.split_heldout`). Prints, per checkpoint, the scenes
with both a success and a failure, how many of them its highest-scored attempt succeeded
in, what a random attempt would give, and the mean per-scene AUC
(:mod:`p2p_models.pick2place.attempt_ranking`).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from p2p_bench.methods.pick2place import TrainRunConfig, labelled_episodes
from p2p_data.config import from_dict
from p2p_models.checkpoints import load_affordance
from p2p_models.pick2place.attempt_ranking import rank_attempts


def run_config(checkpoint: Path, label_cache: str) -> TrainRunConfig:
    """The labelling settings ``checkpoint`` was trained with, with this ``label_cache``."""
    _, ckpt = load_affordance(checkpoint)
    names = {f.name for f in dataclasses.fields(TrainRunConfig)}
    tr = {k: v for k, v in ckpt["training"].items() if k in names}
    return from_dict(TrainRunConfig, {**tr, "label_cache": label_cache})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", nargs="+", type=Path, required=True)
    ap.add_argument("--last", type=int, default=16, help="episodes ranked, the last ones")
    ap.add_argument("--label-cache", default="", help="folder of cached labels (empty: none)")
    args = ap.parse_args()
    episodes = labelled_episodes(run_config(args.checkpoint[0], args.label_cache))
    ranked = episodes[-args.last:]
    print(f"{len(ranked)} episodes (the last of {len(episodes)} labelled)")
    for path in args.checkpoint:
        got = rank_attempts(load_affordance(path)[0], ranked)
        print(f"{path}: {got.scenes} scenes with a success and a failure; top-1 success "
              f"{got.top1}/{got.scenes}, random attempt {got.chance:.1f}/{got.scenes}, "
              f"mean AUC {got.auc:.3f}")


if __name__ == "__main__":
    main()
