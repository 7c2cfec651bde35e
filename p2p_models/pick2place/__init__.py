"""Pick2Place: the affordance model, its candidates, labels, policy and training.

``affordance`` (object-kernel cross-correlation over perspective views), ``candidates``
(grasps, TSDF and views of an episode), ``policy`` (ranking every placement), ``labels``
(demo and attempt labels), ``training`` (behaviour cloning and trial and error) and
``data_parallel`` (torchrun DDP). The pick-place conversion is the object model's
(:mod:`p2p_models.object.conversion`).
"""

from p2p_models.pick2place.affordance import AffordanceConfig, AffordanceModel
from p2p_models.pick2place.candidates import CandidateConfig, Candidates, make_candidates
from p2p_models.pick2place.policy import Placement, best_feasible, rank_placements
from p2p_models.pick2place.training import AffordanceTrainConfig, train_affordance

__all__ = ["AffordanceConfig", "AffordanceModel", "AffordanceTrainConfig", "CandidateConfig",
           "Candidates", "Placement", "best_feasible", "make_candidates", "rank_placements",
           "train_affordance"]
