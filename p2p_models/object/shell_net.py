"""The learned shell predictor: a small UNet from masked entry depth to the object's thickness.

Input (2, S, S): the mask and the entry depth relative to its median within the mask (in
:data:`p2p_models.object.shell_data.DEPTH_SCALE` units), cut to an S x S window around the mask.
Output: thickness along each pixel's ray (softplus, >= 0), so ``exit = entry + thickness``
inside the mask. Architecture: ``levels`` encoder stages of two 3x3 convolutions (batch norm,
ReLU) with max pooling, doubling ``width`` channels per stage, a mirrored decoder with skip
connections and bilinear upsampling, a 1x1 head. Loss: mean absolute thickness error over
masked pixels. Trained on synthetic shapes (``p2p-bench train-shell``), evaluated on
YCB-like shapes it never saw (``p2p-bench eval-shell``).

Checkpoints hold the weights, the network, training and data configs, the package version,
the training loss curve and the names of the training objects.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from p2p_data.camera import Intrinsics
from p2p_data.config import from_dict, require, to_dict
from p2p_data.version import package_version
from p2p_models.checkpoint_file import read_checkpoint
from p2p_models.object.shell_data import (
    DEPTH_SCALE,
    ShellDataConfig,
    ShellSamples,
    crop,
    crop_window,
    to_inputs,
    uncrop,
)


@dataclass(frozen=True)
class ShellNetConfig:
    """UNet size."""

    width: int = 8
    levels: int = 3

    def __post_init__(self) -> None:
        require(4 <= self.width <= 128 and 1 <= self.levels <= 5, "width in 4..128, levels 1..5")


@dataclass(frozen=True)
class ShellTrainConfig:
    """Optimisation settings."""

    steps: int = 2000
    batch: int = 8
    lr: float = 2e-3
    seed: int = 0
    net: ShellNetConfig = field(default_factory=ShellNetConfig)
    data: ShellDataConfig = field(default_factory=ShellDataConfig)

    def __post_init__(self) -> None:
        require(self.steps >= 1 and self.batch >= 1 and self.lr > 0, "steps, batch >= 1, lr > 0")


def _block(c_in: int, c_out: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, padding=1), nn.BatchNorm2d(c_out), nn.ReLU(),
                         nn.Conv2d(c_out, c_out, 3, padding=1), nn.BatchNorm2d(c_out), nn.ReLU())


class ShellUNet(nn.Module):
    """(B, 2, S, S) inputs -> (B, 1, S, S) thickness (>= 0, :data:`DEPTH_SCALE` units);
    S a multiple of ``2 ** levels``."""

    def __init__(self, cfg: ShellNetConfig) -> None:
        super().__init__()
        chans = [cfg.width * 2 ** i for i in range(cfg.levels + 1)]
        self.down = nn.ModuleList([_block(2, chans[0])] + [_block(chans[i], chans[i + 1])
                                                           for i in range(cfg.levels)])
        self.up = nn.ModuleList([_block(chans[i + 1] + chans[i], chans[i])
                                 for i in reversed(range(cfg.levels))])
        self.head = nn.Conv2d(chans[0], 1, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        skips = []
        for i, block in enumerate(self.down):
            x = block(x if i == 0 else nn.functional.max_pool2d(x, 2))
            skips.append(x)
        for block, skip in zip(self.up, reversed(skips[:-1]), strict=True):
            x = nn.functional.interpolate(x, size=skip.shape[-2:], mode="bilinear",
                                          align_corners=False)
            x = block(torch.cat([x, skip], dim=1))
        return nn.functional.softplus(self.head(x))


def _tensors(samples: ShellSamples) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    inputs = np.stack([to_inputs(e, m)[0] for e, m in zip(samples.entry, samples.mask,
                                                          strict=True)])
    thick = np.where(samples.mask, (samples.exit - samples.entry) / DEPTH_SCALE, 0.0)
    return (torch.from_numpy(inputs), torch.from_numpy(thick[:, None].astype(np.float32)),
            torch.from_numpy(samples.mask[:, None]))


def masked_l1(pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    m = mask.float()
    return (torch.abs(pred - target) * m).sum() / m.sum().clamp(min=1.0)


def train_shell(samples: ShellSamples, cfg: ShellTrainConfig, progress: bool = True
                ) -> tuple[ShellUNet, list[float]]:
    """Train a UNet on ``samples``; returns it (in eval mode) and the loss (m) per step."""
    rng = np.random.default_rng(cfg.seed)
    x, y, m = _tensors(samples)
    with torch.random.fork_rng():  # seeded weight init that leaves torch's global RNG alone
        torch.manual_seed(cfg.seed)
        net = ShellUNet(cfg.net)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, cfg.steps)
    losses = []
    net.train()
    for _ in tqdm(range(cfg.steps), desc="train-shell", unit="step", disable=not progress):
        idx = torch.from_numpy(rng.integers(len(x), size=min(cfg.batch, len(x))))
        xb, yb, mb = x[idx], y[idx], m[idx]
        if rng.random() < 0.5:  # mirror: a flipped image is a flipped shell
            xb, yb, mb = xb.flip(-1), yb.flip(-1), mb.flip(-1)
        loss = masked_l1(net(xb), yb, mb)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        losses.append(float(loss.detach()) * DEPTH_SCALE)
    return net.eval(), losses


def save_checkpoint(path: Path, net: ShellUNet, cfg: ShellTrainConfig, losses: list[float],
                    samples: ShellSamples, seconds: float) -> None:
    """Weights, configs, provenance and the loss curve, in one ``torch.save`` file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"kind": "p2p-shell-unet", "state_dict": net.state_dict(),
                "config": to_dict(cfg), "package_version": package_version(),
                "losses": losses, "train_objects": sorted(set(samples.names)),
                "train_samples": len(samples.names), "seconds": seconds,
                "train_mean_thickness": float(np.mean((samples.exit - samples.entry)[
                    samples.mask])),
                "created": time.strftime("%Y-%m-%dT%H:%M:%S")}, path)


