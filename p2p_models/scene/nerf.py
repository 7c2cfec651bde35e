"""A depth-supervised NeRF (after DS-NeRF) in plain torch: CPU-capable, CUDA when present.

Scene box: the axis-aligned bounds of the captures' depth points nearer than ``depth_max``
(1st to 99th percentile, padded by ``pad`` m); points outside have no density.

Field: a multiresolution dense feature grid (``levels`` grids of ``features`` channels,
resolutions geometric from ``min_res`` to ``max_res``, trilinear via ``grid_sample``, the
concatenation fed to a 2-layer MLP of ``hidden`` units) giving density (softplus) and colour
(sigmoid, view-independent).

Training rays: random pixels of the captures (downsampled by ``downsample``) with a valid
depth ``D``. Samples per ray: ``n_uniform`` stratified over the ray's span in the box plus
``n_guided`` from N(D, ``sigma``) (depth-guided sampling). Loss: colour MSE, plus the depth
terms of DS-NeRF in a simple form: |E[t] - D| / sigma, the weighted spread
sum_i w_i (t_i - D)^2 / sigma^2, and (1 - opacity)^2.

Rendering a new view: ``n_coarse`` uniform samples, then ``n_fine`` importance samples from
their weights, no gradient; depth is the median of the ray's weight distribution (where
the accumulated weight reaches half of it), 0 where the opacity stays under 0.5.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from p2p_data.camera import Intrinsics
from p2p_data.config import require
from p2p_data.sim.captures import CaptureSet
from p2p_models.scene.representation import resized


@dataclass(frozen=True)
class NeRFConfig:
    """Field size, sampling, optimisation budget."""

    levels: int = 6
    features: int = 2
    min_res: int = 16
    max_res: int = 128
    hidden: int = 32
    downsample: int = 2
    n_uniform: int = 32
    n_guided: int = 16
    sigma: float = 0.01
    depth_max: float = 2.0
    pad: float = 0.05
    batch: int = 1024
    lr: float = 1e-2
    steps: int = 3000
    seconds: float = 240.0
    """Fitting stops at ``steps`` or after this many seconds, whichever comes first."""
    n_coarse: int = 64
    n_fine: int = 64
    seed: int = 0

    def __post_init__(self) -> None:
        require(1 <= self.levels <= 12 and 4 <= self.min_res <= self.max_res <= 512,
                "levels in 1..12, 4 <= min_res <= max_res <= 512")
        require(self.steps >= 1 and self.seconds > 0 and self.batch >= 1, "budget must be > 0")


def _device() -> torch.device:
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


class GridField(nn.Module):
    """Density and colour of points (N, 3) in the box [lo, hi] (m)."""

    def __init__(self, cfg: NeRFConfig, lo: torch.Tensor, hi: torch.Tensor) -> None:
        super().__init__()
        self.register_buffer("lo", lo)
        self.register_buffer("hi", hi)
        growth = (cfg.max_res / cfg.min_res) ** (1 / max(cfg.levels - 1, 1))
        self.grids = nn.ParameterList([
            nn.Parameter(1e-2 * torch.randn(1, cfg.features, *(3 * [int(cfg.min_res *
                                                                         growth ** i)])))
            for i in range(cfg.levels)])
        self.mlp = nn.Sequential(nn.Linear(cfg.levels * cfg.features, cfg.hidden), nn.ReLU(),
                                 nn.Linear(cfg.hidden, cfg.hidden), nn.ReLU(),
                                 nn.Linear(cfg.hidden, 4))

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        u = 2 * (x - self.lo) / (self.hi - self.lo) - 1  # [-1, 1] inside the box
        inside = (u.abs() <= 1).all(dim=-1)
        g = u.view(1, -1, 1, 1, 3)
        feats = torch.cat([nn.functional.grid_sample(grid, g, align_corners=True)
                           .view(grid.shape[1], -1).t() for grid in self.grids], dim=1)
        out = self.mlp(feats)
        sigma = nn.functional.softplus(out[:, 0] - 1.0) * 100.0 * inside
        return sigma, torch.sigmoid(out[:, 1:])


def _rays(intr: Intrinsics, T: np.ndarray, v: np.ndarray, u: np.ndarray
          ) -> tuple[np.ndarray, np.ndarray]:
    """Origins and directions (unit z in the camera: a ray parameter is a z-depth)."""
    d_cam = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones(len(u))], 1)
    return np.broadcast_to(T[:3, 3], d_cam.shape).copy(), d_cam @ T[:3, :3].T


def _box_span(o: torch.Tensor, d: torch.Tensor, lo: torch.Tensor, hi: torch.Tensor,
              near: float, far: float) -> tuple[torch.Tensor, torch.Tensor]:
    inv = 1.0 / torch.where(d.abs() < 1e-9, torch.full_like(d, 1e-9), d)
    t0, t1 = (lo - o) * inv, (hi - o) * inv
    t_near = torch.minimum(t0, t1).amax(dim=1).clamp(min=near)
    t_far = torch.maximum(t0, t1).amin(dim=1).clamp(max=far)
    return t_near, torch.maximum(t_far, t_near + 1e-3)


def _render(field: GridField, o: torch.Tensor, d: torch.Tensor, t: torch.Tensor
            ) -> tuple[torch.Tensor, torch.Tensor]:
    """Weights (R, S) and colours (R, 3) along rays at sorted ray parameters ``t`` (R, S)."""
    pts = o[:, None] + t[..., None] * d[:, None]
    sigma, rgb = field(pts.reshape(-1, 3))
    sigma, rgb = sigma.view(t.shape), rgb.view(*t.shape, 3)
    step = d.norm(dim=1, keepdim=True)
    delta = torch.cat([t[:, 1:] - t[:, :-1], torch.full_like(t[:, :1], 1e3)], 1) * step
    alpha = 1 - torch.exp(-sigma * delta)
    trans = torch.cumprod(torch.cat([torch.ones_like(alpha[:, :1]), 1 - alpha + 1e-10], 1),
                          1)[:, :-1]
    w = alpha * trans
    return w, (w[..., None] * rgb).sum(1)


class NeRFScene:
    """The DS-NeRF backend (module docstring)."""

    def __init__(self, config: NeRFConfig | None = None, progress: bool | None = None
                 ) -> None:
        """``progress``: a step bar with the rate and loss while fitting (None: only on a
        terminal)."""
        self.config = config or NeRFConfig()
        self.progress = None if progress is None else not progress  # tqdm's disable
        self.field: GridField | None = None
        self.near, self.far = 0.05, 5.0
        self.history: list[float] = []
        self.fit_seconds = 0.0

    def _training_rays(self, caps: CaptureSet) -> tuple[np.ndarray, ...]:
        c = self.config
        intr = resized(caps.intrinsics, caps.intrinsics.height // c.downsample,
                       caps.intrinsics.width // c.downsample)
        origins, dirs, depth, rgb = [], [], [], []
        for img, dep, T in zip(caps.rgb, caps.depth, caps.T_world_cam, strict=True):
            dep = dep[c.downsample // 2::c.downsample, c.downsample // 2::c.downsample]
            img = img[c.downsample // 2::c.downsample, c.downsample // 2::c.downsample]
            v, u = np.nonzero((dep > 0) & (dep < c.depth_max))
            o, dd = _rays(intr, T, v.astype(float), u.astype(float))
            origins.append(o)
            dirs.append(dd)
            depth.append(dep[v, u])
            rgb.append(img[v, u] / 255.0)
        return tuple(np.concatenate(a) for a in (origins, dirs, depth, rgb))

    def fit(self, captures: CaptureSet) -> None:
        c, dev = self.config, _device()
        start = time.perf_counter()
        self.near, self.far = captures.near, captures.far
        o, d, depth, rgb = (torch.as_tensor(a, dtype=torch.float32, device=dev)
                            for a in self._training_rays(captures))
        pts = (o + depth[:, None] * d).cpu().numpy()
        lo = torch.as_tensor(np.percentile(pts, 1, axis=0) - c.pad, dtype=torch.float32)
        hi = torch.as_tensor(np.percentile(pts, 99, axis=0) + c.pad, dtype=torch.float32)
        gen = torch.Generator(device="cpu").manual_seed(c.seed)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(c.seed)
            field = GridField(c, lo, hi).to(dev)
        opt = torch.optim.Adam(field.parameters(), lr=c.lr)
        bar = tqdm(total=c.steps, desc="NeRF fit", unit="step", disable=self.progress)
        for _ in range(c.steps):
            idx = torch.randint(len(o), (c.batch,), generator=gen).to(dev)
            loss = self._loss(field, o[idx], d[idx], depth[idx], rgb[idx], gen)
            opt.zero_grad()
            loss.backward()
            opt.step()
            self.history.append(float(loss.detach()))
            bar.update()
            if bar.n % 20 == 0:
                bar.set_postfix(loss=f"{self.history[-1]:.4f}")
            if time.perf_counter() - start > c.seconds:
                break
        bar.close()
        self.field = field.eval()
        self.fit_seconds = time.perf_counter() - start

    def _loss(self, field: GridField, o: torch.Tensor, d: torch.Tensor, D: torch.Tensor,
              rgb: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        c = self.config
        t0, t1 = _box_span(o, d, field.lo, field.hi, self.near, self.far)
        u = (torch.arange(c.n_uniform, device=o.device) + torch.rand(
            len(o), c.n_uniform, generator=gen).to(o.device)) / c.n_uniform
        t_uni = t0[:, None] + (t1 - t0)[:, None] * u
        t_gui = D[:, None] + c.sigma * torch.randn(len(o), c.n_guided, generator=gen
                                                   ).to(o.device)
        t = torch.sort(torch.cat([t_uni, t_gui.clamp(min=self.near)], 1), dim=1).values
        w, col = _render(field, o, d, t)
        acc = w.sum(1)
        exp_depth = (w * t).sum(1) / acc.clamp(min=1e-6)
        spread = (w * (t - D[:, None]) ** 2).sum(1) / c.sigma ** 2
        return (((col - rgb) ** 2).sum(1).mean() + (exp_depth - D).abs().mean() / c.sigma
                + 0.1 * spread.mean() + ((1 - acc) ** 2).mean())

    @torch.no_grad()
    def render_depth(self, intr: Intrinsics, T_world_cam: np.ndarray,
                     height: int | None = None, width: int | None = None) -> np.ndarray:
        if self.field is None:
            raise RuntimeError("NeRFScene.render_depth before fit(captures)")
        intr = resized(intr, height, width)
        v, u = np.mgrid[0:intr.height, 0:intr.width].reshape(2, -1).astype(float)
        o_np, d_np = _rays(intr, np.asarray(T_world_cam, float), v, u)
        dev = next(self.field.parameters()).device
        out = []
        for s in range(0, len(u), 4096):
            o = torch.as_tensor(o_np[s:s + 4096], dtype=torch.float32, device=dev)
            d = torch.as_tensor(d_np[s:s + 4096], dtype=torch.float32, device=dev)
            out.append(self._median_depth(o, d).cpu().numpy())
        return np.concatenate(out).reshape(intr.height, intr.width).astype(np.float32)

    def _median_depth(self, o: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
        c, field = self.config, self.field
        t0, t1 = _box_span(o, d, field.lo, field.hi, self.near, self.far)
        grid = (torch.arange(c.n_coarse, device=o.device) + 0.5) / c.n_coarse
        t = t0[:, None] + (t1 - t0)[:, None] * grid
        w, _ = _render(field, o, d, t)
        pdf = w[:, :-1] + 1e-5
        cdf = torch.cumsum(pdf / pdf.sum(1, keepdim=True), 1)
        q = (torch.arange(c.n_fine, device=o.device) + 0.5) / c.n_fine
        idx = torch.searchsorted(cdf, q.expand(len(o), -1).contiguous()).clamp(max=c.n_coarse - 2)
        lo_t, hi_t = torch.gather(t, 1, idx), torch.gather(t, 1, idx + 1)
        t_all = torch.sort(torch.cat([t, 0.5 * (lo_t + hi_t)], 1), dim=1).values
        w, _ = _render(field, o, d, t_all)
        acc = w.sum(1)
        half = torch.searchsorted(torch.cumsum(w, 1), (0.5 * acc)[:, None]).clamp(
            max=t_all.shape[1] - 1)
        depth = torch.gather(t_all, 1, half)[:, 0]
        return torch.where(acc > 0.5, depth, torch.zeros_like(depth))
