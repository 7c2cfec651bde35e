"""Training the affordance model from labelled maps: behaviour cloning and trial and error.

A :class:`MapSample` is one labelled map (:mod:`p2p_models.pick2place.labels`) with, for
demonstrations, negatives that the argmax over (view, orientation, pixel) must rank below it:

* ``neg_volumes``: the object as other grasps make it look in the same view, each more than
  ``NEG_DEG`` from the demonstrated orientation, and the demonstrated volume turned about
  the view's axis by ``ROLLS`` (degrees; a pinhole view turned about its axis is the same
  view, so these are exactly the orientations the view says do not fit);
* ``neg_depths``: views along other directions for the same grasp, likewise wrong, and
  the label's own view with the goal already taken (:func:`occupied_views`: the object
  composited in at its goal, sunk by up to half its extent), so that a place must have room
  for the object: without them a model trained on ID slots scored the flat L-shaped back
  of an OOD fixture's floor, never seen in training, above its slot (8 of the first 20 OOD
  test choices of the 100-demo ``fit-best.pt`` inserted 160-173 degrees off the slot
  normal; none with them).

Of each, some are near misses: rolls 10-20 degrees off (:data:`NEAR_ROLLS`) and views 5-12
degrees off the demonstrated direction (:data:`NEAR_VIEW_DEG`, rendered for the sample),
so that the model's best score sits at the right roll and direction to within what a steep
slot allows, and the direction refinement (:mod:`p2p_models.pick2place.refinement`) climbs
towards it.

Losses (binary cross-entropy throughout, as the paper):

* a demonstration: :func:`p2p_models.pick2place.affordance.pixel_loss` on its map (the labelled
  pixel positive, the map's other pixels negative), plus the cross-entropy of one softmax
  over every pixel of its map and of all its negative maps, the labelled pixel the target
  (the argmax over candidates, as a loss);
* an attempt: the cross-entropy of the chosen pixel's logit against the attempt's reward;
  with ``AffordanceTrainConfig.attempt_map`` = w > 0, plus w times the mean cross-entropy
  of every other pixel of its map against 0 (a reward says nothing certain of the pixels
  not tried, but most placements fail: without it the untried pixels, which the policy's
  argmax ranks, are trained by nothing). Measured on the shelf's trial stores with w = 1
  and 10 against 0: no better on the test episodes
  (``results/cpu/trials/shelf/attempt-map/README.md``), so it is off by default.

Augmentation (:func:`rolled_sample`): a demonstration is turned about its view's optical
axis by a random angle: the depth image about its centre, the volumes by the same rotation
about the view's z axis, the label pixel with them. For a pinhole camera with square pixels
and the principal point at the image centre (:meth:`p2p_data.camera.Intrinsics.from_fov`)
this is exactly the view of the scene turned about that axis, so the fixture's yaw, which
the few demonstrations sample sparsely, is covered in full.

:func:`train_affordance` draws samples uniformly from a buffer (a list that trial and error
keeps appending to) from an explicit Generator and steps Adam; :func:`fit_affordance` does so
until a held-out loss plateaus (:mod:`p2p_models.plateau`) and keeps the best weights.

Hard negatives (:func:`mine_negatives`): a decision takes the argmax over about 200 views x
72 picks x 19,200 pixels, so random negatives leave most of what competes untrained. Every
``mine_every`` steps each demonstration gets the (coarse view, pick) pairs of its episode
that the model then scores highest while their orientation is more than ``PAIR_DEG`` off
the goal (what the policy's argmax would take instead: a wrong view *and* a wrong pick
together, which per-axis mining never shows), and the wrong picks it scores highest in its
own view; the held-out loss is computed the same way, against the model's current hardest
competitors.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import partial

import numpy as np
import torch
from torch import nn

from p2p_data.config import require
from p2p_data.sim.gripper import insertion_rotation
from p2p_models.object.conversion import tsdf_rotation
from p2p_models.object.tsdf import rotate_tsdf
from p2p_models.pick2place.affordance import AffordanceModel, pixel_loss
from p2p_models.pick2place.candidates import Candidates
from p2p_models.pick2place.data_parallel import batch_loss, current_world, mean_over_ranks
from p2p_models.pick2place.labels import PlaceLabel, orientation_error
from p2p_models.plateau import Plateau, PlateauConfig
from p2p_models.scene.views import composite_points, ring_directions

NEG_DEG = 25.0
"""Orientation error (degrees) beyond which another grasp or view is a negative."""
ROLLS = (30.0, 60.0, 90.0, 120.0, 150.0, 180.0, 210.0, 240.0, 270.0, 300.0, 330.0)
NEAR_ROLLS = (-20.0, -15.0, -10.0, 10.0, 15.0, 20.0)
"""Near-miss rolls (degrees): a steep slot refuses the block turned 5 degrees, so the model
must rank a roll 10 degrees off below the right one."""
NEAR_VIEW_DEG = (5.0, 12.0)
"""Near-miss views: directions this many degrees off the demonstrated one (the refinement
needs the score to peak at the slot's normal)."""
PAIR_DEG = 5.0
"""Orientation error (degrees) beyond which a mined (view, pick) pair is a negative."""


@dataclass(frozen=True, eq=False)
class MapSample:
    """One labelled map (module docstring); tensors float32, depth in metres."""

    depth: torch.Tensor
    """(H, W)"""
    volume: torch.Tensor
    """(R, R, R)"""
    uv: tuple[int, int]
    reward: float
    demo: bool
    neg_volumes: torch.Tensor
    """(J, R, R, R), J >= 0: wrong orientations in this view"""
    neg_depths: torch.Tensor
    """(L, H, W), L >= 0: wrong views for this orientation"""
    pool: NegativePool | None = None
    """Where hard negatives are mined from (:func:`mine_negatives`); None: no mining."""
    mined_depths: torch.Tensor | None = None
    """(P, H, W): the views of the mined (view, orientation) pairs; None: none yet"""
    mined_volumes: torch.Tensor | None = None
    """(P, R, R, R): their orientations"""

    def __post_init__(self) -> None:
        if self.mined_depths is None:
            object.__setattr__(self, "mined_depths", self.depth.new_zeros((0, *self.depth.shape)))
            object.__setattr__(self, "mined_volumes",
                               self.volume.new_zeros((0, *self.volume.shape)))


@dataclass(frozen=True, eq=False)
class NegativePool:
    """A demonstration's candidates that are wrong for its label: every (coarse view, pick)
    pair of the episode whose placed orientation is more than ``PAIR_DEG`` off the goal's,
    and every pick more than ``PAIR_DEG`` off in the label's own view (tensors shared by the
    episode's samples)."""

    depths: torch.Tensor
    """(V, H, W) every coarse view of the episode"""
    volumes: torch.Tensor
    """(K, R, R, R) every pick's volume"""
    pair_ok: torch.Tensor
    """(V, K) bool: the (view, pick) pairs that are negatives"""
    volume_ok: torch.Tensor
    """(K,) bool: the picks that are negatives in the label's view"""


@dataclass(frozen=True)
class AffordanceTrainConfig:
    """Optimisation settings."""

    steps: int = 1500
    batch: int = 4
    lr: float = 3e-3
    weight_decay: float = 1e-5

    roll_augment: bool = True
    """Turn each demonstration by a random angle about its view axis (module docstring)."""
    mine_every: int = 100
    """Steps between hard-negative mining passes (:func:`mine_negatives`); 0: never."""
    attempt_map: float = 0.0
    """Weight of an attempt's untried pixels as negatives (module docstring); 0: the
    chosen pixel alone (every checkpoint before 2026-12-24)."""
    mine_samples: int = 24
    """Samples a mining pass mines at most, drawn at random (the others keep the negatives
    mined before): a pass scores every (view, pick) pair of each sample's episode, so
    mining all of 100 demos' 190 samples would cost more than the steps between passes."""

    def __post_init__(self) -> None:
        require(self.steps >= 0 and self.batch >= 1, "steps must be >= 0 and batch >= 1")
        require(self.lr > 0, f"lr must be > 0, got {self.lr}")
        require(self.mine_every >= 0, f"mine_every must be >= 0, got {self.mine_every}")
        require(self.attempt_map >= 0, f"attempt_map must be >= 0, got {self.attempt_map}")
        require(self.mine_samples >= 1, f"mine_samples must be >= 1, got {self.mine_samples}")


def _depth(a: np.ndarray) -> torch.Tensor:
    return torch.as_tensor(np.asarray(a, np.float32))


def _rolled(c: Candidates, T_pick: np.ndarray, degrees: np.ndarray) -> torch.Tensor:
    """(J, R, R, R): the volume as ``T_pick`` makes it look, turned about the view axis."""
    R_VO = tsdf_rotation(T_pick[:3, :3], c.T_world_C[:3, :3])
    t = np.radians(degrees)
    Rz = np.zeros((len(t), 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1] = np.cos(t), -np.sin(t), np.sin(t), np.cos(t)
    Rz[:, 2, 2] = 1.0
    return rotate_tsdf(torch.from_numpy(c.tsdf.values), torch.from_numpy(Rz @ R_VO).float())


def pair_errors(c: Candidates, R_world_O0: np.ndarray, R_goal: np.ndarray) -> np.ndarray:
    """(V, K) degrees between the goal orientation and the object placed along each of the
    candidates' directions with each pick (:func:`p2p_models.pick2place.labels.orientation_error`
    for every pair)."""
    ins = np.stack([insertion_rotation(d) for d in c.directions])  # (V, 3, 3)
    A = np.stack([g.T_world_G[:3, :3].T @ R_world_O0 for g in c.grasps])  # (K, 3, 3)
    tr = np.einsum("jab,kba->jk", R_goal.T @ ins, A)
    return np.degrees(np.arccos(np.clip((tr - 1) / 2, -1.0, 1.0)))


def demo_sample(c: Candidates, lab: PlaceLabel, T_goal_O: np.ndarray,
                rng: np.random.Generator, n_volumes: int = 2, n_rolls: int = 6,
                n_views: int = 3, n_near: int = 3, n_occupied: int = 0) -> MapSample:
    """A demonstration's label with its negatives (module docstring), drawn from ``rng``;
    ``n_near`` of the rolls and of the views are near misses (:data:`NEAR_ROLLS`,
    :data:`NEAR_VIEW_DEG`), and ``n_occupied`` more views are the label's own with its goal
    taken (:func:`occupied_views`; drawn last, so the others do not depend on it). Its pool
    holds the episode's wrong (view, pick) pairs for :func:`mine_negatives`."""
    T_O0 = c.T_world_C @ c.tsdf.T_cam_O
    R0, Rg = T_O0[:3, :3], T_goal_O[:3, :3]
    g_err = np.array([orientation_error(lab.d, g.T_world_G[:3, :3], R0, Rg) for g in c.grasps])
    v_err = np.array([orientation_error(d, lab.T_pick[:3, :3], R0, Rg) for d in c.directions])
    g_idx = rng.permutation(np.flatnonzero(g_err > NEG_DEG))[:n_volumes].astype(int)
    v_idx = rng.permutation(np.flatnonzero(v_err > NEG_DEG))[:n_views].astype(int)
    angles = np.concatenate([rng.choice(ROLLS, size=n_rolls - n_near, replace=False),
                             rng.choice(NEAR_ROLLS, size=n_near, replace=False)])
    rolls = _rolled(c, lab.T_pick, angles)
    near = [c.render(d)[1] for d in _near_directions(lab.d, n_near, rng)]
    views = np.concatenate([c.depths[v_idx], np.asarray(near).reshape(-1, *lab.depth.shape),
                            occupied_views(c, lab, T_goal_O, n_occupied, rng)])
    pool = NegativePool(_depth(c.depths), c.grasp_volumes,
                        torch.from_numpy(pair_errors(c, R0, Rg) > PAIR_DEG),
                        torch.from_numpy(g_err > PAIR_DEG))
    return MapSample(_depth(lab.depth), lab.volume, lab.uv, 1.0, True,
                     torch.cat([c.grasp_volumes[g_idx], rolls]), _depth(views), pool)


def occupied_views(c: Candidates, lab: PlaceLabel, T_goal_O: np.ndarray, n: int,
                   rng: np.random.Generator) -> np.ndarray:
    """(n, H, W): the label's view with its goal already taken: the object's inside
    voxels at the goal pose ``T_goal_O`` (its volume frame), sunk along the view's axis by
    a distance drawn from [0, half the object's extent along it], composited into the
    depth (:func:`p2p_models.scene.views.composite_points`). Sunk by half its extent a
    block fills a slot of half its height flush: the flat plate that a fixture's back shows.
    The same orientation at the same pixel must then score low: a place needs room for the
    object (a hole, not a plateau of its shape)."""
    if n == 0:
        return np.zeros((0, *lab.depth.shape), np.float32)
    d = lab.T_world_V[:3, 2]
    pts = c.tsdf.inside_points() @ T_goal_O[:3, :3].T + T_goal_O[:3, 3]
    along = pts @ d
    sinks = rng.uniform(0.0, 0.5 * float(along.max() - along.min()), size=n)
    return np.stack([composite_points(lab.depth, c.intrinsics, lab.T_world_V, pts + s * d)
                     for s in sinks]).astype(np.float32)


def _best_logits(model: AffordanceModel, depths: torch.Tensor, kernels: torch.Tensor,
                 chunk: int = 16) -> torch.Tensor:
    """(V, K): the highest logit of each (view, encoded volume) map where the view sees
    something, searched on the decoder's grid (:meth:`AffordanceModel.scores` without
    upsampling); ``kernels`` = ``model.object(volumes)``."""
    out = []
    for v0 in range(0, len(depths), chunk):
        d = depths[v0:v0 + chunk]
        s = model.scores(d, kernels=kernels, upsample=False)
        seen = nn.functional.adaptive_max_pool2d((d > 0).float()[:, None], s.shape[-2:]) > 0
        s = torch.where(seen, s, torch.full_like(s, -torch.inf))
        out.append(s.flatten(2).max(dim=2).values)
    return torch.cat(out)


def _top(best: torch.Tensor, ok: torch.Tensor, k: int) -> torch.Tensor:
    """Flat indices of the ``k`` highest entries of ``best`` where ``ok``."""
    masked = torch.where(ok, best, torch.full_like(best, -torch.inf)).flatten()
    return torch.topk(masked, min(k, int(ok.sum()))).indices


@torch.no_grad()
def mine_negatives(model: AffordanceModel, samples: list[MapSample], k_pairs: int = 4,
                   k_volumes: int = 4) -> None:
    """Give every sample with a pool the ``k_pairs`` (view, pick) pairs of its pool and the
    ``k_volumes`` picks in its own view that the model now scores highest among the wrong
    ones: what the policy's argmax over the episode's candidates would pick instead of the
    label. They replace those mined before; the drawn negatives stay. The pool's volumes
    are encoded and its best logits computed once per episode (its samples share the
    pool's tensors)."""
    was = model.training
    model.eval()
    pooled: dict[int, tuple[torch.Tensor, torch.Tensor]] = {}  # kernels, best logits
    for i, s in enumerate(samples):
        p = s.pool
        if p is None:
            continue
        key = id(p.depths)
        if key not in pooled:
            kernels = model.object(p.volumes)
            pooled[key] = kernels, _best_logits(model, p.depths, kernels)
        kernels, best = pooled[key]
        flat = _top(best, p.pair_ok, k_pairs)
        vi, ki = flat // p.volumes.shape[0], flat % p.volumes.shape[0]
        gi = _top(_best_logits(model, s.depth[None], kernels)[0], p.volume_ok, k_volumes)
        depths = torch.cat([p.depths[vi], s.depth[None].expand(len(gi), -1, -1)])
        samples[i] = replace(s, mined_depths=depths,
                             mined_volumes=torch.cat([p.volumes[ki], p.volumes[gi]]))
    model.train(was)


def _near_directions(d: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) directions :data:`NEAR_VIEW_DEG` off ``d``, at random angles about it."""
    out = []
    for _ in range(n):
        angle = rng.uniform(*NEAR_VIEW_DEG)
        ring = ring_directions(d, angle, 12)
        out.append(ring[int(rng.integers(len(ring)))])
    return np.asarray(out).reshape(n, 3)


def attempt_sample(lab: PlaceLabel) -> MapSample:
    """An attempt's label: its chosen pixel and reward only."""
    r = lab.volume.shape[-1]
    return MapSample(_depth(lab.depth), lab.volume, lab.uv, float(lab.reward), False,
                     torch.zeros((0, r, r, r)), torch.zeros((0, *lab.depth.shape)))


def _rz(degrees: float) -> np.ndarray:
    t = np.radians(degrees)
    return np.array([[np.cos(t), -np.sin(t), 0.0], [np.sin(t), np.cos(t), 0.0], [0, 0, 1.0]])


def roll_images(images: torch.Tensor, degrees: float) -> torch.Tensor:
    """(N, H, W) images turned by ``degrees`` about their centre, in the pixel frame (u
    right, v down): the content at offset (du, dv) moves to ``Rz (du, dv)``; nearest
    neighbour, 0 where nothing maps."""
    n, h, w = images.shape
    if n == 0:
        return images
    R = _rz(degrees)[:2, :2]
    cx, cy = (w - 1) / 2, (h - 1) / 2
    vv, uu = np.meshgrid(np.arange(h) - cy, np.arange(w) - cx, indexing="ij")
    src = np.stack([uu, vv], axis=-1) @ R  # R^-1 (u', v') for each output pixel
    grid = np.stack([src[..., 0] / cx, src[..., 1] / cy], axis=-1)
    g = torch.from_numpy(grid).float()[None].expand(n, -1, -1, -1)
    return nn.functional.grid_sample(images[:, None], g, mode="nearest", padding_mode="zeros",
                                     align_corners=True)[:, 0]


def rolled_sample(s: MapSample, degrees: float) -> MapSample | None:
    """``s`` turned about its view axis (module docstring); None when its label pixel leaves
    the image or lands where the turned view sees nothing."""
    h, w = s.depth.shape
    R = _rz(degrees)
    cx, cy = (w - 1) / 2, (h - 1) / 2
    du, dv = R[:2, :2] @ np.array([s.uv[0] - cx, s.uv[1] - cy])
    u, v = int(np.rint(cx + du)), int(np.rint(cy + dv))
    if not (0 <= u < w and 0 <= v < h):
        return None
    depth = roll_images(s.depth[None], degrees)[0]
    if depth[v, u] <= 0:
        return None
    rot = torch.from_numpy(R).float()

    def turned(vols: torch.Tensor) -> torch.Tensor:
        return rotate_tsdf(vols, rot.expand(len(vols), 3, 3)) if len(vols) else vols

    return MapSample(depth, rotate_tsdf(s.volume, rot)[0], (u, v), s.reward, s.demo,
                     turned(s.neg_volumes), roll_images(s.neg_depths, degrees), None,
                     roll_images(s.mined_depths, degrees), turned(s.mined_volumes))


def _augmented(s: MapSample, cfg: AffordanceTrainConfig, rng: np.random.Generator
               ) -> MapSample:
    if not (s.demo and cfg.roll_augment):
        return s
    return rolled_sample(s, float(rng.uniform(-180.0, 180.0))) or s


def _bce(x: torch.Tensor, target: float) -> torch.Tensor:
    return nn.functional.binary_cross_entropy_with_logits(x, torch.full_like(x, target))


def sample_loss(model: AffordanceModel, s: MapSample, attempt_map: float = 0.0
                ) -> torch.Tensor:
    """The loss of one sample (module docstring); ``attempt_map``: the weight of an
    attempt's other pixels as negatives."""
    vols = torch.cat([s.volume[None], s.neg_volumes])
    maps = model.scores(s.depth[None], vols)[0]
    if not s.demo:
        loss = _bce(maps[0, s.uv[1], s.uv[0]], s.reward)
        if attempt_map > 0:
            others = torch.ones_like(maps[0], dtype=torch.bool)
            others[s.uv[1], s.uv[0]] = False
            loss = loss + attempt_map * _bce(maps[0][others], 0.0)
        return loss
    loss = pixel_loss(maps[None], 0, 0, s.uv)
    negs = [maps[1:]]
    if len(s.neg_depths):
        negs.append(model.scores(s.neg_depths, s.volume[None])[:, 0])
    if len(s.mined_depths):
        negs.append(model.pair_scores(s.mined_depths, s.mined_volumes))
    joint = torch.cat([maps[:1], *negs]).flatten()
    label = torch.tensor(s.uv[1] * maps.shape[-1] + s.uv[0])
    return loss + nn.functional.cross_entropy(joint[None], label[None])


def train_affordance(model: AffordanceModel, buffer: Sequence[MapSample],
                     cfg: AffordanceTrainConfig, rng: np.random.Generator,
                     on_step: Callable[[int, float], None] | None = None,
                     stop: Callable[[int], bool] | None = None) -> list[float]:
    """Up to ``cfg.steps`` Adam steps on batches drawn uniformly from ``buffer``; the mean
    loss of each step (``on_step(step, loss)`` after each; ``stop(steps_taken)`` True ends
    training early). Under torchrun the batch is shared out among the processes
    (:mod:`p2p_models.pick2place.data_parallel`)."""
    require(len(buffer) > 0, "no training samples: the data gave no labelled placement")
    world = current_world()
    require(cfg.batch % world.size == 0, f"batch {cfg.batch} must be a multiple of the "
            f"{world.size} training processes")
    step_loss = batch_loss(model, partial(sample_loss, attempt_map=cfg.attempt_map), world)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    model.train()
    losses = []
    for step in range(cfg.steps):
        idx = rng.integers(0, len(buffer), cfg.batch)
        batch = [_augmented(buffer[int(i)], cfg, rng) for i in idx]  # every rank alike
        loss = step_loss(world.share(batch))
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(mean_over_ranks(loss.item(), world))
        if on_step is not None:
            on_step(step, losses[-1])
        if stop is not None and stop(step + 1):
            break
    model.eval()
    return losses


@torch.no_grad()
def heldout_loss(model: AffordanceModel, samples: Sequence[MapSample], mine: bool = True
                 ) -> float:
    """The mean :func:`sample_loss` over ``samples`` (no augmentation), in eval mode, with
    negatives mined for the model as it is (``mine``): how far the right placement stands
    above its hardest competitors, which is what the policy's argmax needs. An attempt
    counts its chosen pixel alone, whatever ``attempt_map`` trained it, so that runs with
    different weights compare."""
    was = model.training
    model.eval()
    held = list(samples)
    if mine:
        mine_negatives(model, held)
    loss = float(np.mean([sample_loss(model, s).item() for s in held]))
    model.train(was)
    # every rank must take the same plateau and refit decisions (or their collectives part)
    return mean_over_ranks(loss, current_world())


def mining(model: AffordanceModel, samples: list[MapSample], every: int,
           at_most: int | None = None, rng: np.random.Generator | None = None
           ) -> Callable[[int], bool]:
    """A ``stop`` hook for :func:`train_affordance` that mines ``samples``' negatives
    (:func:`mine_negatives`) every ``every`` steps (never with 0) and never stops; with
    ``at_most``, each pass mines that many samples drawn from ``rng`` (all when there are
    no more)."""
    require(at_most is None or rng is not None, "mining at_most samples needs an rng")

    def hook(taken: int) -> bool:
        if not (every and taken % every == 0):
            return False
        if at_most is None or len(samples) <= at_most:
            mine_negatives(model, samples)
            return False
        idx = np.sort(rng.choice(len(samples), at_most, replace=False))
        some = [samples[i] for i in idx]
        mine_negatives(model, some)
        for i, s in zip(idx, some, strict=True):
            samples[i] = s
        return False
    return hook


def fit_affordance(model: AffordanceModel, train: Sequence[MapSample],
                   held_out: Sequence[MapSample], cfg: AffordanceTrainConfig,
                   plateau: PlateauConfig, rng: np.random.Generator,
                   on_step: Callable[[int, float], None] | None = None,
                   mine_first: bool = False) -> tuple[list[float], Plateau]:
    """Train on ``train`` until the loss on ``held_out`` plateaus (:mod:`p2p_models.plateau`),
    at most ``plateau.max_steps`` steps, and restore the best weights; without held-out
    samples, ``plateau.max_steps`` steps. Negatives are mined every ``cfg.mine_every``
    steps, and with ``mine_first`` before the first (a model continued from a checkpoint
    has hard negatives to find at once). The train losses and the plateau's record."""
    watch = Plateau(plateau)
    steps = replace(cfg, steps=plateau.max_steps)
    train = list(train)
    mine = mining(model, train, cfg.mine_every, cfg.mine_samples,
                  np.random.default_rng(rng.integers(2**63)))

    def stop(taken: int) -> bool:
        mine(taken)
        return (bool(held_out) and watch.due(taken)
                and watch.update(taken, heldout_loss(model, held_out), model))

    if mine_first:
        mine(0)
    if held_out:
        watch.update(0, heldout_loss(model, held_out), model)
    losses = train_affordance(model, train, steps, rng, on_step, stop)
    if held_out and watch.curve[-1][0] != len(losses):  # ended on max_steps: the last one
        watch.update(len(losses), heldout_loss(model, held_out), model)
    watch.restore(model)
    return losses, watch
