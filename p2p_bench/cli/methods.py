"""``p2p-bench train`` and ``evaluate``: any registered method (:mod:`p2p_bench.methods`);
``ensemble``: Pick2Place checkpoints of one cell as one."""

from __future__ import annotations

import argparse
from pathlib import Path

from p2p_bench.methods import METHODS, TRAIN_METHODS, TrainRequest, get_method
from p2p_bench.methods.evaluation import EvalConfig, evaluate, summarise
from p2p_bench.methods.trials import TrialsConfig, run_trials
from p2p_data.cli.common import add_test_objects, ycb_root
from p2p_data.generation.config import TASK_NAMES
from p2p_models.checkpoints import save_ensemble
from p2p_models.pick2place.training import AffordanceTrainConfig
from p2p_models.plateau import PlateauConfig


def _defaults(key: str) -> str:
    """Each trainable method's default for ``key``, for a help text."""
    return ", ".join(f"{name} {get_method(name).defaults()[key]}" for name in TRAIN_METHODS
                     if key in get_method(name).defaults())


def _add_online(tr: argparse.ArgumentParser, d: TrainRequest) -> None:
    """``train``'s online trial-and-error options (Pick2Place)."""
    tr.add_argument("--online", type=int, default=0, metavar="N",
                    help="episodes of online trial and error after the stored data")
    tr.add_argument("--setting", default=d.online_setting,
                    help="task setting of the online episodes (shelf: full|limited)")
    tr.add_argument("--epsilon", type=float, default=d.epsilon, help="exploration rate online")
    tr.add_argument("--updates", type=int, default=d.updates_per_episode,
                    help="optimiser steps after each online episode")


