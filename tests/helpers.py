"""Helpers shared by the store tests: small stores and digests of their files."""

from __future__ import annotations

import hashlib
from pathlib import Path

SMALL = ["--views", "3", "--width", "32", "--height", "24", "--renderer", "tiny",
         "--no-progress"]
"""Capture options that make episodes cheap: 3 views of 32 x 24 px."""


def block_args(out: Path, n: int = 4, shard: int = 2, workers: int = 1) -> list[str]:
    return ["--task", "block-insertion", "--n", str(n), "--shard-size", str(shard),
            "--workers", str(workers), "--out", str(out), *SMALL]


def tree_digest(path: Path) -> dict[str, str]:
    """SHA-256 of every file under ``path``, by relative path."""
    return {p.relative_to(path).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(Path(path).rglob("*")) if p.is_file()}
