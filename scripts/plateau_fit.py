"""Train Pick2Place on trial-and-error stores until a held-out plateau, with the held-out
share and evaluation spacing as arguments (``p2p-bench train`` fixes them at 5 episodes and
50 steps): ``python scripts/plateau_fit.py --stores results/cpu/trials/shelf/round-*/store
--shell-checkpoint results/cpu/checkpoints/shell_unet-fill70.pt --holdout-max 16
--eval-every 100 --label-cache DIR --out model.pt``.

No refit: the checkpoint is the best held-out evaluation's weights, trained on the
episodes not held out (the last ``--holdout-max`` of the stores, taken in round order:
``round-N/store`` paths sorted by N, any other path before them). The
loss log is written beside it, as ``p2p-bench train`` does.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from p2p_bench.methods.pick2place import TrainRunConfig, train_pick2place
from p2p_models.pick2place.training import AffordanceTrainConfig
from p2p_models.plateau import PlateauConfig


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--stores", nargs="+", required=True, help="round-N/store paths")
    ap.add_argument("--task", default="shelf")
    ap.add_argument("--shell-checkpoint", default="")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--lr", type=float, default=AffordanceTrainConfig().lr)
    ap.add_argument("--batch", type=int, default=AffordanceTrainConfig().batch)
    ap.add_argument("--steps", type=int, default=4000, help="at most")
    ap.add_argument("--holdout-max", type=int, default=16)
    ap.add_argument("--eval-every", type=int, default=100)
    ap.add_argument("--patience", type=int, default=PlateauConfig().patience)
    ap.add_argument("--label-cache", default="")
    ap.add_argument("--attempt-map", type=float, default=AffordanceTrainConfig().attempt_map,
                    help="weight of each attempt's untried pixels as negatives")
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args()
    stores = sorted(a.stores, key=lambda p: int(Path(p).parent.name.rsplit("-", 1)[-1])
                    if Path(p).parent.name.startswith("round-") else 0)
    run = TrainRunConfig(task=a.task, data=tuple(stores), seed=a.seed,
                         optim=AffordanceTrainConfig(lr=a.lr, batch=a.batch,
                                                     attempt_map=a.attempt_map), refit=False,
                         holdout_max=a.holdout_max,
                         plateau=PlateauConfig(max_steps=a.steps, eval_every=a.eval_every,
                                               patience=a.patience),
                         shell_checkpoint=a.shell_checkpoint, label_cache=a.label_cache)
    print(json.dumps(train_pick2place(run, a.out, True)["stop"], indent=1))


if __name__ == "__main__":
    main()
