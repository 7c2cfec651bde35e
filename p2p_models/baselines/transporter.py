"""TransporterNet-SE(3) baseline (Ravens' 6DoF Transporter), on a top-down heightmap.

Networks (each a small U-Net, :class:`FCN`), over the 6-channel heightmap image (RGB and
height, :meth:`p2p_models.baselines.heightmap.Heightmap.image`):

* **Attention**: logits (K, H, W) over pick cells and K pick yaw bins; softmax cross-entropy
  against the demonstration's cell and bin.
* **Transport**: a key FCN over the whole map and a query FCN over a window around the
  pick, whose features are turned to each of R angles and cut to ``crop`` x ``crop``
  (:func:`rotation_grid`). The first F
  channels of query and key are cross-correlated into place logits (R, H, W) (softmax
  cross-entropy against the label), scaled by ``1 / sqrt(F * crop^2)``. The
  cross-correlation is computed by FFT.
* **z, roll and pitch**: three more groups of E channels of query and key, correlated channel
  by channel at a cell and angle, give three E-vectors, each read out by an MLP
  (32-relu-32-relu-1). These channels are centred (each channel's mean over the map or the
  crop subtracted) and the sums scaled by ``1 / crop``. Training uses a Huber loss at every
  cell within ``+-window`` cells and ``+-1`` angle of the label, as Ravens. Targets: the
  place height minus ``place_z`` (the demonstrations' median) in cm, roll and pitch in
  units of 0.05 rad (:mod:`p2p_models.baselines.transporter_labels`), so a 1 cm or 3 degree error is
  one unit.

Departures from Ravens, and why:

* the pick has a yaw: our gripper is a parallel-jaw gripper, not Ravens' suction cup, so
  attention predicts ``pick_rotations`` yaw bins (as output channels, not by rotating the
  input: one pass instead of K on a CPU) and the pick height is the surface's minus the
  demonstrations' median grasp depth (:mod:`p2p_models.baselines.transporter_labels`);
* the networks are small U-Nets (16-32-64 channels) instead of ResNet-43: a 2-core CPU must
  train them in minutes;
* the query's features are turned, not its input: one query pass instead of R;
* correlations by FFT instead of convolution with a 64 x 64 kernel: the same numbers, about
  100x fewer operations for a 320 x 160 map;
* heightmap gaps are filled (:mod:`p2p_models.baselines.heightmap`);
* regression targets are offset and scaled, and the regression channels centred (above):
  with Ravens' raw metres and sums the heads learned nothing but the targets' mean in 1000
  steps (the table, the same in every scene, dominated the sums), and the block then hit
  its fixture's rim.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from p2p_data.config import require

COLOUR_MEAN, COLOUR_STD, HEIGHT_UNIT = 0.5, 0.25, 0.05
"""Input normalisation: colour (c - mean) / std, height in units of 5 cm."""


@dataclass(frozen=True)
class TransporterConfig:
    """Sizes of the baseline (module docstring)."""

    rotations: int = 36
    pick_rotations: int = 18
    crop: int = 64
    channels: int = 16
    features: int = 3
    """F: channels of the place correlation (Ravens: 3)."""
    head_channels: int = 8
    """E: channels per regression head."""
    window: int = 7

    def __post_init__(self) -> None:
        require(self.rotations >= 1 and self.pick_rotations >= 1, "rotations must be >= 1")
        require(self.crop % 8 == 0 and self.crop >= 8, "crop must be a multiple of 8")
        require(self.channels >= 1 and self.features >= 1 and self.head_channels >= 1,
                "channel counts must be >= 1")
        require(self.window >= 0, "window must be >= 0")

    @property
    def out_channels(self) -> int:
        return self.features + 3 * self.head_channels

    @property
    def crop_in(self) -> int:
        """Side (cells) of the crop the query sees: wide enough to turn ``crop`` in."""
        return math.ceil(self.crop * math.sqrt(2) / 8) * 8


def _conv(c_in: int, c_out: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride=stride, padding=1), nn.ReLU())


class FCN(nn.Module):
    """(B, 6, H, W) -> (B, out, H, W), H and W multiples of 4: a 3-level U-Net (one
    convolution at full resolution on each side, two at 1/2 and 1/4)."""

    def __init__(self, out: int, c: int) -> None:
        super().__init__()
        self.e1 = _conv(6, c)
        self.e2 = nn.Sequential(_conv(c, 2 * c, 2), _conv(2 * c, 2 * c))
        self.e3 = nn.Sequential(_conv(2 * c, 4 * c, 2), _conv(4 * c, 4 * c))
        self.d2 = nn.Sequential(_conv(6 * c, 2 * c), _conv(2 * c, 2 * c))
        self.d1 = _conv(3 * c, c)
        self.head = nn.Conv2d(c, out, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        a = self.e1(normalise(x))
        b = self.e2(a)
        h = self.e3(b)
        h = self.d2(torch.cat([F.interpolate(h, size=b.shape[-2:], mode="bilinear"), b], 1))
        h = self.d1(torch.cat([F.interpolate(h, size=a.shape[-2:], mode="bilinear"), a], 1))
        return self.head(h)


def normalise(x: torch.Tensor) -> torch.Tensor:
    return torch.cat([(x[:, :3] - COLOUR_MEAN) / COLOUR_STD, x[:, 3:] / HEIGHT_UNIT], dim=1)


def correlate(key: torch.Tensor, query: torch.Tensor) -> torch.Tensor:
    """Cross-correlation by FFT: key (C, H, W), query (R, C, S, S) -> (R, H, W) with
    ``out[r, p] = sum_{c, o} query[r, c, o + S // 2] * key[c, p + o]`` (zero outside)."""
    _, H, W = key.shape
    S = query.shape[-1]
    size = (H + S, W + S)
    kp = F.pad(key, (S // 2, S - S // 2, S // 2, S - S // 2))
    fk = torch.fft.rfft2(kp, s=size)
    fq = torch.fft.rfft2(query, s=size)
    out = torch.fft.irfft2(torch.einsum("chw,rchw->rhw", fk, fq.conj()), s=size)
    return out[:, :H, :W]


def _mlp(e: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(e, 32), nn.ReLU(), nn.Linear(32, 32), nn.ReLU(),
                         nn.Linear(32, 1))


def rotation_grid(size_in: int, size: int, rotations: int) -> torch.Tensor:
    """(R, size, size, 2) ``grid_sample`` grid: output offset ``o`` (from index size // 2)
    samples the input (size_in square, centre size_in // 2) at offset ``Rz(-phi_r) o``, with
    ``phi_r = 2 pi r / R`` and rows as x, columns as y (:mod:`p2p_models.baselines.heightmap`)."""
    o = torch.arange(size, dtype=torch.float64) - size // 2
    oi, oj = torch.meshgrid(o, o, indexing="ij")
    grids = []
    for r in range(rotations):
        phi = 2 * math.pi * r / rotations
        c, s = math.cos(phi), math.sin(phi)
        si, sj = size_in // 2 + c * oi + s * oj, size_in // 2 - s * oi + c * oj
        grids.append(torch.stack([(2 * sj + 1) / size_in - 1, (2 * si + 1) / size_in - 1], -1))
    return torch.stack(grids).float()


class TransporterSE3(nn.Module):
    """The baseline's networks (module docstring). Training sets ``pick_depth`` (m, the
    grasp's depth below the surface) and ``place_z`` (m, world: the height the z head
    predicts offsets from)."""

    def __init__(self, cfg: TransporterConfig | None = None) -> None:
        super().__init__()
        self.cfg = cfg = cfg or TransporterConfig()
        self.attention = FCN(cfg.pick_rotations, cfg.channels)
        self.key = FCN(cfg.out_channels, cfg.channels)
        self.query = FCN(cfg.out_channels, cfg.channels)
        self.heads = nn.ModuleList([_mlp(cfg.head_channels) for _ in range(3)])
        self.register_buffer("pick_depth", torch.zeros(()))
        self.register_buffer("place_z", torch.zeros(()))
        self.register_buffer("grid", rotation_grid(cfg.crop_in, cfg.crop, cfg.rotations),
                             persistent=False)

    def pick_logits(self, image: torch.Tensor) -> torch.Tensor:
        """(6, H, W) -> (K, H, W) pick logits."""
        return self.attention(image[None])[0]

    def transport(self, image: torch.Tensor, crop: torch.Tensor
                  ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Map (6, H, W) and the crop around the pick (6, crop_in, crop_in) -> place logits
        (R, H, W), key features (C, H, W) and the crop's query features (C, crop_in,
        crop_in), unturned."""
        key = self.key(image[None])[0]
        q = self.query(crop[None])[0]
        f, S = self.cfg.features, self.cfg.crop
        logits = correlate(key[:f], self.turned(q[:f], torch.arange(self.cfg.rotations)))
        return logits / math.sqrt(f * S * S), key, q

    def turned(self, q: torch.Tensor, r: torch.Tensor) -> torch.Tensor:
        """Query features (C, crop_in, crop_in) turned to angles ``r`` (N,) -> (N, C, S, S)."""
        return F.grid_sample(q[None].expand(len(r), -1, -1, -1), self.grid[r],
                             mode="bilinear", padding_mode="zeros", align_corners=False)

    def regress(self, key: torch.Tensor, q: torch.Tensor, r: torch.Tensor, ij: tuple[int, int],
                window: int) -> torch.Tensor:
        """(3, len(r), 2w+1, 2w+1) z, roll, pitch (model units) at the cells within ``window``
        of ``ij`` and the angles ``r``; ``q`` the unturned query features."""
        cfg = self.cfg
        S, f, e, w = cfg.crop, cfg.features, cfg.head_channels, window
        heads_q = q[f:] - q[f:].mean((1, 2), keepdim=True)  # centred: the table drops out
        heads_k = key[f:] - key[f:].mean((1, 2), keepdim=True)
        query = self.turned(heads_q, r)
        pad = S // 2 + w
        kp = F.pad(heads_k, (pad, pad, pad, pad))
        i, j = ij[0] + pad - w - S // 2, ij[1] + pad - w - S // 2
        region = kp[:, i:i + S + 2 * w, j:j + S + 2 * w]
        out = []
        for h, head in enumerate(self.heads):
            ch = slice(h * e, (h + 1) * e)
            weight = query[:, ch].transpose(0, 1).reshape(e * len(r), 1, S, S)
            v = F.conv2d(region[ch][None], weight, groups=e)[0]
            v = v.view(e, len(r), 2 * w + 1, 2 * w + 1).permute(1, 2, 3, 0) / S
            out.append(head(v)[..., 0])
        return torch.stack(out)
