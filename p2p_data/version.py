"""The installed package's version, recorded with every dataset, checkpoint and result, and
the environment a result was computed in (:func:`environment`)."""

from __future__ import annotations

import importlib.metadata
import platform
import subprocess
from pathlib import Path

DEPENDENCIES = ("numpy", "scipy", "torch", "pybullet", "trimesh", "open3d", "coacd", "zarr",
                "pandas")
"""The libraries whose versions can change a result (physics, geometry, learning)."""


def package_version() -> str:
    try:
        return importlib.metadata.version("pick2place")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _version(name: str) -> str:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def code_revision() -> str:
    """The git commit the package runs from, ``+dirty`` with uncommitted changes to
    tracked files; ``unknown`` outside a git checkout."""
    root = Path(__file__).resolve().parents[1]
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], check=True,
                              capture_output=True, text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no"], check=True, capture_output=True,
                               text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


def environment() -> dict[str, str]:
    """Python's and :data:`DEPENDENCIES`' versions and :func:`code_revision`: what a result
    JSON records, so that a row that changes with no code change can be traced to the
    environment (Table II's oracle lost 2 of 100 episodes between 2026-12-21 and 2026-12-23
    with the same code)."""
    return {"python": platform.python_version(), "code": code_revision(),
            **{name: _version(name) for name in DEPENDENCIES}}
