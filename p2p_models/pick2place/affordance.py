"""The Pick2Place affordance model: object-kernel cross-correlation over perspective views.

As the paper's implementation details, with sizes chosen so that scoring 16 views x 72
object orientations stays cheap on a CPU:

* **View encoder** ``p``: 5 convolutions (kernel 3, ReLU) over the H x W perspective depth
  (depth relative to its median over valid pixels, in 0.1 m units, a validity channel and,
  with ``focal_px``, the x and y of each pixel's surface normal in the view's axes: a
  surface square to the insertion direction reads (0, 0), a 5 degree tilt 0.09, where the
  depth itself changes by 0.3 mm a pixel); the 2nd and 4th have stride 2, so scene features
  are (C, H/4, W/4).
* **Object encoder** ``q``: 4 3D convolutions over the (rotated) R^3 TSDF that reduce its
  depth axis (the view's z, :mod:`p2p_models.object.tsdf` index order) to 1 (strides 2, 2, 2 along
  depth, then a convolution spanning the remaining depth), then 4 2D convolutions, the 2nd
  and 4th with stride 2, producing ``M * C`` channels on a (R/4) x (R/4) grid: M kernels of C
  channels. With ``object_stride`` 2 the first 3D convolution also halves the two in-plane
  axes and the 2nd 2D convolution keeps its size (the same (R/4) x (R/4) kernels at about a
  quarter of the cost: 48^3 volumes, 86 M instead of 330 M multiply-adds each). Both
  encoders downsample by 4, so the kernel has the scene's scale where a voxel spans a pixel
  (:mod:`p2p_models.pick2place.candidates`, step 4).
* **Cross-correlation**: the scene features correlated with each orientation's M kernels
  (``conv2d``, "same" padding), giving M channels per (view, orientation) pair.
* **Decoder**: 2 convolutions to one channel, upsampled bilinearly x4 to H x W: the logits
  of the affordance map, one per pixel. A bilinear map's maximum lies within half a pixel of
  a grid node, and the nodes are 4 pixels apart (15 mm at block insertion's 0.42 m views,
  against the slot's 3 mm clearance), so with ``subpixel`` the last convolution gives 16
  channels instead, the logits of each grid cell's 4 x 4 pixels (rearranged by
  ``pixel_shuffle``, as sub-pixel convolution): the argmax can fall on any pixel. Its
  hidden layer has only M channels, so it uses a
  leaky ReLU (slope ``DECODER_SLOPE``): with a plain ReLU, one large step can turn all M
  negative everywhere, after which the map is constant and no gradient reaches any layer
  (seen in a 1-demo run: the map's logits all equal, the loss stuck at its initial value).

``scores(views, tsdfs)`` returns logits (V, O, H, W) for every pair of V views and O rotated
TSDFs, encoding each view once and each TSDF once. Training uses binary cross-entropy on the
labelled pixel (:func:`pixel_loss`), with other pixels of the same map as negatives.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from p2p_data.config import require

DECODER_SLOPE = 0.01
"""Negative slope of the decoder's hidden activation (module docstring)."""
SCALE = 4
"""Pixels per decoder grid cell along each image axis."""
SUBPIXELS = SCALE * SCALE
"""Logits per grid cell of a ``subpixel`` decoder."""


@dataclass(frozen=True)
class AffordanceConfig:
    """Channel counts; the TSDF resolution must be a multiple of 8."""

    view_channels: int = 16
    object_channels: int = 16
    kernels: int = 4
    tsdf_resolution: int = 32
    depth_unit: float = 0.1
    """Metres per input unit of the view's relative depth."""
    focal_px: float = 0.0
    """The views' focal length (px; square pixels, principal point centred). Non-zero: the
    view encoder also sees each pixel's surface normal (:func:`view_normals`); 0: depth
    only (checkpoints made before normals)."""

    subpixel: bool = False
    """The decoder gives every pixel its own logit (module docstring); False: bilinear
    upsampling of the decoder's grid (checkpoints made before)."""
    object_stride: int = 1
    """In-plane stride of the object encoder's first 3D convolution, 1 or 2 (module
    docstring); 1: checkpoints made before."""

    def __post_init__(self) -> None:
        require(self.tsdf_resolution % 8 == 0, "tsdf_resolution must be a multiple of 8")
        require(self.object_stride in (1, 2), f"object_stride must be 1 or 2, got "
                f"{self.object_stride}")
        require(self.view_channels >= 1 and self.kernels >= 1, "channels must be >= 1")
        require(self.focal_px >= 0, f"focal_px must be >= 0, got {self.focal_px}")

    @property
    def view_input_channels(self) -> int:
        """Input channels of the view encoder (:func:`view_inputs`)."""
        return 4 if self.focal_px else 2


def _conv(c_in: int, c_out: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride=stride, padding=1), nn.ReLU())