def _add_train(sub: argparse._SubParsersAction) -> None:
    d, o = TrainRequest(task=TASK_NAMES[0], data=()), AffordanceTrainConfig()
    tr = sub.add_parser("train", help="train a method (Pick2Place, GT-State MLP, "
                                      "TransporterNet-SE(3)) from stored demos or attempts; "
                                      "writes a checkpoint",
                        description="Train --method from stored episodes (block insertion: "
                                    "behaviour cloning from the demonstrations; shelf: the "
                                    "stored attempts and their sparse reward); Pick2Place can "
                                    "continue with epsilon-greedy trial and error in the "
                                    "simulator (--online). Writes the checkpoint.",
                        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    tr.add_argument("--method", choices=TRAIN_METHODS, default="pick2place")
    tr.add_argument("--task", choices=TASK_NAMES, default="block-insertion")
    tr.add_argument("--data", nargs="*", default=[], metavar="STORE",
                    help="episode stores made by p2p-gen")
    tr.add_argument("--episodes", type=int, default=d.episodes,
                    help="first N committed episodes per store (the number of demos); -1 all")
    tr.add_argument("--steps", type=int, help="optimiser steps on stored data (default: "
                    f"{_defaults('steps')})")
    tr.add_argument("--batch", type=int, default=o.batch, help="labelled maps per step")
    tr.add_argument("--lr", type=float, help=f"Adam learning rate (default: {_defaults('lr')})")
    tr.add_argument("--seed", type=int, default=d.seed, help="training seed")
    tr.add_argument("--attempt-map", type=float, default=o.attempt_map, metavar="W",
                    help="pick2place, shelf: weight of each attempt's untried pixels as "
                         "negatives (0: the chosen pixel alone)")
    tr.add_argument("--no-augment", action="store_true",
                    help="transporter: no SE(2) augmentation (to check that it overfits)")
    tr.add_argument("--no-refit", action="store_true",
                    help="pick2place: keep the weights of the best held-out evaluation (trained "
                         "on the episodes not held out) instead of refitting on every episode")
    tr.add_argument("--init", default="", metavar="CKPT",
                    help="pick2place: continue from this checkpoint's weights (same task, "
                         "model and candidates; with --no-refit), the held-out plateau "
                         "searched afresh and the loss log continued from CKPT's")
    tr.add_argument("--refit-of", default="", metavar="CKPT",
                    help="pick2place: skip the held-out search and refit a fresh model on "
                         "every episode for the best step count that CKPT's search found "
                         "(CKPT: this run's data and settings, trained with --no-refit; its "
                         "search may be on the true shell)")
    tr.add_argument("--shell-checkpoint", default="", metavar="PT",
                    help="pick2place: build the training candidates on this UNet's learned "
                         "shell (p2p-bench train-shell makes one), the one it will decide on; "
                         "default: the true shell")
    tr.add_argument("--label-cache", default="", metavar="DIR",
                    help="pick2place: keep each store's labelled samples in DIR and read them "
                         "from there when made with the same settings (a trials run's "
                         "OUT/labels serves); default: label afresh")
    _add_online(tr, d)
    tr.add_argument("--out", type=Path, required=True, help="checkpoint file to write")
    tr.add_argument("--tensorboard", default="", metavar="DIR",
                    help="also write the loss curve as TensorBoard scalars under DIR/<checkpoint "
                         "name> (pip install 'pick2place[tensorboard]'); the CSV beside the "
                         "checkpoint is always written")
    tr.add_argument("--no-progress", action="store_true", help="no progress bars")
    tr.set_defaults(func=_train)


def _add_evaluate(sub: argparse._SubParsersAction) -> None:
    d = EvalConfig()
    ev = sub.add_parser("evaluate", help="run a checkpoint on fixed test seeds; one CSV row "
                                         "per episode",
                        description="Build each test episode from its seed, let the policy "
                                    "choose a placement, execute it in the simulator; write "
                                    "one row per episode and print the success rate.",
                        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ev.add_argument("--method", choices=METHODS, default=d.method,
                    help="pick2place: on the learned shell (--shell-checkpoint); "
                         "pick2place-oracle-shell: the same checkpoint on the true shell; "
                         "pick2place-other-shell: on the learned shell of a UNet it was not "
                         "trained on (an ablation); oracle: the task's demonstrator; "
                         "oracle-choice: ground truth picks among Pick2Place's own "
                         "candidates (neither takes a checkpoint)")
    ev.add_argument("--task", choices=TASK_NAMES, default=d.task)
    ev.add_argument("--setting", default=d.setting,
                    help="block: id|ood (suction), id-parallel-jaw|ood-parallel-jaw; shelf: "
                         "full|limited (default: the task's first)")
    ev.add_argument("--episodes", type=int, default=d.episodes, help="test episodes")
    ev.add_argument("--seed", type=int, default=d.seed, help="base seed of the test split")
    ev.add_argument("--split", choices=("test", "train"), default=d.split,
                    help="train: the training split's first episodes (the scenes a "
                         "checkpoint learnt from; the ladder's rung below oracle-choice)")
    ev.add_argument("--checkpoint", type=Path, help="made by p2p-bench train")
    ev.add_argument("--shell-checkpoint", default="", metavar="PT",
                    help="pick2place: the learned shell predictor's UNet that its candidates "
                         "are built on (p2p-bench train-shell makes one); "
                         "pick2place-oracle-shell decides the same checkpoint on the true "
                         "shell instead")
    ev.add_argument("--out", type=Path, required=True, help="CSV of per-episode results")
    add_test_objects(ev)
    ev.add_argument("--no-progress", action="store_true", help="no progress bars")
    ev.set_defaults(func=_evaluate)


def _train(args: argparse.Namespace) -> None:
    method = get_method(args.method)
    req = TrainRequest(task=args.task, data=tuple(str(p) for p in args.data),
                       episodes=args.episodes, seed=args.seed, steps=args.steps, lr=args.lr,
                       batch=args.batch, augment=not args.no_augment,
                       online_episodes=args.online, online_setting=args.setting,
                       epsilon=args.epsilon, updates_per_episode=args.updates,
                       tensorboard=args.tensorboard, refit=not args.no_refit,
                       init=args.init, refit_of=args.refit_of,
                       shell_checkpoint=args.shell_checkpoint,
                       attempt_map=args.attempt_map, label_cache=args.label_cache)
    metrics = method.train(req, args.out, progress=not args.no_progress)
    if metrics.get("is_main", True):
        print(method.describe(metrics, args.out))


def _evaluate(args: argparse.Namespace) -> None:
    cfg = EvalConfig(task=args.task, setting=args.setting, episodes=args.episodes,
                     seed=args.seed, method=args.method, test_set=args.test_set,
                     ycb_root=ycb_root(args), split=args.split,
                     shell_checkpoint=args.shell_checkpoint)
    rows = evaluate(cfg, args.checkpoint, args.out, progress=not args.no_progress)
    where = "" if cfg.split == "test" else f" ({cfg.split} scenes)"
    print(f"{args.method} on {cfg.task} {cfg.gen_config().setting}{where}: "
          f"{summarise(rows)}; rows {args.out}")


def _add_ensemble(sub: argparse._SubParsersAction) -> None:
    en = sub.add_parser("ensemble", help="make one Pick2Place checkpoint of several: the "
                                         "mean of their logits",
                        description="Write an ensemble checkpoint of two or more Pick2Place "
                                    "checkpoints of one cell (same demonstrations, "
                                    "candidates, model config and shell); evaluate takes it "
                                    "as --checkpoint, and scores with every member.")
    en.add_argument("--members", type=Path, nargs="+", required=True, metavar="PT",
                    help="checkpoints made by p2p-bench train --method pick2place")
    en.add_argument("--out", type=Path, required=True, help="the ensemble checkpoint")
    en.set_defaults(func=_ensemble)


def _ensemble(args: argparse.Namespace) -> None:
    save_ensemble(args.out, list(args.members))
    print(f"ensemble of {len(args.members)} checkpoints: {args.out}")


def _add_trials(sub: argparse._SubParsersAction) -> None:
    d = TrialsConfig()
    tr = sub.add_parser("trials", help="Pick2Place's trial and error on the shelf: rounds of "
                                       "its own attempts, stored, and retraining on them",
                        description="Each round: new training scenes, --attempts per scene "
                                    "chosen epsilon-greedily among Pick2Place's own ranked "
                                    "placements (round 0: random candidates in the target "
                                    "region), stored as an episode store; then Pick2Place "
                                    "trained on every round's store. Writes OUT/rounds.csv "
                                    "(positive rate per round) and OUT/round-R/{store,"
                                    "pick2place.pt}; a rerun resumes.",
                        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    tr.add_argument("--task", choices=("shelf",), default=d.task)
    tr.add_argument("--rounds", type=int, default=d.rounds)
    tr.add_argument("--scenes", type=int, default=d.scenes, help="new scenes per round")
    tr.add_argument("--attempts", type=int, default=d.attempts, help="attempts per scene")
    tr.add_argument("--epsilon", type=float, default=d.epsilon,
                    help="share of random attempts once there is a model")
    tr.add_argument("--seed", type=int, default=d.seed)
    tr.add_argument("--workers", type=int, default=d.workers, help="collection processes")
    tr.add_argument("--shell-checkpoint", default="", metavar="PT",
                    help="the learned shell's UNet (p2p-bench train-shell --fill 0.7) the "
                         "candidates are built on; default: the true shell")
    tr.add_argument("--max-steps", type=int, default=None,
                    help="at most this many optimiser steps per round's training")
    tr.add_argument("--from", dest="prior", default="", metavar="DIR",
                    help="go on from another trials run's rounds: its stores come first, "
                         "read only, and this run's rounds are numbered after them")
    tr.add_argument("--policy", default="", metavar="PT",
                    help="with --from: the first new round's policy (a Pick2Place checkpoint "
                         "or ensemble); default: DIR's last round's checkpoint")
    tr.add_argument("--out", type=Path, required=True, help="the rounds' folder")
    tr.add_argument("--no-progress", action="store_true")
    tr.set_defaults(func=_trials)


def _trials(args: argparse.Namespace) -> None:
    plateau = PlateauConfig(**({} if args.max_steps is None else {"max_steps": args.max_steps}))
    cfg = TrialsConfig(task=args.task, rounds=args.rounds, scenes=args.scenes,
                       attempts=args.attempts, epsilon=args.epsilon, seed=args.seed,
                       shell_checkpoint=args.shell_checkpoint, workers=args.workers,
                       plateau=plateau, prior=args.prior, policy=args.policy)
    for row in run_trials(cfg, args.out, progress=not args.no_progress):
        print(f"round {row['round']}: {row['successes']}/{row['attempts']} successes "
              f"({100 * row['positive_rate']:.1f}%, strict {row['strict_successes']}), "
              f"{row['total_successes']} in all; {row['checkpoint']}")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``train``, ``evaluate``, ``ensemble`` and ``trials``."""
    _add_train(sub)
    _add_evaluate(sub)
    _add_ensemble(sub)
    _add_trials(sub)
