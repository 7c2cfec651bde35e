"""What every console script shares: one-line errors with a non-zero exit."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from p2p_data.errors import UserError

EXIT_USAGE = 2


def run(prog: str, parser: argparse.ArgumentParser, handler: Callable[[argparse.Namespace], int],
        argv: Sequence[str] | None) -> int:
    """Parse ``argv`` and call ``handler``; a :class:`UserError` becomes ``prog: error: ...``."""
    args = parser.parse_args(argv)
    try:
        return handler(args)
    except UserError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130


def add_test_objects(p: argparse.ArgumentParser) -> None:
    """``--test-set`` and ``--ycb-root``: the test episodes' objects (shelf)."""
    p.add_argument("--test-set", default="", choices=("", "ycb-like", "ycb"),
                   help="shelf: the test episodes' objects (default ycb-like; ycb: the real "
                        "YCB objects of --ycb-root, as the paper tests)")
    p.add_argument("--ycb-root", default="", metavar="DIR",
                   help="a YCB folder in its standard layout (NNN_name/google_16k/textured.obj)")


def ycb_root(args: argparse.Namespace) -> str:
    """``--ycb-root`` made absolute (a dataset's identity must not depend on the cwd)."""
    return str(Path(args.ycb_root).resolve()) if args.ycb_root else ""
