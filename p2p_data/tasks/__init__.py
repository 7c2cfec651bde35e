"""Tasks: scenes, success conditions, demonstrators and explorers, behind one interface.

:data:`TASKS` is the registry (name -> :class:`p2p_data.tasks.base.Task`, as Ravens'
``tasks.names``); :func:`get_task` looks a name up with a clear error. Adding a task is one
module with its :class:`Task` subclass and one line here. :func:`build_scene`,
:func:`observe`, :func:`run_attempt` and :func:`attempt_view` work on any task's config or
scene.
"""

from __future__ import annotations

from typing import Any

from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.errors import UserError
from p2p_data.sim.world import SimEnv
from p2p_data.tasks.base import Observation, Task, attempt_view, observe, run_attempt
from p2p_data.tasks.block_insertion import BlockInsertion, BlockScene, BlockTaskConfig
from p2p_data.tasks.shelf_placing import ShelfPlacing
from p2p_data.tasks.shelf_scene import ShelfScene, ShelfTaskConfig

TASKS: dict[str, Task] = {t.name: t for t in (ShelfPlacing(), BlockInsertion())}
"""Every task by name."""
_BY_CONFIG: dict[type, Task] = {t.config_type: t for t in TASKS.values()}
Scene = ShelfScene | BlockScene
TaskConfig = ShelfTaskConfig | BlockTaskConfig

__all__ = ["TASKS", "Observation", "Scene", "Task", "TaskConfig", "attempt_view", "build_scene",
           "get_task", "observe", "run_attempt", "task_of"]


def get_task(name: str) -> Task:
    """The task called ``name``; a one-line error naming the known ones otherwise."""
    if name not in TASKS:
        raise UserError(f"unknown task {name!r}; one of {', '.join(TASKS)}")
    return TASKS[name]


def task_of(config: Any) -> Task:
    """The task a task config belongs to."""
    task = _BY_CONFIG.get(type(config))
    if task is None:
        raise TypeError(f"not a task config: {type(config).__name__}; one of "
                        f"{[c.__name__ for c in _BY_CONFIG]}")
    return task


def build_scene(env: SimEnv, config: Any, seed: int, library: ObjectLibrary | None = None
                ) -> Any:
    """Build the scene of ``config``'s task for ``seed`` in the empty ``env``."""
    return task_of(config).build_scene(env, config, seed, library)
