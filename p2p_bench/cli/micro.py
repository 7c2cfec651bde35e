"""``p2p-bench`` micro-benchmarks: rendering, assets, tasks, generation, grasps, shells,
scene representations and decision latency (:mod:`p2p_bench.micro`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from p2p_bench.micro.assets import (
    FAMILIES,
    AssetBenchConfig,
    format_asset_timings,
    run_asset_bench,
)
from p2p_bench.micro.grasps import GraspBenchConfig, format_grasp_trials, run_grasp_bench
from p2p_bench.micro.latency import format_latency, run_latency_bench
from p2p_bench.micro.perf import PerfBenchConfig, format_perf, run_perf_bench
from p2p_bench.micro.render import RenderBenchConfig, format_timings, run_render_bench
from p2p_bench.micro.scenes import (
    BACKENDS,
    ScenesBenchConfig,
    format_scene_scores,
    run_scenes_bench,
)
from p2p_bench.micro.shell import (
    DEFAULT_CHECKPOINT,
    format_scores,
    run_eval_shell,
    run_train_shell,
)
from p2p_bench.micro.tasks import TaskBenchConfig, format_task_timings, run_task_bench
from p2p_bench.micro.train_step import format_train_step, run_train_step_bench
from p2p_data.tasks import TASKS
from p2p_models.object.shell_data import (
    FILL_SPREAD,
    FRAMED_CROP,
    ORIENTATIONS,
    ShellDataConfig,
    for_framing,
)
from p2p_models.object.shell_net import ShellNetConfig, ShellTrainConfig


def _resolution(text: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        msg = f"resolution must look like 160x120, got {text!r}"
        raise argparse.ArgumentTypeError(msg) from None
    return w, h


def _add_render(sub: argparse._SubParsersAction) -> None:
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
    r.set_defaults(func=_render)


def _render(args: argparse.Namespace) -> None:
    cfg = RenderBenchConfig(resolutions=tuple(args.resolutions), views=args.views,
                            renderers=tuple(args.renderers), repeats=args.repeats)
    rows, notes = run_render_bench(cfg)
    print(format_timings(rows))
    for note in notes:
        print(note)


def _add_assets(sub: argparse._SubParsersAction) -> None:
    a = sub.add_parser("assets", help="time making and convex-decomposing objects per family",
                       description="Make N objects of each family through the mesh pipeline, "
                                   "decompose each with coacd into a fresh cache, then read "
                                   "them back from the cache; prints seconds per object.",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    a.add_argument("--n", type=int, default=AssetBenchConfig().n, help="objects per family")
    a.add_argument("--families", nargs="+", choices=FAMILIES, default=list(FAMILIES),
                   help="object families to time")
    a.set_defaults(func=_assets)


def _assets(args: argparse.Namespace) -> None:
    cfg = AssetBenchConfig(n=args.n, families=tuple(args.families))
    print(format_asset_timings(run_asset_bench(cfg)))


def _add_tasks(sub: argparse._SubParsersAction) -> None:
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
    t.set_defaults(func=_tasks)


def _tasks(args: argparse.Namespace) -> None:
    cfg = TaskBenchConfig(episodes=args.episodes, attempts=args.attempts, sheets=args.sheets)
    print(format_task_timings(run_task_bench(cfg)))


def _add_perf(sub: argparse._SubParsersAction) -> None:
    pd = PerfBenchConfig()
    f = sub.add_parser("perf", help="generation episodes/s at 1 and 2 workers, bytes per "
                                    "episode, DataLoader items/s against raw reads",
                       description="Generate the same dataset with 1 and W workers, report "
                                   "episodes/s and bytes per episode, then load it through "
                                   "EpisodeDataset and a DataLoader against the raw zarr "
                                   "read-and-decode rate of the same chunks (one run; compare "
                                   "the ratios).",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    f.add_argument("--task", choices=tuple(TASKS), default=pd.task,
                   help="task to generate")
    f.add_argument("--n", type=int, default=pd.n, help="episodes per generation run")
    f.add_argument("--workers", type=int, default=pd.workers, help="workers of the parallel run")
    f.add_argument("--loader-workers", type=int, default=pd.loader_workers,
                   help="DataLoader worker processes")
    f.add_argument("--epochs", type=int, default=pd.epochs, help="passes per timed load")
    f.set_defaults(func=_perf)


def _perf(args: argparse.Namespace) -> None:
    cfg = PerfBenchConfig(task=args.task, n=args.n, workers=args.workers,
                          loader_workers=args.loader_workers, epochs=args.epochs)
    print(format_perf(run_perf_bench(cfg)))


def _add_grasps(sub: argparse._SubParsersAction) -> None:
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
    g.add_argument("--fill", type=float, default=None,
                   help="frame the object view to this share of the image (the shelf's: 0.7)")
    g.set_defaults(func=_grasps)


def _grasps(args: argparse.Namespace) -> None:
    cfg = GraspBenchConfig(objects=args.objects, per_object=args.per_object, seed=args.seed,
                           shell=args.shell, checkpoint=args.checkpoint, fill=args.fill)
    print(format_grasp_trials(run_grasp_bench(cfg)))


def _add_train_shell(sub: argparse._SubParsersAction) -> None:
    sd, td_ = ShellDataConfig(), ShellTrainConfig()
    ts = sub.add_parser("train-shell", help="train the learned shell predictor (UNet)",
                        description="Ray-cast exact shells of training shapes (synthetic, or "
                                    "--set's training split) from random views, fit the UNet, "
                                    "save the checkpoint with its configs and loss curve.",
                        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ts.add_argument("--set", dest="set_name", choices=("synthetic", "ycb-like"),
                    default=sd.set_name, help="object set whose training split the shapes "
                    "come from (ycb-like: household-like shapes, none of them a test item)")
    ts.add_argument("--objects", type=int, default=sd.objects, help="training objects")
    ts.add_argument("--views", type=int, default=sd.views, help="views per object")
    ts.add_argument("--orientation", choices=ORIENTATIONS, default=sd.orientation,
                    help="resting: objects in their stable poses on a plane, turned "
                         "about the vertical (as on a table); uniform: at uniform random "
                         "rotations (every UNet before 2026-12-20)")
    ts.add_argument("--fill", type=float, default=None,
                    help="train for object views framed to this share of the image (the "
                         f"shelf's: 0.7), drawn within +-{FILL_SPREAD} of it, on "
                         f"{FRAMED_CROP} px crops")
    ts.add_argument("--width", type=int, default=td_.net.width,
                    help="UNet channels at full resolution (doubling at each level)")
    ts.add_argument("--steps", type=int, default=td_.steps, help="optimisation steps")
    ts.add_argument("--batch", type=int, default=td_.batch, help="batch size")
    ts.add_argument("--seed", type=int, default=td_.seed, help="seed of data and training")
    ts.add_argument("--out", type=Path, default=DEFAULT_CHECKPOINT, help="checkpoint file")
    ts.set_defaults(func=_train_shell)


def _train_shell(args: argparse.Namespace) -> None:
    data = for_framing(ShellDataConfig(set_name=args.set_name, objects=args.objects,
                                       views=args.views, seed=args.seed,
                                       orientation=args.orientation), args.fill)
    cfg = ShellTrainConfig(steps=args.steps, batch=args.batch, seed=args.seed, data=data,
                           net=ShellNetConfig(width=args.width))
    s = run_train_shell(cfg, args.out)
    print(f"trained on {s['samples']} shells of {s['objects']} {args.set_name} objects in "
          f"{s['seconds']:.0f} s; loss {1000 * s['loss_first_m']:.2f} -> "
          f"{1000 * s['loss_last_m']:.2f} mm (mean thickness error, first and last 5% of "
          f"steps); checkpoint {s['out']}")


def _add_eval_shell(sub: argparse._SubParsersAction) -> None:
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
    es.add_argument("--orientation", choices=ORIENTATIONS, default=ShellDataConfig().orientation,
                    help="how the held-out objects are turned (as train-shell's option)")
    es.add_argument("--fill", type=float, default=None,
                    help="views framed to this share of the image (as train-shell's option)")
    es.set_defaults(func=_eval_shell)


def _eval_shell(args: argparse.Namespace) -> None:
    data = for_framing(ShellDataConfig(set_name=args.set_name, split="test",
                                       objects=args.objects, views=args.views, seed=1,
                                       orientation=args.orientation), args.fill)
    print(format_scores(run_eval_shell(args.checkpoint, data), data))


def _add_scenes(sub: argparse._SubParsersAction) -> None:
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
    sc.set_defaults(func=_scenes)


def _scenes(args: argparse.Namespace) -> None:
    cfg = ScenesBenchConfig(episodes=args.episodes, backends=tuple(args.backends),
                            nerf_seconds=args.nerf_seconds)
    print(format_scene_scores(run_scenes_bench(cfg)))


def _add_latency(sub: argparse._SubParsersAction) -> None:
    la = sub.add_parser("latency", help="Pick2Place decision latency: 16 views x 72 "
                                         "orientations scored at once",
                        description="Time the affordance model scoring every (view, "
                                    "orientation) pair at the default resolution, by stage, "
                                    "with peak memory.",
                        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    la.add_argument("--views", type=int, default=16, help="insertion views")
    la.add_argument("--orientations", type=int, default=72, help="object orientations")
    la.set_defaults(func=_latency)


def _latency(args: argparse.Namespace) -> None:
    print(format_latency(run_latency_bench(args.views, args.orientations)))


def _add_train_step(sub: argparse._SubParsersAction) -> None:
    ts = sub.add_parser("train-step", help="Pick2Place training sample cost per object "
                                           "encoder stride",
                        description="Time one block-insertion training sample's forward and "
                                    "backward pass with the object encoder's stride 1 and 2, "
                                    "in one run, and print the ratio.",
                        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ts.add_argument("--volumes", type=int, default=17, help="object volumes per sample")
    ts.add_argument("--views", type=int, default=9, help="views per sample")
    ts.add_argument("--resolution", type=int, default=48, help="object volume resolution")
    ts.set_defaults(func=_train_step)


def _train_step(args: argparse.Namespace) -> None:
    print(format_train_step(run_train_step_bench(args.volumes, args.views, args.resolution)))


def register(sub: argparse._SubParsersAction) -> None:
    """Add the micro-benchmark commands."""
    for add in (_add_render, _add_assets, _add_tasks, _add_perf, _add_grasps, _add_train_shell,
                _add_eval_shell, _add_scenes, _add_latency, _add_train_step):
        add(sub)
