"""Training TransporterNet-SE(3) (:mod:`p2p_models.baselines.transporter`) from labelled actions.

A sample is one scene's heightmap image with a successful action (a block-insertion demo,
or a shelf attempt with reward 1: sparse reward, learned from the successes as Ravens'
agents learn from demonstrations). Each step takes one sample (Ravens' batch of one), moves
it by a random SE(2) transform with its action moved accordingly (the pick and place poses
turn and shift with the scene, and their labels are recomputed from the moved poses;
:mod:`p2p_models.baselines.transporter_labels`), and minimises

    CE(pick logits, pick label) + CE(place logits, place label)
    + Huber(z, roll, pitch at every cell within +-window and +-1 angle of the place label).

Adam with a cosine decay of the learning rate to 0 over the steps, from lr 1e-3. Ravens
uses a constant 1e-4 over 40k steps on a GPU; a 2-core CPU affords a few thousand steps,
and at a constant 1e-3 single-sample steps kept knocking the place logits off (measured:
the loss of the last step jumped from 0.05 to 9 after 1200 steps).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from p2p_data.config import require
from p2p_models.baselines.heightmap import HeightmapConfig
from p2p_models.baselines.transporter import TransporterSE3
from p2p_models.baselines.transporter_labels import (
    ANGLE_UNIT,
    Z_UNIT,
    ActionLabel,
    crop_at,
    label_of,
    se2_transform,
    warp_image,
)


@dataclass(frozen=True, eq=False)
class ActionSample:
    """A heightmap ``image`` (6, H, W) float32 and a successful action's gripper poses
    ``T_pick``, ``T_place`` (4, 4)."""

    image: np.ndarray
    T_pick: np.ndarray
    T_place: np.ndarray


@dataclass(frozen=True)
class TransporterTrainConfig:
    """Optimisation (module docstring); ``max_shift`` (m) bounds the augmentation's shift."""

    steps: int = 2000
    lr: float = 1e-3
    augment: bool = True
    max_shift: float = 0.05

    def __post_init__(self) -> None:
        require(self.steps >= 1 and self.lr > 0, "steps must be >= 1 and lr > 0")
        require(self.max_shift >= 0, "max_shift must be >= 0 m")


def augmented(s: ActionSample, hm: HeightmapConfig, cfg: TransporterTrainConfig,
              rng: np.random.Generator) -> ActionSample:
    """The sample moved by a random SE(2) transform (module docstring)."""
    T = se2_transform(hm, rng.uniform(-math.pi, math.pi),
                      rng.uniform(-cfg.max_shift, cfg.max_shift, 2))
    return ActionSample(warp_image(s.image, hm, T), T @ s.T_pick, T @ s.T_place)


def sample_label(s: ActionSample, model: TransporterSE3, hm: HeightmapConfig
                 ) -> ActionLabel | None:
    c = model.cfg
    return label_of(s.T_pick, s.T_place, s.image[3], hm, c.pick_rotations, c.rotations)


def _ce(logits: torch.Tensor, index: tuple[int, ...]) -> torch.Tensor:
    flat = int(np.ravel_multi_index(index, tuple(logits.shape)))
    return F.cross_entropy(logits.reshape(1, -1), torch.tensor([flat]))


def action_loss(model: TransporterSE3, image: np.ndarray, lab: ActionLabel, hm: HeightmapConfig
                ) -> tuple[torch.Tensor, dict[str, float]]:
    """The loss of one labelled image (module docstring) and its parts."""
    c = model.cfg
    x = torch.from_numpy(image)
    pick = _ce(model.pick_logits(x), (lab.pick_bin, *lab.pick_ij))
    crop = torch.from_numpy(crop_at(image, lab.pick_ij, c.crop_in))
    logits, key, query = model.transport(x, crop)
    place = _ce(logits, (lab.place_bin, *lab.place_ij))
    r = torch.tensor([(lab.place_bin + d) % c.rotations for d in (-1, 0, 1)])
    pred = model.regress(key, query, r, lab.place_ij, c.window)
    target = torch.tensor([(lab.z - float(model.place_z)) / Z_UNIT, lab.roll / ANGLE_UNIT,
                           lab.pitch / ANGLE_UNIT])
    reg = F.huber_loss(pred, target[:, None, None, None].expand_as(pred))
    parts = {"pick": pick.item(), "place": place.item(), "regress": reg.item()}
    return pick + place + reg, parts


def fit_transporter(model: TransporterSE3, samples: list[ActionSample], hm: HeightmapConfig,
                    cfg: TransporterTrainConfig, rng: np.random.Generator,
                    on_step: Callable[[int, float], None] | None = None) -> list[float]:
    """Set ``pick_depth`` and ``place_z`` (the medians of the samples' labels), then train
    (module docstring); each step's loss. Samples whose action leaves the map are refused."""
    labels = [sample_label(s, model, hm) for s in samples]
    require(all(lab is not None for lab in labels),
            f"{sum(lab is None for lab in labels)} of {len(samples)} actions fall outside the "
            f"heightmap bounds {hm.x_range}, {hm.y_range}")
    model.pick_depth.fill_(float(np.median([lab.pick_depth for lab in labels])))
    model.place_z.fill_(float(np.median([lab.z for lab in labels])))
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    decay = torch.optim.lr_scheduler.CosineAnnealingLR(opt, cfg.steps)
    model.train()
    losses = []
    for step in range(cfg.steps):
        s = samples[int(rng.integers(len(samples)))]
        lab = None
        if cfg.augment:
            moved = augmented(s, hm, cfg, rng)
            lab = sample_label(moved, model, hm)
            s = moved if lab is not None else s
        lab = lab or sample_label(s, model, hm)
        loss, _ = action_loss(model, s.image, lab, hm)
        opt.zero_grad()
        loss.backward()
        opt.step()
        decay.step()
        losses.append(loss.item())
        if on_step is not None:
            on_step(step, losses[-1])
    model.eval()
    return losses
