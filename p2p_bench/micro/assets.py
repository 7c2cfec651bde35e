"""Benchmark: time to make and to convex-decompose objects of each family, and cache hits.

For each family, makes ``n`` objects (procedural generation and the mesh pipeline), then
decomposes each with coacd into a fresh cache folder, then asks for the parts again (served
from the cache). Prints seconds per object for each stage, measured in one run.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

from p2p_data.assets.meshes import DecompositionConfig, convex_parts, prepare_mesh
from p2p_data.assets.object_sets import load_object, object_names
from p2p_data.config import require

FAMILIES = ("synthetic", "ycb-like")


@dataclass(frozen=True)
class AssetBenchConfig:
    """Objects per family, the families, and coacd's settings."""

    n: int = 50
    families: tuple[str, ...] = FAMILIES
    decomposition: DecompositionConfig = field(default_factory=DecompositionConfig)

    def __post_init__(self) -> None:
        require(self.n >= 1, f"n must be >= 1, got {self.n}")
        require(all(f in FAMILIES for f in self.families),
                f"families must be among {FAMILIES}, got {self.families}")


@dataclass(frozen=True)
class AssetTiming:
    family: str
    n: int
    make_s: float
    decompose_s: float
    cached_ms: float
    parts: float


def _time_family(cfg: AssetBenchConfig, family: str, cache: Path) -> AssetTiming:
    names = object_names(family, "train", n=cfg.n)
    t0 = time.perf_counter()
    meshes = [prepare_mesh(*_raw(family, name)).mesh for name in names]
    make = time.perf_counter() - t0
    t0 = time.perf_counter()
    counts = [len(convex_parts(m, cfg.decomposition, cache)[0])
              for m in tqdm(meshes, desc=f"coacd {family}", unit="obj")]
    decompose = time.perf_counter() - t0
    t0 = time.perf_counter()
    assert all(convex_parts(m, cfg.decomposition, cache)[1] for m in meshes)
    cached = time.perf_counter() - t0
    n = len(names)
    return AssetTiming(family, n, make / n, decompose / n, 1000 * cached / n, sum(counts) / n)


def _raw(family: str, name: str) -> tuple:
    mesh, scale = load_object(family, name)
    return mesh, name, scale


def run_asset_bench(cfg: AssetBenchConfig) -> list[AssetTiming]:
    with tempfile.TemporaryDirectory(prefix="p2p-assets-bench-") as cache:
        return [_time_family(cfg, f, Path(cache)) for f in cfg.families]


def format_asset_timings(rows: list[AssetTiming]) -> str:
    lines = [f"{'family':<11}{'n':>4}{'make s/obj':>12}{'coacd s/obj':>13}{'cached ms/obj':>15}"
             f"{'parts/obj':>11}"]
    for r in rows:
        lines.append(f"{r.family:<11}{r.n:>4}{r.make_s:>12.3f}{r.decompose_s:>13.2f}"
                     f"{r.cached_ms:>15.2f}{r.parts:>11.1f}")
    return "\n".join(lines)
