"""Benchmark: generation throughput at 1 and 2 workers, bytes per episode, loader throughput.

In one run, on fresh temporary stores:

* **generation**: the same dataset (``task``, ``n`` episodes, default capture resolution)
  made with 1 and with ``workers`` worker processes; episodes/s is wall time from start to the
  last commit, process start-up included;
* **size**: bytes on disk per episode, and per array group;
* **loading**: ``EpisodeDataset`` items/s through ``DataLoader(num_workers=loader_workers)``
  (from disk, and with the in-RAM compressed cache), against the raw rate: reading and
  decoding the same chunks with zarr in this process, one episode at a time. Every pass
  reads each episode ``epochs`` times; the fastest of ``repeats`` passes counts.

Ratios within one run are what to compare; seconds differ between machines.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import zarr
from torch.utils.data import DataLoader

from p2p_bench.micro.timing import best_of
from p2p_data.config import require
from p2p_data.generation.config import TASK_NAMES, GenConfig
from p2p_data.generation.generate import RunOptions, generate
from p2p_data.sim.world import resolve_renderer
from p2p_data.store.dataset import EpisodeDataset
from p2p_data.store.episodes import ZARR_DIR, committed_episodes, open_store
from p2p_data.store.inspection import store_info
from p2p_data.store.schema import decode_depth


@dataclass(frozen=True)
class PerfBenchConfig:
    """What to generate and how hard to load it."""

    task: str = "shelf"
    n: int = 24
    workers: int = 2
    loader_workers: int = 2
    epochs: int = 3
    repeats: int = 2
    seed: int = 0

    def __post_init__(self) -> None:
        require(self.task in TASK_NAMES, f"task must be one of {TASK_NAMES}")
        require(self.n >= 2 and self.workers >= 2, "need n >= 2 and workers >= 2")
        require(self.loader_workers >= 0 and self.epochs >= 1 and self.repeats >= 1,
                "loader_workers >= 0, epochs >= 1, repeats >= 1")


@dataclass(frozen=True)
class PerfResult:
    config: PerfBenchConfig
    gen_rate: dict[int, float]
    """Episodes/s by worker count."""
    bytes_per_episode: float
    group_bytes: dict[str, float]
    """Stored bytes per episode by array group (captures, object_view, ...)."""
    raw_rate: float
    loader_rate: float
    cached_rate: float


def _best_rate(items: int, run: Callable[[], None], repeats: int) -> float:
    return items / best_of(run, repeats)[0]


def _raw_pass(path: Path, indices: list[int], names: list[str], epochs: int) -> None:
    root = zarr.open_group(path / ZARR_DIR, mode="r")
    arrays = [(n, root[n]) for n in names]
    for _ in range(epochs):
        for i in indices:
            for name, arr in arrays:
                a = arr[i]
                if name.endswith("/depth"):
                    decode_depth(a)


def _loader_pass(ds: EpisodeDataset, workers: int, epochs: int) -> None:
    loader = DataLoader(ds, batch_size=None, shuffle=False, num_workers=workers,
                        persistent_workers=False)
    for _ in range(epochs):
        for _item in loader:
            pass


def _group_bytes(info: dict) -> dict[str, float]:
    groups: dict[str, float] = {}
    for name, a in info["arrays"].items():
        g = name.split("/")[0]
        groups[g] = groups.get(g, 0.0) + a["stored_bytes"] / max(info["episodes"], 1)
    return groups


def run_perf_bench(cfg: PerfBenchConfig, progress: bool = True) -> PerfResult:
    """Generate, measure and load as the module docstring says."""
    gen = GenConfig(task=cfg.task, n=cfg.n, seed=cfg.seed, renderer=resolve_renderer("auto"))
    rates = {}
    with tempfile.TemporaryDirectory(prefix="p2p-perf-") as tmp:
        for w in (1, cfg.workers):
            out = Path(tmp) / f"w{w}"
            s = generate(gen, RunOptions(out=out, workers=w, progress=progress))
            rates[w] = s.made / s.seconds
        info = store_info(out)
        store = open_store(out, mode="r")
        indices, names = sorted(committed_episodes(store)), [sp.name for sp in store.specs]
        items = len(indices) * cfg.epochs
        raw = _best_rate(items, lambda: _raw_pass(out, indices, names, cfg.epochs), cfg.repeats)
        loader = _best_rate(items, lambda: _loader_pass(EpisodeDataset(out), cfg.loader_workers,
                                                        cfg.epochs), cfg.repeats)
        cached = _best_rate(items, lambda: _loader_pass(EpisodeDataset(out, cache=True),
                                                        cfg.loader_workers, cfg.epochs),
                            cfg.repeats)
    return PerfResult(cfg, rates, info["bytes_per_episode"], _group_bytes(info), raw, loader,
                      cached)


def format_perf(r: PerfResult) -> str:
    """The figures, with the issue's targets beside them."""
    c = r.config
    one, many = r.gen_rate[1], r.gen_rate[c.workers]
    lines = [f"generation ({c.task}, {c.n} episodes, default resolution)",
             "  workers  episodes/s  speed-up",
             f"  1        {one:10.2f}  1.00",
             f"  {c.workers:<7}  {many:10.2f}  {many / one:.2f}   (target >= 1.7 at 2 workers)",
             f"size: {r.bytes_per_episode / 1024:.1f} KiB per episode on disk "
             f"(target <= 1024 KiB for shelf)"]
    lines += [f"  {g:<12} {b / 1024:8.1f} KiB" for g, b in r.group_bytes.items()]
    lines += [f"loading ({c.epochs} passes over the store, best of {c.repeats})",
              "  reader                                     items/s  vs raw",
              f"  raw zarr read + decode, 1 process       {r.raw_rate:10.1f}  1.00",
              f"  EpisodeDataset, DataLoader({c.loader_workers} workers)    {r.loader_rate:10.1f}"
              f"  {r.loader_rate / r.raw_rate:.2f}   (target >= 0.70)",
              f"  EpisodeDataset(cache=True), DataLoader   {r.cached_rate:10.1f}"
              f"  {r.cached_rate / r.raw_rate:.2f}"]
    return "\n".join(lines)
