"""Benchmark: capture time per view for each renderer and resolution, as ratios in one run.

Builds one ``primitives`` scene per renderer from a fixed seed, then times capturing all views
at each resolution. Ratios are against TinyRenderer at the default capture resolution, measured
in the same run (this machine is noisy; compare ratios, not seconds across runs).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from p2p_data.config import require
from p2p_data.seeding import episode_rng, episode_seed
from p2p_data.sim.captures import CaptureConfig, capture
from p2p_data.sim.primitives import TabletopConfig, build_scene
from p2p_data.sim.world import SimConfig, SimEnv


@dataclass(frozen=True)
class RenderBenchConfig:
    """Resolutions (width, height), views per capture, renderers and repeats to time."""

    resolutions: tuple[tuple[int, int], ...] = ((80, 60), (160, 120), (320, 240))
    views: int = 24
    renderers: tuple[str, ...] = ("tiny", "egl")
    repeats: int = 2
    seed: int = 0

    def __post_init__(self) -> None:
        require(len(self.resolutions) >= 1, "need at least one resolution")
        require(self.views >= 1 and self.repeats >= 1, "views and repeats must be >= 1")
        require(all(r in ("tiny", "egl") for r in self.renderers),
                f"renderers must be 'tiny' or 'egl', got {self.renderers}")


@dataclass(frozen=True)
class RenderTiming:
    renderer: str
    width: int
    height: int
    ms_per_view: float
    settle_s: float


def _time_renderer(cfg: RenderBenchConfig, renderer: str) -> list[RenderTiming]:
    rng = episode_rng(episode_seed(cfg.seed, "primitives", "train", 0))
    with SimEnv(SimConfig(renderer=renderer)) as env:
        t0 = time.perf_counter()
        build_scene(env, rng, TabletopConfig())
        settle_s = time.perf_counter() - t0
        rows = []
        for width, height in cfg.resolutions:
            cap_cfg = CaptureConfig(n_views=cfg.views, width=width, height=height,
                                    elevations_deg=(45.0,))
            best = float("inf")
            for _ in range(cfg.repeats):
                t0 = time.perf_counter()
                capture(env, (0.0, 0.0, 0.05), cap_cfg)
                best = min(best, time.perf_counter() - t0)
            rows.append(RenderTiming(renderer, width, height, 1000 * best / cfg.views, settle_s))
    return rows


def run_render_bench(cfg: RenderBenchConfig) -> tuple[list[RenderTiming], list[str]]:
    """Timings for every available renderer, and a note for each one that was unavailable."""
    rows, notes = [], []
    for renderer in cfg.renderers:
        try:
            rows.extend(_time_renderer(cfg, renderer))
        except RuntimeError as exc:
            notes.append(f"{renderer}: not measured ({exc})")
    return rows, notes


def format_timings(rows: list[RenderTiming], reference: tuple[int, int] = (160, 120)) -> str:
    """A text table with each row's time as a ratio of TinyRenderer at ``reference``."""
    ref = next((r.ms_per_view for r in rows
                if r.renderer == "tiny" and (r.width, r.height) == reference), None)
    lines = [f"{'renderer':<9}{'resolution':>12}{'ms/view':>10}{'x tiny@ref':>12}{'settle s':>10}"]
    for r in rows:
        ratio = f"{r.ms_per_view / ref:.2f}" if ref else "n/a"
        lines.append(f"{r.renderer:<9}{f'{r.width}x{r.height}':>12}{r.ms_per_view:>10.2f}"
                     f"{ratio:>12}{r.settle_s:>10.2f}")
    return "\n".join(lines)