def with_orientation(config: dict[str, Any]) -> dict[str, Any]:
    """A saved :class:`ShellTrainConfig` dict, ``uniform`` orientation filled in where it
    predates the option (every UNet trained before 2026-12-20)."""
    data = config.get("data", {})
    if "orientation" in data:
        return config
    return {**config, "data": {**data, "orientation": "uniform"}}


def load_checkpoint(path: Path) -> tuple[ShellUNet, ShellTrainConfig, dict[str, Any]]:
    """The network (eval mode), its training config and the whole checkpoint dict."""
    ckpt = read_checkpoint(path, "p2p-shell-unet", "shell", "; make one with p2p-bench "
                           "train-shell")
    cfg = from_dict(ShellTrainConfig, with_orientation(ckpt["config"]))
    net = ShellUNet(cfg.net)
    net.load_state_dict(ckpt["state_dict"])
    return net.eval(), cfg, ckpt


def check_framing(cfg: ShellTrainConfig, fill: float | None, where: str) -> None:
    """A :class:`p2p_data.errors.ConfigError` unless a UNet trained with ``cfg`` suits an
    object view framed to ``fill`` (None: unframed): unframed views need an unframed UNet,
    a framed one a UNet whose ``data.fill`` range holds it."""
    got = cfg.data.fill
    ok = got is None if fill is None else got is not None and got[0] <= fill <= got[1]
    trained = "unframed views" if got is None else f"views framed to {got[0]:.2f}-{got[1]:.2f}"
    wanted = "unframed" if fill is None else f"framed to {fill:.2f} of the image"
    hint = "" if fill is None else f" --fill {fill:g}"
    require(ok, f"{where} was trained on {trained}, but this task's object view is {wanted}; "
            f"train one for it: p2p-bench train-shell{hint}")


class LearnedShell:
    """A trained UNet as a :class:`p2p_models.object.shell.ShellPredictor`."""

    def __init__(self, net: ShellUNet, crop_size: int = 96,
                 config: ShellTrainConfig | None = None) -> None:
        self.net, self.crop, self.config = net.eval(), crop_size, config

    @classmethod
    def from_checkpoint(cls, path: Path) -> LearnedShell:
        net, cfg, _ = load_checkpoint(path)
        return cls(net, cfg.data.crop, cfg)

    def predict_exit(self, entry: np.ndarray, mask: np.ndarray, intr: Intrinsics
                     ) -> np.ndarray:
        """Exit depth (H, W) float32 m; equal to ``entry`` where the window misses the mask."""
        tl = crop_window(mask, self.crop)
        e, m = crop(entry, tl, self.crop), crop(mask, tl, self.crop)
        x, _ = to_inputs(e, m)
        with torch.no_grad():
            thick = self.net(torch.from_numpy(x)[None])[0, 0].numpy() * DEPTH_SCALE
        full = uncrop(np.where(m, thick, 0.0).astype(np.float32), tl, mask.shape)
        return np.where(mask, entry + full, 0.0).astype(np.float32)
