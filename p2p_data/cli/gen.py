"""``p2p-gen``: generate a dataset of simulated episodes."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from p2p_data.captures import CaptureConfig
from p2p_data.cli.common import human_bytes, run
from p2p_data.generate import TASKS, GenConfig, generate
from p2p_data.seeding import SPLITS
from p2p_data.sim import SimConfig

PROG = "p2p-gen"


def build_parser() -> argparse.ArgumentParser:
    defaults, cap = GenConfig(), CaptureConfig()
    p = argparse.ArgumentParser(
        prog=PROG, formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Generate simulated episodes (scene, 24-view captures, ground truth) into "
                    "a dataset folder. Episode i is a pure function of (seed, task, split, i).")
    p.add_argument("--task", choices=TASKS, default=defaults.task,
                   help="task whose scenes to generate")
    p.add_argument("--n", type=int, default=defaults.n, help="number of episodes")
    p.add_argument("--split", choices=SPLITS, default=defaults.split,
                   help="dataset split; train and test seeds never overlap")
    p.add_argument("--seed", type=int, default=defaults.seed,
                   help="base seed from which every episode's seed derives")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default: datasets/TASK-SPLIT)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing dataset folder at --out")
    p.add_argument("--views", type=int, default=cap.n_views,
                   help="capture views per episode, on rings looking at the scene centre")
    p.add_argument("--width", type=int, default=cap.width, help="capture width in pixels")
    p.add_argument("--height", type=int, default=cap.height, help="capture height in pixels")
    p.add_argument("--renderer", choices=("auto", "tiny", "egl"), default="auto",
                   help="pybullet renderer: tiny (CPU), egl (OpenGL), auto (egl with a GPU)")
    return p


def config_from_args(args: argparse.Namespace) -> GenConfig:
    """The typed config that a parsed command line asks for."""
    out = args.out if args.out is not None else Path("datasets") / f"{args.task}-{args.split}"
    capture = CaptureConfig(n_views=args.views, width=args.width, height=args.height)
    return GenConfig(task=args.task, n=args.n, split=args.split, seed=args.seed, out=out,
                     overwrite=args.overwrite, capture=capture,
                     sim=SimConfig(renderer=args.renderer))


def _handle(args: argparse.Namespace) -> int:
    summary = generate(config_from_args(args))
    print(f"wrote {summary.episodes} episodes ({summary.settled} settled) to {summary.out}: "
          f"{human_bytes(summary.bytes_on_disk)} in {summary.seconds:.1f} s "
          f"({summary.episodes / summary.seconds:.2f} episodes/s)")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return run(PROG, build_parser(), _handle, argv)


if __name__ == "__main__":
    sys.exit(main())
