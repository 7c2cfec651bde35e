"""The shell predictors by name: ``oracle`` (the true mesh ray cast through the mask) and
``learned`` (the UNet of a checkpoint, :mod:`p2p_models.object.shell_net`).

:func:`shell_factory` turns a name (and, for ``learned``, a checkpoint) into a function
``(mesh_world, T_world_cam) -> ShellPredictor`` for one object: the oracle needs the object's
true mesh and the camera, the learned predictor neither (its network is loaded once).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import trimesh

from p2p_data.config import require
from p2p_models.object.shell import OracleShell, ShellPredictor

ShellFactory = Callable[[trimesh.Trimesh, np.ndarray], ShellPredictor]


def _oracle(checkpoint: Path | None) -> ShellFactory:
    return lambda mesh_world, T_world_cam: OracleShell(mesh_world, T_world_cam)


def _learned(checkpoint: Path | None) -> ShellFactory:
    from p2p_models.object.shell_net import LearnedShell  # torch checkpoint: only when asked

    net = LearnedShell.from_checkpoint(Path(str(checkpoint)))
    return lambda mesh_world, T_world_cam: net


SHELL_PREDICTORS: dict[str, tuple[bool, Callable[[Path | None], ShellFactory]]] = {
    "oracle": (False, _oracle), "learned": (True, _learned)}
"""Name -> (needs a checkpoint, factory maker)."""


def check_shell(name: str, checkpoint: Path | str | None) -> None:
    """A :class:`p2p_data.errors.ConfigError` unless ``name`` is a predictor and has the
    checkpoint it needs."""
    require(name in SHELL_PREDICTORS, f"shell must be one of {', '.join(SHELL_PREDICTORS)}, "
            f"got {name!r}")
    require(not SHELL_PREDICTORS[name][0] or checkpoint is not None,
            f"a {name} shell needs a checkpoint (p2p-bench train-shell makes one)")


def shell_factory(name: str, checkpoint: Path | str | None = None) -> ShellFactory:
    """The predictor factory of ``name`` (module docstring)."""
    check_shell(name, checkpoint)
    return SHELL_PREDICTORS[name][1](None if checkpoint is None else Path(checkpoint))
