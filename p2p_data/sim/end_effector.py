"""What every end effector offers an attempt: bodies, a tool frame, a grip and a release.

Tool frame ``G`` (the same for every end effector, so the pick-place conversion of
:mod:`p2p_models.object.conversion` holds for all):

* origin the tool centre point (TCP): where the end effector meets the object;
* ``+z`` the approach direction, from the end effector towards the object (for placing,
  ``+z`` is ``a_insert``);
* ``+x`` the side the wrist camera sits on ("camera side"); ``+y = z x x``.

The bodies are static (mass 0) and moved by teleporting; contacts are checked geometrically
(:mod:`p2p_data.sim.attempt`). When unused an end effector is parked far from the scene, out
of every view. The registry of kinds is :data:`p2p_data.sim.END_EFFECTORS`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from p2p_data.geometry import make_transform
from p2p_data.sim.world import SimEnv

PARK = make_transform(translation=(50.0, 50.0, -50.0))


class EndEffector(ABC):
    """One end effector's bodies in one env, and where they are (module docstring)."""

    name: str
    """Registry key (``parallel-jaw``, ``suction``)."""
    guarded_approach: bool
    """True: the approach stops where the end effector first touches the object (a suction
    cup); False: it goes to ``T_pick`` and any contact fails the grasp (fingers)."""

    env: SimEnv
    config: Any
    T_world_G: np.ndarray

    @property
    @abstractmethod
    def bodies(self) -> tuple[int, ...]:
        """Every body of the end effector."""

    @property
    @abstractmethod
    def anchor(self) -> int:
        """The body a held object is fixed to."""

    @property
    @abstractmethod
    def max_hold_force(self) -> float:
        """The most force (N) a hold resists before the object slips."""

    @abstractmethod
    def move(self, T_world_G: np.ndarray, opening: float | None = None) -> None:
        """Teleport to ``T_world_G``; ``opening`` (m) is a jaw opening where there are jaws."""

    @abstractmethod
    def open(self) -> None:
        """Let go: the release state (jaws fully open, suction off) at the current pose."""

    @abstractmethod
    def grip(self, body: int) -> str | None:
        """Take hold of ``body`` at the current pose: None when it is held, otherwise why
        not (one line)."""

    @abstractmethod
    def in_env(self, env: SimEnv) -> EndEffector:
        """The same end effector over its bodies in ``env`` (a world rebuilt from a snapshot
        of the one it was made in)."""

    def park(self) -> None:
        """Move out of the scene, released."""
        self.open()
        self.move(PARK)
