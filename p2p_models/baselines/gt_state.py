"""GT-State MLP baseline: ground-truth object poses to pick and place poses (Ravens' design).

Input (:func:`featurise`): every body but the floor and tables, in body-id order, as
``[x, y, z, roll, pitch, yaw]`` (m, rad; pybullet Euler angles, :mod:`p2p_data.geometry`),
featurised as ``[v, cos v, sin v]`` and padded with zeros (all 18 features of an empty slot)
to ``max_objects`` bodies, then standardised with the training set's mean and deviation per
feature (as Ravens' agent does; a feature that never varies is left as it is).

Output (:data:`ACTION_DIMS`): the pick ``(x, y, z, theta)``, a top-down grasp (palm normal
straight down, yawed by theta), and the place pose of the gripper ``(x, y, z, roll, pitch,
yaw)``, which also gives ``a_insert`` (its palm normal). Targets are standardised with the
training set's mean and deviation, kept in the checkpoint.

Net (:class:`GTStateMLP`): Dense 128-relu, dropout 0.1, Dense 128 with a skip of the input
features, then a mixture-density head of 26 diagonal Gaussians, trained by negative
log-likelihood with Adam (lr 2e-4, batch up to 128). ``steps = 3`` chains three such nets
(Ravens' 3-step variant): pick; place (x, y, yaw) given the pick; place (z, roll, pitch)
given both (teacher-forced in training). Acting takes the mean of each mixture's most
probable component.

Departures from Ravens, and why:

* the pick has a height: Ravens reads it from its heightmap, a ground-truth agent has none,
  and our gripper needs it;
* targets are standardised: the place height and angles span very different ranges;
* a fixed input width for scenes with different numbers of bodies (Ravens' tasks each have
  a fixed count): empty slots are zeros, so they add nothing to the first layer;
* grasps from shelf attempts that are not top-down are projected to top-down (their yaw).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from p2p_data.config import require
from p2p_data.geometry import euler_to_matrix, make_transform, matrix_to_euler
from p2p_data.store.schema import MAX_BODIES

ACTION_DIMS = ("pick_x", "pick_y", "pick_z", "pick_theta", "place_x", "place_y", "place_z",
               "place_roll", "place_pitch", "place_yaw")
STATIC_KINDS = ("floor", "table")
CHAIN = ((0, 1, 2, 3), (4, 5, 9), (6, 7, 8))
"""Action indices each net of the 3-step chain predicts, in order."""


@dataclass(frozen=True)
class GTStateConfig:
    """Sizes of the baseline (module docstring)."""

    max_objects: int = MAX_BODIES - len(STATIC_KINDS)
    """Non-static bodies featurised: every body a stored episode can hold (the store has
    :data:`p2p_data.store.schema.MAX_BODIES` slots, floor and table among them), so no scene of
    either task is refused (a shelf test scene has the shelf, the target and up to 9
    objects)."""
    hidden: int = 128
    mixtures: int = 26
    dropout: float = 0.1
    steps: int = 3
    """1: one net for the whole action; 3: Ravens' chained variant."""

    def __post_init__(self) -> None:
        require(self.steps in (1, 3), f"steps must be 1 or 3, got {self.steps}")
        require(self.max_objects >= 1 and self.hidden >= 1 and self.mixtures >= 1,
                "max_objects, hidden and mixtures must be >= 1")

    @property
    def features(self) -> int:
        return self.max_objects * 18


def featurise(poses: np.ndarray, kinds: tuple[str, ...], max_objects: int) -> np.ndarray:
    """(max_objects * 18,) float32 features of the bodies' poses (N, 4, 4) (module
    docstring); bodies of :data:`STATIC_KINDS` are left out."""
    rows = [np.concatenate([T[:3, 3], matrix_to_euler(T[:3, :3])])
            for T, k in zip(poses, kinds, strict=True) if k not in STATIC_KINDS]
    if len(rows) > max_objects:
        raise ValueError(f"{len(rows)} objects do not fit max_objects = {max_objects}")
    f = np.zeros((max_objects, 18))
    if rows:
        v = np.stack(rows)
        f[:len(rows)] = np.concatenate([v, np.cos(v), np.sin(v)], axis=1)
    return f.reshape(-1).astype(np.float32)


def action_of(T_pick: np.ndarray, T_place: np.ndarray) -> np.ndarray:
    """(10,) action (:data:`ACTION_DIMS`) of a pick and a place gripper pose."""
    theta = math.atan2(T_pick[1, 0], T_pick[0, 0])
    return np.concatenate([T_pick[:3, 3], [theta], T_place[:3, 3],
                           matrix_to_euler(T_place[:3, :3])]).astype(np.float32)


