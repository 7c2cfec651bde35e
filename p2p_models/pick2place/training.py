"""Training the affordance model from labelled maps: behaviour cloning and trial and error.

A :class:`MapSample` is one labelled map (:mod:`p2p_models.pick2place.labels`) with, for
demonstrations, negatives that the argmax over (view, orientation, pixel) must rank below it:

* ``neg_volumes``: the object as other grasps make it look in the same view, each more than
  ``NEG_DEG`` from the demonstrated orientation, and the demonstrated volume turned about
  the view's axis by ``ROLLS`` (degrees; a pinhole view turned about its axis is the same
  view, so these are exactly the orientations the view says do not fit);
* ``neg_depths``: views along other directions for the same grasp, likewise wrong.

Losses (binary cross-entropy throughout, as the paper):

* a demonstration: :func:`p2p_models.pick2place.affordance.pixel_loss` on its map (the labelled
pixel
  positive, the map's other pixels negative), plus for each negative map the cross-entropy
  of its highest logit and of its mean against 0;
* an attempt: the cross-entropy of the chosen pixel's logit against the attempt's reward,
  nothing else (a reward says nothing of the pixels not tried).

Augmentation (:func:`rolled_sample`): a demonstration is turned about its view's optical
axis by a random angle: the depth image about its centre, the volumes by the same rotation
about the view's z axis, the label pixel with them. For a pinhole camera with square pixels
and the principal point at the image centre (:meth:`p2p_data.camera.Intrinsics.from_fov`)
this is exactly the view of the scene turned about that axis, so the fixture's yaw, which
the few demonstrations sample sparsely, is covered in full.

:func:`train_affordance` draws samples uniformly from a buffer (a list that trial and error
keeps appending to) from an explicit Generator and steps Adam; :func:`fit_affordance` does so
until a held-out loss plateaus (:mod:`p2p_models.plateau`) and keeps the best weights.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
import torch
from torch import nn

from p2p_data.config import require
from p2p_models.object.conversion import tsdf_rotation
from p2p_models.object.tsdf import rotate_tsdf
from p2p_models.pick2place.affordance import AffordanceModel, pixel_loss
from p2p_models.pick2place.candidates import Candidates
from p2p_models.pick2place.data_parallel import batch_loss, current_world, mean_over_ranks
from p2p_models.pick2place.labels import PlaceLabel, orientation_error
from p2p_models.plateau import Plateau, PlateauConfig

NEG_DEG = 25.0
"""Orientation error (degrees) beyond which another grasp or view is a negative."""
ROLLS = (30.0, 60.0, 90.0, 120.0, 150.0, 180.0, 210.0, 240.0, 270.0, 300.0, 330.0)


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
    """(J, R, R, R), J >= 0"""
    neg_depths: torch.Tensor
    """(L, H, W), L >= 0"""


@dataclass(frozen=True)
class AffordanceTrainConfig:
    """Optimisation settings."""

    steps: int = 1500
    batch: int = 4
    lr: float = 3e-3
    weight_decay: float = 1e-5

    roll_augment: bool = True
    """Turn each demonstration by a random angle about its view axis (module docstring)."""

    def __post_init__(self) -> None:
        require(self.steps >= 0 and self.batch >= 1, "steps must be >= 0 and batch >= 1")
        require(self.lr > 0, f"lr must be > 0, got {self.lr}")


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


def demo_sample(c: Candidates, lab: PlaceLabel, T_goal_O: np.ndarray,
                rng: np.random.Generator, n_volumes: int = 2, n_rolls: int = 6,
                n_views: int = 1) -> MapSample:
    """A demonstration's label with its negatives (module docstring), drawn from ``rng``."""
    T_O0 = c.T_world_C @ c.tsdf.T_cam_O
    R0, Rg = T_O0[:3, :3], T_goal_O[:3, :3]
    bad_g = [k for k, g in enumerate(c.grasps)
             if orientation_error(lab.d, g.T_world_G[:3, :3], R0, Rg) > NEG_DEG]
    bad_v = [j for j, d in enumerate(c.directions)
             if orientation_error(d, lab.T_pick[:3, :3], R0, Rg) > NEG_DEG]
    g_idx = rng.permutation(bad_g)[:n_volumes].astype(int)
    v_idx = rng.permutation(bad_v)[:n_views].astype(int)
    rolls = _rolled(c, lab.T_pick, rng.choice(ROLLS, size=n_rolls, replace=False))
    return MapSample(_depth(lab.depth), lab.volume, lab.uv, 1.0, True,
                     torch.cat([c.grasp_volumes[g_idx], rolls]), _depth(c.depths[v_idx]))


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
    negs = (rotate_tsdf(s.neg_volumes, rot.expand(len(s.neg_volumes), 3, 3))
            if len(s.neg_volumes) else s.neg_volumes)
    return MapSample(depth, rotate_tsdf(s.volume, rot)[0], (u, v), s.reward, s.demo, negs,
                     roll_images(s.neg_depths, degrees))


def _augmented(s: MapSample, cfg: AffordanceTrainConfig, rng: np.random.Generator
               ) -> MapSample:
    if not (s.demo and cfg.roll_augment):
        return s
    return rolled_sample(s, float(rng.uniform(-180.0, 180.0))) or s


def _bce(x: torch.Tensor, target: float) -> torch.Tensor:
    return nn.functional.binary_cross_entropy_with_logits(x, torch.full_like(x, target))


def sample_loss(model: AffordanceModel, s: MapSample) -> torch.Tensor:
    """The loss of one sample (module docstring)."""
    vols = torch.cat([s.volume[None], s.neg_volumes])
    maps = model.scores(s.depth[None], vols)[0]
    if not s.demo:
        return _bce(maps[0, s.uv[1], s.uv[0]], s.reward)
    loss = pixel_loss(maps[None], 0, 0, s.uv)
    negs = [maps[1:]]
    if len(s.neg_depths):
        negs.append(model.scores(s.neg_depths, s.volume[None])[:, 0])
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
    step_loss = batch_loss(model, sample_loss, world)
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
def heldout_loss(model: AffordanceModel, samples: Sequence[MapSample]) -> float:
    """The mean :func:`sample_loss` over ``samples`` (no augmentation), in eval mode."""
    was = model.training
    model.eval()
    loss = float(np.mean([sample_loss(model, s).item() for s in samples]))
    model.train(was)
    return loss


def fit_affordance(model: AffordanceModel, train: Sequence[MapSample],
                   held_out: Sequence[MapSample], cfg: AffordanceTrainConfig,
                   plateau: PlateauConfig, rng: np.random.Generator,
                   on_step: Callable[[int, float], None] | None = None
                   ) -> tuple[list[float], Plateau]:
    """Train on ``train`` until the loss on ``held_out`` plateaus (:mod:`p2p_models.plateau`),
    at most ``plateau.max_steps`` steps, and restore the best weights; without held-out
    samples, ``plateau.max_steps`` steps. The train losses and the plateau's record."""
    watch = Plateau(plateau)
    steps = replace(cfg, steps=plateau.max_steps)

    def stop(taken: int) -> bool:
        return (bool(held_out) and watch.due(taken)
                and watch.update(taken, heldout_loss(model, held_out), model))

    if held_out:
        watch.update(0, heldout_loss(model, held_out), model)
    losses = train_affordance(model, train, steps, rng, on_step, stop)
    if held_out and watch.curve[-1][0] != len(losses):  # ended on max_steps: the last one
        watch.update(len(losses), heldout_loss(model, held_out), model)
    watch.restore(model)
    return losses, watch
