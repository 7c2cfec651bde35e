"""Sizes of a ``p2p-bench run``: how much data, training and testing each table cell gets.

Three profiles (:data:`PROFILES`):

* ``smoke``: every stage end to end at toy sizes (1 demo, a few optimiser steps, one test
  episode per setting): each table in a few minutes on 2 cores, for CI. Its numbers mean
  nothing.
* ``cpu``: the full protocol (1, 10 and 100 demos; ID and OOD tests; shelf trial and error
  in both settings) at sizes a 2-core machine finishes cell by cell: 100 test episodes per
  setting (the paper's and Ravens' count), one training seed, Pick2Place at most 3000 steps
  (it stops on a held-out plateau). Run it in pieces with ``--hours``; finished cells are
  kept.
* ``paper``: the paper's counts as far as it states them (1/10/100 demos) with Ravens'
  evaluation size (100 test episodes per setting) and longer training; a GPU recommended.

Block-insertion demonstrations come from one train-split ID store of ``max(demos)``
episodes; a cell with N demos trains on its first N. The shelf learns by trial and error in
``shelf_rounds`` rounds (:mod:`p2p_bench.methods.trials`): each round ``shelf_episodes`` new
training scenes with ``shelf_attempts`` of Pick2Place's own epsilon-greedy attempts each
(sparse reward; round 0 random candidates), then Pick2Place retrained on every round's
store (at most ``shelf_round_steps`` steps); every shelf method's cell then trains on all the
rounds' stores (Pick2Place to its held-out plateau, at most ``pick2place_steps``). Every
method's test episodes are the first ``test_episodes`` of the test split (seeds never shared
with training). Pick2Place decides on the learned shell of one UNet per runs folder and
object-view framing, trained on ``shell_objects`` synthetic shapes (never the task's
objects); the shelf's rounds and its cell train on that shell too.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from p2p_bench.methods import TrainRequest, get_method
from p2p_bench.methods.trials import TrialsConfig
from p2p_data.config import require
from p2p_data.generation.generate import default_workers
from p2p_data.tasks import get_task
from p2p_models.object.shell_data import for_framing
from p2p_models.object.shell_net import ShellTrainConfig
from p2p_models.plateau import PlateauConfig


@dataclass(frozen=True)
class Profile:
    """One profile's sizes (module docstring); steps are optimiser steps on stored data."""

    name: str
    demos: tuple[int, ...] = (1, 10, 100)
    test_episodes: int = 20
    seeds: tuple[int, ...] = (0,)
    pick2place_steps: int = 1500
    pick2place_batch: int = 4
    gt_state_steps: int = 4000
    transporter_steps: int = 2000
    transporter_augment: bool = True
    shelf_rounds: int = 4
    shelf_episodes: int = 32
    shelf_attempts: int = 16
    shelf_round_steps: int = 600
    epsilon: float = 0.3
    shell_objects: int = 200
    """The learned shell's UNet (``p2p-bench train-shell``, one per runs folder, which
    Pick2Place decides on): synthetic training objects, views of each, optimiser steps."""
    shell_views: int = 8
    shell_steps: int = 2000

    def __post_init__(self) -> None:
        require(bool(self.demos) and all(n >= 1 for n in self.demos),
                f"demos must be counts >= 1, got {self.demos}")
        require(self.test_episodes >= 1, f"test_episodes must be >= 1, got "
                f"{self.test_episodes}")
        require(bool(self.seeds) and all(s >= 0 for s in self.seeds),
                f"seeds must be >= 0, got {self.seeds}")
        require(min(self.pick2place_steps, self.pick2place_batch, self.gt_state_steps,
                    self.transporter_steps, self.shelf_rounds, self.shelf_episodes,
                    self.shelf_attempts, self.shelf_round_steps) >= 1,
                "steps, batch, shelf rounds, episodes and attempts must be >= 1")
        require(0.0 <= self.epsilon <= 1.0, f"epsilon must be in [0, 1], got {self.epsilon}")

    def shell_config(self, fill: float | None = None) -> ShellTrainConfig:
        """How a runs folder's learned shell is trained for object views framed to ``fill``
        (None: unframed; :func:`p2p_models.object.shell_data.for_framing`): the
        train-shell defaults but for the sizes."""
        d = ShellTrainConfig()
        return replace(d, steps=self.shell_steps, data=for_framing(replace(
            d.data, objects=self.shell_objects, views=self.shell_views), fill))

    def trials_config(self, task: str, shell: Path) -> TrialsConfig:
        """The trial-and-error rounds of a task of sparse reward (module docstring), on the
        learned shell of the UNet at ``shell``."""
        return TrialsConfig(task=task, rounds=self.shelf_rounds, scenes=self.shelf_episodes,
                            attempts=self.shelf_attempts, epsilon=self.epsilon,
                            shell_checkpoint=str(shell), workers=default_workers(),
                            plateau=PlateauConfig(max_steps=self.shelf_round_steps))

    def train_request(self, method: str, task: str, stores: tuple[str, ...], n_demos: int,
                      seed: int, shell: str = "", labels: str = "") -> TrainRequest:
        """What a training cell of ``method`` trains on: a demos task's first ``n_demos``
        episodes of its store, or every attempt of the trial-and-error rounds' ``stores``
        (Pick2Place on the learned shell of ``shell``, the one its rounds were chosen on,
        reusing the rounds' labels in the folder ``labels``)."""
        demos = get_task(task).learns_from_demos
        method = get_method(method).checkpoint_of or method
        steps = {"pick2place": self.pick2place_steps, "gt-state": self.gt_state_steps,
                 "transporter": self.transporter_steps}[method]
        on_shell = shell if get_method(method).shell == "learned" and not demos else ""
        return TrainRequest(task=task, data=tuple(stores), episodes=n_demos if demos else -1,
                            seed=seed, steps=steps, batch=self.pick2place_batch,
                            augment=self.transporter_augment, shell_checkpoint=on_shell,
                            label_cache=labels if on_shell else "")


PROFILES = {
    "smoke": Profile("smoke", demos=(1,), test_episodes=1, pick2place_steps=2,
                     pick2place_batch=1, gt_state_steps=20, transporter_steps=2,
                     transporter_augment=False, shelf_rounds=1, shelf_episodes=1,
                     shelf_attempts=3, shelf_round_steps=2, shell_objects=2, shell_views=1,
                     shell_steps=2),
    "cpu": Profile("cpu", test_episodes=100, pick2place_steps=3000, shelf_rounds=11),
    "paper": Profile("paper", test_episodes=100, pick2place_steps=4000,
                     gt_state_steps=20000, transporter_steps=20000, shelf_rounds=10,
                     shelf_episodes=100, shelf_round_steps=3000),
}
