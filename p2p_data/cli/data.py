"""``p2p-data``: look at generated datasets."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from p2p_data.cli.common import run
from p2p_data.episodes import summarise

PROG = "p2p-data"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="Inspect pick2place datasets.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    info = sub.add_parser("info", help="summarise a dataset: config, episodes, seeds, depth",
                          description="Print a dataset's config and one line per episode.")
    info.add_argument("path", type=Path, help="dataset folder written by p2p-gen")
    return p


def _handle(args: argparse.Namespace) -> int:
    if args.command == "info":
        print(summarise(args.path))
        print(f"  previews: {args.path}/episode_*.png")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return run(PROG, build_parser(), _handle, argv)


if __name__ == "__main__":
    sys.exit(main())
