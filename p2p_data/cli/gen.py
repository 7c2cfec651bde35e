"""``p2p-gen``: generate a dataset of simulated task episodes into a zarr episode store."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from p2p_data.cli.common import add_test_objects, run, ycb_root
from p2p_data.config import to_json
from p2p_data.generation.config import SETTINGS, TASK_NAMES, GenConfig
from p2p_data.generation.generate import GenSummary, RunOptions, default_workers, generate
from p2p_data.seeding import SPLITS
from p2p_data.sim.world import resolve_renderer
from p2p_data.store.inspection import human_bytes

PROG = "p2p-gen"


def build_parser() -> argparse.ArgumentParser:
    d = GenConfig()
    p = argparse.ArgumentParser(
        prog=PROG, formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Generate simulated pick-and-place episodes (scene, multi-view captures, "
                    "object view, ground truth, attempts) into a zarr episode store. Episode i "
                    "is a pure function of (seed, task, split, setting, i); runs can be "
                    "interrupted and finished with --resume.")
    p.add_argument("--task", choices=TASK_NAMES, default=d.task, help="task to generate")
    p.add_argument("--n", type=int, default=d.n, help="number of episodes")
    p.add_argument("--split", choices=SPLITS, default=d.split,
                   help="dataset split; train and test seeds never overlap")
    settings = "; ".join(f"{t}: {', '.join(s)}" for t, s in SETTINGS.items())
    p.add_argument("--setting", default=None,
                   help=f"task setting, the first listed by default ({settings})")
    p.add_argument("--seed", type=int, default=d.seed,
                   help="base seed from which every episode's seed derives")
    p.add_argument("--out", default=None,
                   help="store: a folder (default: datasets/TASK-SETTING-SPLIT) or an fsspec "
                        "URL such as s3://bucket/prefix")
    p.add_argument("--workers", type=int, default=default_workers(),
                   help="worker processes (default: the cores available)")
    p.add_argument("--resume", action="store_true",
                   help="finish an interrupted store made with the same config")
    p.add_argument("--overwrite", action="store_true", help="replace an existing store")
    p.add_argument("--views", type=int, default=d.views, help="capture views per episode")
    p.add_argument("--width", type=int, default=d.width, help="capture width in pixels")
    p.add_argument("--height", type=int, default=d.height, help="capture height in pixels")
    p.add_argument("--attempts", type=int, default=None,
                   help="attempts stored per episode (default: block-insertion 1, the oracle's "
                        "demonstration; shelf 0, random exploration costs 0.6 s per attempt)")
    p.add_argument("--shard-size", type=int, default=d.episodes_per_shard,
                   help="episodes per shard file (the unit of writing and committing)")
    p.add_argument("--renderer", choices=("auto", "tiny", "egl"), default="auto",
                   help="pybullet renderer: tiny (CPU), egl (OpenGL), auto (egl with a GPU)")
    add_test_objects(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="make the shards on this Dask scheduler's workers (e.g. "
                        "tcp://10.0.0.1:8786); they must reach --out at the same path")
    p.add_argument("--dry-run", action="store_true",
                   help="check the arguments and print the dataset config as JSON; generate "
                        "nothing")
    return p


def config_from_args(args: argparse.Namespace) -> tuple[GenConfig, RunOptions]:
    """The dataset config and run options a parsed command line asks for."""
    cfg = GenConfig(task=args.task, n=args.n, split=args.split, setting=args.setting or "",
                    seed=args.seed, views=args.views, width=args.width, height=args.height,
                    attempts=-1 if args.attempts is None else args.attempts,
                    episodes_per_shard=args.shard_size,
                    renderer=resolve_renderer(args.renderer), test_set=args.test_set,
                    ycb_root=ycb_root(args))
    out = args.out or Path("datasets") / f"{cfg.task}-{cfg.setting}-{cfg.split}"
    return cfg, RunOptions(out=out, workers=args.workers, resume=args.resume,
                           overwrite=args.overwrite, progress=not args.no_progress,
                           scheduler=args.scheduler)


def summary_line(s: GenSummary) -> str:
    rate = s.made / s.seconds if s.seconds > 0 else 0.0
    per = s.bytes_on_disk / max(s.committed, 1)
    return (f"{s.out}: made {s.made} episodes in {s.seconds:.1f} s ({rate:.2f} episodes/s); "
            f"{s.committed}/{s.total} committed, {human_bytes(s.bytes_on_disk)} on disk "
            f"({human_bytes(per)} per episode)")


def _handle(args: argparse.Namespace) -> int:
    cfg, opts = config_from_args(args)
    if args.dry_run:
        where = (f"on the Dask scheduler {opts.scheduler}" if opts.scheduler
                 else f"with {opts.workers} workers")
        print(f"{opts.out}: {cfg.n} episodes in {cfg.n_shards} shards {where}\n{to_json(cfg)}")
        return 0
    for line in cfg.task_spec.pool_notes(cfg.task_config(), cfg.split):
        print(line)  # objects of the set that cannot serve, and why
    try:
        summary = generate(cfg, opts)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted; committed shards are kept, finish with the same command "
              f"and --resume", file=sys.stderr)
        return 130
    print(summary_line(summary))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return run(PROG, build_parser(), _handle, argv)


if __name__ == "__main__":
    sys.exit(main())