class ViewEncoder(nn.Module):
    """(V, 2, H, W) -> (V, C, H/4, W/4)."""

    def __init__(self, cfg: AffordanceConfig) -> None:
        super().__init__()
        c = cfg.view_channels
        self.net = nn.Sequential(_conv(cfg.view_input_channels, c), _conv(c, c, 2),
                                 _conv(c, c), _conv(c, c, 2), nn.Conv2d(c, c, 3, padding=1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


class ObjectEncoder(nn.Module):
    """(O, R, R, R) TSDFs (z, y, x) -> (O, M, C, R/4, R/4) correlation kernels."""

    def __init__(self, cfg: AffordanceConfig) -> None:
        super().__init__()
        c, r, s = cfg.object_channels, cfg.tsdf_resolution, cfg.object_stride
        self.cfg = cfg
        self.volume = nn.Sequential(
            nn.Conv3d(1, c, 3, stride=(2, s, s), padding=1), nn.ReLU(),
            nn.Conv3d(c, c, 3, stride=(2, 1, 1), padding=1), nn.ReLU(),
            nn.Conv3d(c, c, 3, stride=(2, 1, 1), padding=1), nn.ReLU(),
            nn.Conv3d(c, c, (r // 8, 3, 3), padding=(0, 1, 1)), nn.ReLU())
        m = cfg.kernels * cfg.view_channels
        self.plane = nn.Sequential(_conv(c, c), _conv(c, c, 3 - s), _conv(c, c),
                                   nn.Conv2d(c, m, 3, stride=2, padding=1))

    def forward(self, tsdf: torch.Tensor) -> torch.Tensor:
        x = self.volume(tsdf.unsqueeze(1)).squeeze(2)  # depth reduced to 1
        k = self.plane(x)
        o, _, h, w = k.shape
        return k.view(o, self.cfg.kernels, self.cfg.view_channels, h, w)


NORMAL_STEP = 2
"""Pixels either side of a pixel that its normal's central differences span."""


def view_normals(depth: torch.Tensor, focal_px: float, step: int = NORMAL_STEP
                 ) -> torch.Tensor:
    """(V, H, W) metric depth (0 = none) -> (V, 2, H, W): the x and y components, in the
    view's axes (x along u, y along v, z along the view), of the unit surface normal facing
    the camera, from central differences of the back-projected points ``step`` pixels either
    side; 0 where a neighbour sees nothing. A surface square to the view has (0, 0)."""
    h, w = depth.shape[-2:]
    ys = (torch.arange(h, dtype=depth.dtype) - (h - 1) / 2) / focal_px
    xs = (torch.arange(w, dtype=depth.dtype) - (w - 1) / 2) / focal_px
    pts = torch.stack([xs[None, None, :] * depth, ys[None, :, None] * depth, depth], dim=1)
    pad = nn.functional.pad(pts, (step, step, step, step), mode="replicate")
    du = pad[..., step:-step, 2 * step:] - pad[..., step:-step, :-2 * step]
    dv = pad[..., 2 * step:, step:-step] - pad[..., :-2 * step, step:-step]
    n = torch.cross(du, dv, dim=1)
    n = n * -torch.sign(n[:, 2:3] + 1e-12)  # facing the camera: z < 0
    n = n / n.norm(dim=1, keepdim=True).clamp_min(1e-12)
    valid = (depth > 0).float()
    vpad = nn.functional.pad(valid[:, None], (step, step, step, step))
    ok = (vpad[..., step:-step, 2 * step:] * vpad[..., step:-step, :-2 * step]
          * vpad[..., 2 * step:, step:-step] * vpad[..., :-2 * step, step:-step] * valid[:, None])
    return n[:, :2] * ok


def view_inputs(depth: torch.Tensor, unit: float, focal_px: float = 0.0) -> torch.Tensor:
    """(V, H, W) metric depth (0 = none) -> (V, C, H, W): validity and relative depth, and
    with ``focal_px`` the normal's x and y (:func:`view_normals`): C = 2 or 4."""
    valid = (depth > 0).float()
    med = torch.stack([d[d > 0].median() if (d > 0).any() else d.new_zeros(()) for d in depth])
    rel = (depth - med[:, None, None]) / unit * valid
    x = torch.stack([valid, rel], dim=1)
    return torch.cat([x, view_normals(depth, focal_px)], dim=1) if focal_px else x


class AffordanceModel(nn.Module):
    """Pick2Place's place model ``f_v`` (module docstring)."""

    def __init__(self, cfg: AffordanceConfig | None = None) -> None:
        super().__init__()
        self.cfg = cfg or AffordanceConfig()
        self.view = ViewEncoder(self.cfg)
        self.object = ObjectEncoder(self.cfg)
        m = self.cfg.kernels
        self.decoder = nn.Sequential(nn.Conv2d(m, m, 3, padding=1),
                                     nn.LeakyReLU(DECODER_SLOPE),
                                     nn.Conv2d(m, SUBPIXELS if self.cfg.subpixel else 1, 3,
                                               padding=1))

    def correlate(self, feats: torch.Tensor, kernels: torch.Tensor) -> torch.Tensor:
        """(V, C, h, w) scene features x (O, M, C, k, k) kernels -> (V, O, M, h, w)."""
        o, m, c, kh, kw = kernels.shape
        out = nn.functional.conv2d(feats, kernels.reshape(o * m, c, kh, kw),
                                   padding=(kh // 2, kw // 2))
        out = out[..., :feats.shape[-2], :feats.shape[-1]]
        return out.reshape(feats.shape[0], o, m, *out.shape[-2:]) / (c * kh * kw) ** 0.5

    def scores(self, depth: torch.Tensor, tsdfs: torch.Tensor | None = None,
               kernels: torch.Tensor | None = None, upsample: bool = True) -> torch.Tensor:
        """Logits (V, O, H, W) for V views (V, H, W) (m) and O rotated TSDFs (O, R, R, R),
        or their ``kernels`` (``self.object(tsdfs)``) when already encoded; without
        ``upsample``, the decoder's (V, O, H/4, W/4) grid: before the bilinear upsampling
        (whose values lie between them), or with ``subpixel`` each cell's best pixel; about
        the same maxima either way, 16 times cheaper to search."""
        v, h, w = depth.shape
        feats = self.view(view_inputs(depth, self.cfg.depth_unit, self.cfg.focal_px))
        corr = self.correlate(feats, kernels if kernels is not None else self.object(tsdfs))
        o, m = corr.shape[1], corr.shape[2]
        logits = self._decode(corr.reshape(v * o, m, *corr.shape[-2:]), (h, w), upsample)
        return logits.view(v, o, *logits.shape[-2:])

    def upsample(self, grid: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
        """(..., h, w) decoder grid (``scores(..., upsample=False)`` of a model without
        ``subpixel``) -> (..., H, W) (``size``): the map ``scores`` returns."""
        require(not self.cfg.subpixel, "a subpixel model's grid keeps a cell's best pixel "
                "only; take its map from scores(upsample=True)")
        lead = grid.shape[:-2]
        flat = grid.reshape(-1, 1, *grid.shape[-2:])
        up = nn.functional.interpolate(flat, size=size, mode="bilinear", align_corners=False)
        return up.reshape(*lead, *size)

    def _decode(self, corr: torch.Tensor, size: tuple[int, int], upsample: bool = True
                ) -> torch.Tensor:
        """(N, M, h, w) correlations -> (N, 1, H, W) logits (``size``), or (N, 1, h, w):
        each grid cell's highest (``subpixel``: over its 4 x 4 pixels)."""
        logits = self.decoder(corr)
        if not self.cfg.subpixel:
            return logits if not upsample else self.upsample(logits, size)
        if not upsample:
            return logits.amax(dim=1, keepdim=True)
        # the grid is ceil(H / 4) x ceil(W / 4) (two stride-2 convolutions): crop the rest
        return nn.functional.pixel_shuffle(logits, SCALE)[..., :size[0], :size[1]]

    def pair_scores(self, depth: torch.Tensor, tsdfs: torch.Tensor) -> torch.Tensor:
        """Logits (P, H, W) of P (view, TSDF) pairs: view ``depth[i]`` (P, H, W) (m) with
        ``tsdfs[i]`` (P, R, R, R) alone, not every view with every TSDF."""
        p, h, w = depth.shape
        if p == 0:
            return depth.new_zeros((0, h, w))
        feats = self.view(view_inputs(depth, self.cfg.depth_unit, self.cfg.focal_px))
        kernels = self.object(tsdfs)
        _, m, c, kh, kw = kernels.shape
        fh, fw = feats.shape[-2:]
        corr = nn.functional.conv2d(feats.reshape(1, p * c, fh, fw),
                                    kernels.reshape(p * m, c, kh, kw),
                                    padding=(kh // 2, kw // 2), groups=p)
        corr = corr[..., :fh, :fw].reshape(p, m, fh, fw) / (c * kh * kw) ** 0.5
        return self._decode(corr, (h, w))[:, 0]


def pixel_loss(logits: torch.Tensor, v: int, o: int, uv: tuple[int, int]) -> torch.Tensor:
    """Binary cross-entropy of the labelled pixel ``uv`` = (u, v) of map (view ``v``,
    orientation ``o``) as positive and every other pixel of that map as negative (the
    negatives weighted to count as much as the positive)."""
    m = logits[v, o]
    target = torch.zeros_like(m)
    target[uv[1], uv[0]] = 1.0
    weight = torch.full_like(m, 1.0 / (m.numel() - 1))
    weight[uv[1], uv[0]] = 1.0
    return nn.functional.binary_cross_entropy_with_logits(m, target, weight=weight,
                                                          reduction="sum") / 2