def poses_of(action: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(T_pick, a_insert, T_place)`` of an action (:data:`ACTION_DIMS`)."""
    a = np.asarray(action, dtype=float)
    c, s = math.cos(a[3]), math.sin(a[3])
    R_pick = np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])  # Rz(theta) Rx(pi)
    T_place = make_transform(euler_to_matrix(a[7:10]), a[4:7])
    return make_transform(R_pick, a[:3]), T_place[:3, 2].copy(), T_place


class MDN(nn.Module):
    """Features -> a mixture of ``k`` diagonal Gaussians over ``d`` dims."""

    def __init__(self, n_in: int, d: int, cfg: GTStateConfig) -> None:
        super().__init__()
        h, self.k, self.d = cfg.hidden, cfg.mixtures, d
        self.l1 = nn.Sequential(nn.Linear(n_in, h), nn.ReLU(), nn.Dropout(cfg.dropout))
        self.l2 = nn.Sequential(nn.Linear(h + n_in, h), nn.ReLU())
        self.head = nn.Linear(h, self.k * (1 + 2 * d))

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(B, n_in) -> log weights (B, k), means (B, k, d), log deviations (B, k, d)."""
        h = self.l2(torch.cat([self.l1(x), x], dim=1))
        out = self.head(h)
        k, d = self.k, self.d
        logits, mu, log_s = out[:, :k], out[:, k:k + k * d], out[:, k + k * d:]
        return (torch.log_softmax(logits, dim=1), mu.view(-1, k, d),
                log_s.view(-1, k, d).clamp(-4.0, 3.0))


def mdn_nll(params: tuple[torch.Tensor, ...], y: torch.Tensor) -> torch.Tensor:
    """Mean negative log-likelihood of targets ``y`` (B, d)."""
    log_w, mu, log_s = params
    z = (y[:, None, :] - mu) / log_s.exp()
    log_n = (-0.5 * z ** 2 - log_s - 0.5 * math.log(2 * math.pi)).sum(-1)
    return -torch.logsumexp(log_w + log_n, dim=1).mean()


def mdn_mode(params: tuple[torch.Tensor, ...]) -> torch.Tensor:
    """(B, d): the mean of each sample's most probable component."""
    log_w, mu, _ = params
    return mu[torch.arange(mu.shape[0]), log_w.argmax(dim=1)]


class GTStateMLP(nn.Module):
    """The baseline (module docstring); works in standardised action units."""

    def __init__(self, cfg: GTStateConfig | None = None) -> None:
        super().__init__()
        self.cfg = cfg or GTStateConfig()
        f = self.cfg.features
        chain = CHAIN if self.cfg.steps == 3 else (tuple(range(len(ACTION_DIMS))),)
        self.chain = chain
        seen = [sum(len(c) for c in chain[:i]) for i in range(len(chain))]
        self.nets = nn.ModuleList([MDN(f + s, len(c), self.cfg)
                                   for s, c in zip(seen, chain, strict=True)])
        self.register_buffer("mean", torch.zeros(len(ACTION_DIMS)))
        self.register_buffer("std", torch.ones(len(ACTION_DIMS)))
        self.register_buffer("in_mean", torch.zeros(f))
        self.register_buffer("in_std", torch.ones(f))

    def standardised(self, x: torch.Tensor) -> torch.Tensor:
        """Features (B, F) in the training set's units (each feature's mean and deviation)."""
        return (x - self.in_mean) / self.in_std

    def nll(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """Summed NLL of the chain on features (B, F) and standardised actions (B, 10),
        each net given the true earlier parts (teacher forcing)."""
        loss, given = x.new_zeros(()), self.standardised(x)
        for net, idx in zip(self.nets, self.chain, strict=True):
            target = y[:, list(idx)]
            loss = loss + mdn_nll(net(given), target)
            given = torch.cat([given, target], dim=1)
        return loss

    @torch.no_grad()
    def act(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 10) actions in world units (:data:`ACTION_DIMS`), each net given the earlier
        nets' modes."""
        out = x.new_zeros(x.shape[0], len(ACTION_DIMS))
        given = self.standardised(x)
        for net, idx in zip(self.nets, self.chain, strict=True):
            part = mdn_mode(net(given))
            out[:, list(idx)] = part
            given = torch.cat([given, part], dim=1)
        return out * self.std + self.mean


MIN_ACTION_STD = 1e-3
"""Least deviation (m or rad) an action dimension is standardised by: a target that never
varies in training (block insertion's pick height) is then predicted in millimetres, not
in metres (a deviation of 1, which let a 0.03 error on a test scene put the cup 30 mm
above the block)."""


@dataclass(frozen=True)
class GTStateTrainConfig:
    """Optimisation of the baseline (Ravens: Adam lr 2e-4, batch 128)."""

    steps: int = 2000
    batch: int = 128
    lr: float = 2e-4

    def __post_init__(self) -> None:
        require(self.steps >= 1 and self.batch >= 1 and self.lr > 0,
                "steps and batch must be >= 1 and lr > 0")


def fit_gt_state(model: GTStateMLP, x: np.ndarray, y: np.ndarray, cfg: GTStateTrainConfig,
                 rng: np.random.Generator) -> list[float]:
    """Standardise features ``x`` (N, F) and actions ``y`` (N, 10) (world units) with their
    training means and deviations (kept in the model), train with minibatches drawn from
    ``rng``; the NLL of each step."""
    require(len(x) >= 1 and len(x) == len(y), "need as many feature rows as actions, >= 1")
    for m, s, v, least in ((model.mean, model.std, y, MIN_ACTION_STD),
                           (model.in_mean, model.in_std, x, None)):
        sd = v.std(axis=0)
        sd = np.maximum(sd, least) if least else np.where(sd > 1e-6, sd, 1.0)
        m.copy_(torch.from_numpy(v.mean(axis=0)).float())
        s.copy_(torch.from_numpy(sd).float())
    X = torch.from_numpy(np.asarray(x, np.float32))
    Y = torch.from_numpy(((y - model.mean.numpy()) / model.std.numpy()).astype(np.float32))
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    model.train()
    losses = []
    with torch.random.fork_rng():  # dropout draws from torch's RNG: seed it from ``rng``
        torch.manual_seed(int(rng.integers(2 ** 31)))
        for _ in range(cfg.steps):
            idx = torch.from_numpy(rng.integers(0, len(X), min(cfg.batch, len(X))))
            loss = model.nll(X[idx], Y[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses.append(loss.item())
    model.eval()
    return losses
