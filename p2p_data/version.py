"""The installed package's version, recorded with every dataset, checkpoint and result."""

from __future__ import annotations

import importlib.metadata


def package_version() -> str:
    try:
        return importlib.metadata.version("pick2place")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"
