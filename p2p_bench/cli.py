"""``p2p-bench``: benchmarks (and, as they land, training, evaluation and result tables)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from p2p_bench.assets_bench import (
    FAMILIES,
    AssetBenchConfig,
    format_asset_timings,
    run_asset_bench,
)
from p2p_bench.evaluation import METHODS, EvalConfig, evaluate, summarise
from p2p_bench.grasp_bench import GraspBenchConfig, format_grasp_trials, run_grasp_bench
from p2p_bench.gt_state_run import train_gt_state
from p2p_bench.harness import run_table
from p2p_bench.latency_bench import format_latency, run_latency_bench
from p2p_bench.paper import METHOD_ORDER, TABLES
from p2p_bench.perf_bench import PerfBenchConfig, format_perf, run_perf_bench
from p2p_bench.profiles import PROFILES
from p2p_bench.render_bench import RenderBenchConfig, format_timings, run_render_bench
from p2p_bench.report import markdown, report
from p2p_bench.scenes_bench import (
    BACKENDS,
    ScenesBenchConfig,
    format_scene_scores,
    run_scenes_bench,
)
from p2p_bench.shell_bench import (
    DEFAULT_CHECKPOINT,
    format_scores,
    run_eval_shell,
    run_train_shell,
)
from p2p_bench.tasks_bench import TaskBenchConfig, format_task_timings, run_task_bench
from p2p_bench.training import TrainRunConfig, train_pick2place
from p2p_bench.transporter_run import train_transporter
from p2p_data.cli.common import run
from p2p_data.errors import UserError
from p2p_models.affordance_training import AffordanceTrainConfig
from p2p_models.data_parallel import process_group
from p2p_models.gt_state import GTStateTrainConfig
from p2p_models.shell_data import ShellDataConfig
from p2p_models.shell_net import ShellTrainConfig
from p2p_models.transporter_training import TransporterTrainConfig

TRAIN_METHODS = ("pick2place", "gt-state", "transporter")

PROG = "p2p-bench"


def _resolution(text: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        msg = f"resolution must look like 160x120, got {text!r}"
        raise argparse.ArgumentTypeError(msg) from None
    return w, h


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="pick2place benchmarks.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    r = sub.add_parser("render", help="time capture rendering per renderer and resolution",
                       description="Time rendering one primitives scene from N views at each "
                                   "resolution with each renderer; prints ms per view and the "
                                   "ratio to TinyRenderer at 160x120, measured in one run.",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    d = RenderBenchConfig()
    r.add_argument("--resolutions", type=_resolution, nargs="+",
                   default=list(d.resolutions), metavar="WxH", help="resolutions to time")
    r.add_argument("--views", type=int, default=d.views, help="views per capture")
    r.add_argument("--renderers", nargs="+", choices=("tiny", "egl"), default=list(d.renderers),
                   help="renderers to time (one that cannot load is reported, not timed)")
    r.add_argument("--repeats", type=int, default=d.repeats,
                   help="captures per setting; the fastest counts")
    a = sub.add_parser("assets", help="time making and convex-decomposing objects per family",
                       description="Make N objects of each family through the mesh pipeline, "
                                   "decompose each with coacd into a fresh cache, then read "
                                   "them back from the cache; prints seconds per object.",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    a.add_argument("--n", type=int, default=AssetBenchConfig().n, help="objects per family")
    a.add_argument("--families", nargs="+", choices=FAMILIES, default=list(FAMILIES),
                   help="object families to time")
    t = sub.add_parser("tasks", help="time per episode of each task: settling, rendering, "
                                     "attempts",
                       description="Build N test episodes of each task at the default capture "
                                   "resolution and print seconds per episode spent settling "
                                   "the scene, rendering captures and object view, and running "
                                   "attempts (oracle for block insertion, explorer for shelf).",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    td = TaskBenchConfig()
    t.add_argument("--episodes", type=int, default=td.episodes, help="episodes per task")
    t.add_argument("--attempts", type=int, default=td.attempts, help="attempts per episode")
    t.add_argument("--sheets", type=Path, default=None,
                   help="folder for a capture sheet (PNG) of each task's first timed episode")
    pd = PerfBenchConfig()
    f = sub.add_parser("perf", help="generation episodes/s at 1 and 2 workers, bytes per "
                                    "episode, DataLoader items/s against raw reads",
                       description="Generate the same dataset with 1 and W workers, report "
                                   "episodes/s and bytes per episode, then load it through "
                                   "EpisodeDataset and a DataLoader against the raw zarr "
                                   "read-and-decode rate of the same chunks (one run; compare "
                                   "the ratios).",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    f.add_argument("--task", choices=("shelf", "block-insertion"), default=pd.task,
                   help="task to generate")
    f.add_argument("--n", type=int, default=pd.n, help="episodes per generation run")
    f.add_argument("--workers", type=int, default=pd.workers, help="workers of the parallel run")
    f.add_argument("--loader-workers", type=int, default=pd.loader_workers,
                   help="DataLoader worker processes")
    f.add_argument("--epochs", type=int, default=pd.epochs, help="passes per timed load")
    gd = GraspBenchConfig()
    g = sub.add_parser("grasps", help="lift rate of shell-sampled grasps in the simulator",
                       description="Drop N objects of each set, reconstruct each from its "
                                   "object view (oracle shell), sample grasps on the shell and "
                                   "execute some with the tasks' virtual gripper; prints the "
                                   "lift rate per set.",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    g.add_argument("--objects", type=int, default=gd.objects, help="objects per set")
    g.add_argument("--per-object", type=int, default=gd.per_object,
                   help="grasps executed per object, drawn among the sampled ones")
    g.add_argument("--seed", type=int, default=gd.seed, help="base seed")
    g.add_argument("--shell", choices=("oracle", "learned"), default=gd.shell,
                   help="shell predictor the grasps are sampled on")
    g.add_argument("--checkpoint", type=Path, default=DEFAULT_CHECKPOINT,
                   help="UNet checkpoint for --shell learned")
    sd, td_ = ShellDataConfig(), ShellTrainConfig()
    ts = sub.add_parser("train-shell", help="train the learned shell predictor (UNet)",
                        description="Ray-cast exact shells of synthetic training shapes from "
                                    "random views, fit the UNet, save the checkpoint with its "
                                    "configs and loss curve.",
                        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ts.add_argument("--objects", type=int, default=sd.objects, help="training objects")
    ts.add_argument("--views", type=int, default=sd.views, help="views per object")
    ts.add_argument("--steps", type=int, default=td_.steps, help="optimisation steps")
    ts.add_argument("--batch", type=int, default=td_.batch, help="batch size")
    ts.add_argument("--seed", type=int, default=td_.seed, help="seed of data and training")
    ts.add_argument("--out", type=Path, default=DEFAULT_CHECKPOINT, help="checkpoint file")
    es = sub.add_parser("eval-shell", help="exit-depth error and Chamfer distance of shells "
                                           "against the oracle on held-out objects",
                        description="Score the checkpoint's UNet, and two reference "
                                    "predictors, against exact shells of held-out objects.",
                        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    es.add_argument("--checkpoint", type=Path, default=DEFAULT_CHECKPOINT, help="checkpoint")
    es.add_argument("--set", dest="set_name", choices=("ycb-like", "synthetic"),
                    default="ycb-like", help="object set (its test split)")
    es.add_argument("--objects", type=int, default=30, help="objects")
    es.add_argument("--views", type=int, default=4, help="views per object")
    scd = ScenesBenchConfig()
    sc = sub.add_parser("scenes", help="depth error of scene representations along insertion "
                                       "directions, against the oracle; fit + render time",
                        description="Fit each backend to the 24 captures of N test scenes per "
                                    "task, render 16 held-out insertion views, compare with "
                                    "the simulator's render.",
                        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    sc.add_argument("--episodes", type=int, default=scd.episodes, help="scenes per task")
    sc.add_argument("--backends", nargs="+", choices=sorted(BACKENDS),
                    default=list(scd.backends), help="backends to score")
    sc.add_argument("--nerf-seconds", type=float, default=scd.nerf_seconds,
                    help="NeRF fitting budget per scene (s)")
    la = sub.add_parser("latency", help="Pick2Place decision latency: 16 views x 72 "
                                         "orientations scored at once",
                        description="Time the affordance model scoring every (view, "
                                    "orientation) pair at the default resolution, by stage, "
                                    "with peak memory.",
                        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    la.add_argument("--views", type=int, default=16, help="insertion views")
    la.add_argument("--orientations", type=int, default=72, help="object orientations")
    _add_train(sub)
    _add_evaluate(sub)
    _add_run_and_report(sub)
    return p


def _add_run_and_report(sub: argparse._SubParsersAction) -> None:
    ru = sub.add_parser("run", help="one paper table end to end: data, training and "
                                    "evaluation of every cell, cached and resumable",
                        description="Make (or reuse) the table's datasets, train each method "
                                    "for each cell (demos x seed), evaluate each checkpoint on "
                                    "the table's test settings and write per-episode rows "
                                    "under --runs. Finished stages are kept: a rerun skips "
                                    "them, a killed run resumes.",
                        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ru.add_argument("--table", choices=TABLES, required=True)
    ru.add_argument("--profile", choices=sorted(PROFILES), default="smoke",
                    help="sizes (p2p_bench/profiles.py): smoke for CI, cpu for this machine, "
                         "paper for the paper's counts")
    ru.add_argument("--methods", nargs="+", choices=METHOD_ORDER, default=list(METHOD_ORDER))
    ru.add_argument("--seeds", type=int, nargs="+", help="training seeds (default: the "
                    "profile's)")
    ru.add_argument("--runs", type=Path, help="runs folder (default: runs/<profile>)")
    ru.add_argument("--hours", type=float, help="start no new stage after this many hours; "
                    "rerun the same command to continue")
    ru.add_argument("--no-progress", action="store_true", help="no progress bars")
    rp = sub.add_parser("report", help="the paper's tables as CSV from a runs folder",
                        description="Pool the per-episode rows under RUNS/rows into the "
                                    "paper's two tables (success %%), a long CSV with 95%% "
                                    "Wilson intervals and the paper's values, and print them "
                                    "as markdown.",
                        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    rp.add_argument("--runs", type=Path, required=True, help="made by p2p-bench run")
    rp.add_argument("--out", type=Path, help="folder for the CSVs (default: --runs)")
    rp.add_argument("--figures", action="store_true",
                    help="also draw success against demos, and affordance maps of test "
                         "episodes where a Pick2Place checkpoint is in --runs")


def _add_train(sub: argparse._SubParsersAction) -> None:
    d, o = TrainRunConfig(data=("x",)), AffordanceTrainConfig()
    tr = sub.add_parser("train", help="train Pick2Place from stored demos or attempts, and/or "
                                      "by online trial and error; writes a checkpoint",
                        description="Label stored episodes (block insertion: behaviour "
                                    "cloning from the demonstrations; shelf: the stored "
                                    "attempts and their sparse reward), train the affordance "
                                    "model, optionally continue with epsilon-greedy trial and "
                                    "error in the simulator, and write the checkpoint.",
                        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    tr.add_argument("--method", choices=TRAIN_METHODS, default="pick2place")
    tr.add_argument("--task", choices=("block-insertion", "shelf"), default=d.task)
    tr.add_argument("--data", nargs="*", default=[], metavar="STORE",
                    help="episode stores made by p2p-gen")
    tr.add_argument("--episodes", type=int, default=d.episodes,
                    help="first N committed episodes per store (the number of demos); -1 all")
    tr.add_argument("--steps", type=int, help="optimiser steps on stored data (default: "
                    f"pick2place {o.steps}, gt-state {GTStateTrainConfig().steps}, "
                    f"transporter {TransporterTrainConfig().steps})")
    tr.add_argument("--batch", type=int, default=o.batch, help="labelled maps per step")
    tr.add_argument("--lr", type=float, help="Adam learning rate (default: pick2place "
                    f"{o.lr}, gt-state {GTStateTrainConfig().lr}, transporter "
                    f"{TransporterTrainConfig().lr})")
    tr.add_argument("--seed", type=int, default=d.seed, help="training seed")
    tr.add_argument("--no-augment", action="store_true",
                    help="transporter: no SE(2) augmentation (to check that it overfits)")
    tr.add_argument("--online", type=int, default=0, metavar="N",
                    help="episodes of online trial and error after the stored data")
    tr.add_argument("--setting", default=d.online_setting,
                    help="task setting of the online episodes (shelf: full|limited)")
    tr.add_argument("--epsilon", type=float, default=d.epsilon, help="exploration rate online")
    tr.add_argument("--updates", type=int, default=d.updates_per_episode,
                    help="optimiser steps after each online episode")
    tr.add_argument("--out", type=Path, required=True, help="checkpoint file to write")
    tr.add_argument("--no-progress", action="store_true", help="no progress bars")


def _add_evaluate(sub: argparse._SubParsersAction) -> None:
    d = EvalConfig()
    ev = sub.add_parser("evaluate", help="run a checkpoint on fixed test seeds; one CSV row "
                                         "per episode",
                        description="Build each test episode from its seed, let the policy "
                                    "choose a placement, execute it in the simulator; write "
                                    "one row per episode and print the success rate.",
                        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ev.add_argument("--method", choices=METHODS, default=d.method,
                    help="oracle: ground truth picks among Pick2Place's own candidates "
                         "(block insertion; no checkpoint)")
    ev.add_argument("--task", choices=("block-insertion", "shelf"), default=d.task)
    ev.add_argument("--setting", default=d.setting,
                    help="block: id|ood; shelf: full|limited (default: the task's first)")
    ev.add_argument("--episodes", type=int, default=d.episodes, help="test episodes")
    ev.add_argument("--seed", type=int, default=d.seed, help="base seed of the test split")
    ev.add_argument("--checkpoint", type=Path, help="made by p2p-bench train")
    ev.add_argument("--out", type=Path, required=True, help="CSV of per-episode results")
    ev.add_argument("--no-progress", action="store_true", help="no progress bars")


def _given(value: float | None, default: float) -> float:
    """A flag's value, or the method's default where it was not given (0 stays 0, so the
    config refuses it)."""
    return default if value is None else value


def _train_baseline(args: argparse.Namespace) -> None:
    if not args.data:
        raise UserError(f"{args.method} learns from stores only: give --data STORE")
    if args.online:
        raise UserError(f"{args.method} learns from stored attempts only; drop --online")
    data, progress = [str(p) for p in args.data], not args.no_progress
    if args.method == "gt-state":
        d = GTStateTrainConfig()
        m = train_gt_state(data, args.episodes, args.seed, int(_given(args.steps, d.steps)),
                           args.out, progress=progress, lr=_given(args.lr, d.lr))
        what = "NLL"
    else:
        d = TransporterTrainConfig()
        train = TransporterTrainConfig(steps=int(_given(args.steps, d.steps)),
                                       lr=_given(args.lr, d.lr), augment=not args.no_augment)
        m = train_transporter(data, args.task, args.episodes, args.seed, train, args.out,
                              progress=progress)
        what = "loss"
    print(f"{args.method}: {m['samples']} successful attempts from {m['episodes']} stored "
          f"episodes; {what} {m['first_loss']:.3f} -> {m['final_loss']:.3f}; "
          f"{m['seconds']:.0f} s; checkpoint {args.out}")


def _train(args: argparse.Namespace) -> None:
    if args.method != "pick2place":
        _train_baseline(args)
        return
    d = AffordanceTrainConfig()
    optim = AffordanceTrainConfig(steps=int(_given(args.steps, d.steps)), batch=args.batch,
                                  lr=_given(args.lr, d.lr))
    cfg = TrainRunConfig(task=args.task, data=tuple(str(p) for p in args.data),
                         episodes=args.episodes, seed=args.seed, optim=optim,
                         online_episodes=args.online, online_setting=args.setting,
                         epsilon=args.epsilon, updates_per_episode=args.updates)
    with process_group() as world:
        m = train_pick2place(cfg, args.out, progress=not args.no_progress)
    if not world.is_main:
        return
    loss = ("no offline steps" if m["first_loss"] is None
            else f"loss {m['first_loss']:.3f} -> {m['final_loss']:.3f}")
    online = m["online"]
    extra = (f"; online {online['successes']}/{online['episodes']} successes"
             if online else "")
    print(f"{m['samples']} labelled maps from {m['episodes']} stored episodes "
          f"({m['failed_demos']} failed demos, {m['unlabelled']} without a label); {loss}"
          f"{extra}; {m['seconds']:.0f} s on {m['processes']} process(es); checkpoint "
          f"{args.out}")


def _run(args: argparse.Namespace) -> None:
    if args.hours is not None and args.hours <= 0:
        raise UserError(f"--hours must be > 0, got {args.hours}")
    runs = args.runs or Path("runs") / args.profile
    c = run_table(args.table, PROFILES[args.profile], runs, tuple(args.methods),
                  None if args.seeds is None else tuple(args.seeds), args.hours,
                  progress=not args.no_progress)
    left = (f"; {c['left']} left for a later run (rerun the same command)" if c["left"]
            else "")
    print(f"{args.table} ({args.profile}): {c['run']} evaluations run, {c['cached']} kept "
          f"from earlier runs, {c['skipped']} could not be computed{left}; rows under "
          f"{runs / 'rows'}; tables: p2p-bench report --runs {runs}")


def _report(args: argparse.Namespace) -> None:
    out = args.out or args.runs
    cells, files, left_out = report(args.runs, out)
    print(markdown(cells))
    if left_out:
        print("\nrows outside the paper's cells, left out: "
              + "; ".join(f"{k}: {v}" for k, v in sorted(left_out.items())))
    if args.figures:
        from p2p_bench.figures import draw_figures
        files += draw_figures(cells, args.runs, out)
    print("\nwrote " + ", ".join(str(f) for f in files))


def _handle(args: argparse.Namespace) -> int:
    if args.command == "render":
        cfg = RenderBenchConfig(resolutions=tuple(args.resolutions), views=args.views,
                                renderers=tuple(args.renderers), repeats=args.repeats)
        rows, notes = run_render_bench(cfg)
        print(format_timings(rows))
        for note in notes:
            print(note)
    elif args.command == "assets":
        cfg = AssetBenchConfig(n=args.n, families=tuple(args.families))
        print(format_asset_timings(run_asset_bench(cfg)))
    elif args.command == "tasks":
        cfg = TaskBenchConfig(episodes=args.episodes, attempts=args.attempts, sheets=args.sheets)
        print(format_task_timings(run_task_bench(cfg)))
    elif args.command == "latency":
        print(format_latency(run_latency_bench(args.views, args.orientations)))
    elif args.command == "scenes":
        cfg = ScenesBenchConfig(episodes=args.episodes, backends=tuple(args.backends),
                                nerf_seconds=args.nerf_seconds)
        print(format_scene_scores(run_scenes_bench(cfg)))
    elif args.command == "train-shell":
        data = ShellDataConfig(objects=args.objects, views=args.views, seed=args.seed)
        cfg = ShellTrainConfig(steps=args.steps, batch=args.batch, seed=args.seed, data=data)
        s = run_train_shell(cfg, args.out)
        print(f"trained on {s['samples']} shells of {s['objects']} synthetic objects in "
              f"{s['seconds']:.0f} s; loss {1000 * s['loss_first_m']:.2f} -> "
              f"{1000 * s['loss_last_m']:.2f} mm (mean thickness error, first and last 5% of "
              f"steps); checkpoint {s['out']}")
    elif args.command == "eval-shell":
        data = ShellDataConfig(set_name=args.set_name, split="test", objects=args.objects,
                               views=args.views, seed=1)
        print(format_scores(run_eval_shell(args.checkpoint, data), data))
    elif args.command == "grasps":
        cfg = GraspBenchConfig(objects=args.objects, per_object=args.per_object, seed=args.seed,
                               shell=args.shell, checkpoint=args.checkpoint)
        print(format_grasp_trials(run_grasp_bench(cfg)))
    elif args.command == "train":
        _train(args)
    elif args.command == "evaluate":
        cfg = EvalConfig(task=args.task, setting=args.setting, episodes=args.episodes,
                         seed=args.seed, method=args.method)
        rows = evaluate(cfg, args.checkpoint, args.out, progress=not args.no_progress)
        print(f"{args.method} on {cfg.task} {cfg.gen_config().setting}: {summarise(rows)}; "
              f"rows {args.out}")
    elif args.command == "run":
        _run(args)
    elif args.command == "report":
        _report(args)
    elif args.command == "perf":
        cfg = PerfBenchConfig(task=args.task, n=args.n, workers=args.workers,
                              loader_workers=args.loader_workers, epochs=args.epochs)
        print(format_perf(run_perf_bench(cfg)))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return run(PROG, build_parser(), _handle, argv)


if __name__ == "__main__":
    sys.exit(main())
