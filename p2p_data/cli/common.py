"""What every console script shares: one-line errors with a non-zero exit."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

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
