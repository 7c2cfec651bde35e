"""``oracle``: ground truth choosing among Pick2Place's own candidates; nothing to train.

It needs the task's goal pose (a ``target/T_world_goal`` array), so it acts on block
insertion only (:func:`p2p_bench.methods.rollout.oracle_decider`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from p2p_bench.methods.base import Method, TrainRequest
from p2p_bench.methods.rollout import Decider, oracle_decider
from p2p_data.config import require
from p2p_data.tasks import get_task
from p2p_models.pick2place.candidates import CandidateConfig


class Oracle(Method):
    """Ground truth's choice among the candidates (module docstring)."""

    name = "oracle"
    trains = False

    def _train(self, req: TrainRequest, out: Path, progress: bool) -> dict[str, Any]:
        raise NotImplementedError  # Method.train refuses first: trains is False

    def decider(self, task: str, checkpoint: Path | None) -> tuple[Decider, dict[str, Any]]:
        return oracle_decider(CandidateConfig.for_task(task)), {"training": {}, "seeds": {}}

    def check_task(self, task: str) -> None:
        goal = "target/T_world_goal" in {s.name for s in get_task(task).target_specs()}
        require(goal, "the oracle needs a goal pose: block insertion only")
