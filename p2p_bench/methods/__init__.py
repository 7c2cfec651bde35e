"""Methods: training from stores, deciding in the simulator, evaluating on test seeds.

:data:`METHODS` is the registry (name -> :class:`p2p_bench.methods.base.Method`, as Ravens'
``agents.names``): Pick2Place (:mod:`~p2p_bench.methods.pick2place`), the GT-State MLP
(:mod:`~p2p_bench.methods.gt_state`), TransporterNet-SE(3)
(:mod:`~p2p_bench.methods.transporter`), the task's demonstrator ``oracle`` and the
candidates' ``oracle-choice`` (:mod:`~p2p_bench.methods.oracle`). Pick2Place decides on
the learned shell, the paper's; ``pick2place-oracle-shell`` is its ablation, the same
checkpoints on the true shell, and ``pick2place-other-shell`` on another UNet's learned
shell than the one they were trained on. All share one rollout
(:mod:`~p2p_bench.methods.rollout`), one training skeleton
(:mod:`~p2p_bench.methods.trainer`) and one evaluation loop
(:mod:`~p2p_bench.methods.evaluation`). Adding a method is one module and one line here.
"""

from __future__ import annotations

from p2p_bench.methods.base import Method, TrainRequest
from p2p_bench.methods.gt_state import GTState
from p2p_bench.methods.oracle import Oracle, OracleChoice
from p2p_bench.methods.pick2place import Pick2Place, Pick2PlaceOracleShell, Pick2PlaceOtherShell
from p2p_bench.methods.transporter import Transporter
from p2p_data.errors import UserError

METHODS: dict[str, Method] = {m.name: m for m in (Pick2Place(), Pick2PlaceOracleShell(),
                                                  Pick2PlaceOtherShell(), GTState(),
                                                  Transporter(), Oracle(), OracleChoice())}
"""Every method by name."""
TRAIN_METHODS = tuple(name for name, m in METHODS.items() if m.trains and not m.checkpoint_of)
"""The methods ``p2p-bench train`` takes (an ablation evaluated on another method's
checkpoints trains nothing of its own)."""

__all__ = ["METHODS", "TRAIN_METHODS", "Method", "TrainRequest", "get_method"]


def get_method(name: str) -> Method:
    """The method called ``name``; a one-line error naming the known ones otherwise."""
    if name not in METHODS:
        raise UserError(f"unknown method {name!r}; one of {', '.join(METHODS)}")
    return METHODS[name]
