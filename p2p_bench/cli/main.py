"""``p2p-bench``: micro-benchmarks, training and evaluation of the methods, the paper's
tables. Each command group registers its parsers and handlers (``set_defaults(func=...)``):
:mod:`p2p_bench.cli.micro`, :mod:`p2p_bench.cli.methods`, :mod:`p2p_bench.cli.tables`."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from p2p_bench.cli import methods, micro, tables
from p2p_data.cli.common import run

PROG = "p2p-bench"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="pick2place benchmarks, training, "
                                "evaluation and the paper's tables.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for group in (micro, methods, tables):
        group.register(sub)
    return p


def _handle(args: argparse.Namespace) -> int:
    args.func(args)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return run(PROG, build_parser(), _handle, argv)


if __name__ == "__main__":
    sys.exit(main())
