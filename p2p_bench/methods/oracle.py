"""The rungs above the method: ``oracle`` and ``oracle-choice``; nothing to train.

* ``oracle``: the task's demonstrator acting on ground truth
  (:meth:`p2p_data.tasks.base.Task.demonstration`): what the task allows at all. Block
  insertion's seats the block from its goal pose; the shelf's is the ground-truth planner
  (:mod:`p2p_data.tasks.shelf_planner`), trying its best placements until one succeeds.
* ``oracle-choice``: ground truth choosing among Pick2Place's own candidates, with the same
  end effector, coarse views and refinement
  (:func:`p2p_bench.methods.rollout.oracle_choice_decider`): the ceiling of the action space.
  Block insertion's scores the candidates by how near they put the block to its goal pose
  (a ``target/T_world_goal`` array); the shelf, which has no goal pose, proposes seated
  placements drawn uniformly from its (view, grasp, pixel) triples to its ground-truth
  chooser
  (:meth:`p2p_data.tasks.base.Task.choose_among`: the planner's checks on the true meshes,
  then the simulator on the best few).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from p2p_bench.methods.base import Method, TrainRequest
from p2p_bench.methods.rollout import Decider, demonstrator_decider, oracle_choice_decider
from p2p_data.config import require, to_dict
from p2p_data.tasks import Task, get_task
from p2p_models.pick2place.candidates import CandidateConfig


class _Untrained(Method):
    trains = False

    def _train(self, req: TrainRequest, out: Path, progress: bool) -> dict[str, Any]:
        raise NotImplementedError  # Method.train refuses first: trains is False


class Oracle(_Untrained):
    """The task's demonstrator (module docstring)."""

    name = "oracle"

    def decider(self, task: str, checkpoint: Path | None, shell_checkpoint: Path | None = None
                ) -> tuple[Decider, dict[str, Any]]:
        return demonstrator_decider(), {"training": {}, "seeds": {}}

    def check_task(self, task: str) -> None:
        has = type(get_task(task)).demonstration is not Task.demonstration
        require(has, f"{task} has no demonstrator yet: the oracle acts on block insertion "
                     f"and the shelf")


class OracleChoice(_Untrained):
    """Ground truth's choice among the candidates (module docstring)."""

    name = "oracle-choice"

    def decider(self, task: str, checkpoint: Path | None, shell_checkpoint: Path | None = None
                ) -> tuple[Decider, dict[str, Any]]:
        cfg = CandidateConfig.for_task(task)
        return oracle_choice_decider(cfg), {"training": {}, "seeds": {},
                                            "candidates": to_dict(cfg)}

    def check_task(self, task: str) -> None:
        spec = get_task(task)
        goal = "target/T_world_goal" in {s.name for s in spec.target_specs()}
        chooser = type(spec).choose_among is not Task.choose_among
        require(goal or chooser, f"oracle-choice needs a goal pose or a ground-truth "
                                 f"chooser, and {task} has neither")
