"""Dataset generation: episodes made in parallel, written shard by shard, resumable.

Work is split into units of a few consecutive episodes, never across a shard boundary. Worker
processes (``spawn``ed, each with its own simulator per episode) make the units' episodes;
the main process alone writes: once all of a shard's episodes are back, it writes the shard
whole and commits it (:mod:`p2p_data.store.episodes`). Episode i is a pure function of the config
and
i (:mod:`p2p_data.generation.episode`), so the worker count, the order in which units finish, and
interruptions never change the arrays. ``resume`` regenerates every shard without a valid
commit marker and keeps the rest. With ``scheduler``, the shards are made and written on a
Dask cluster instead (:mod:`p2p_data.generation.cluster`). A run holds the store's writer lock
(:mod:`p2p_data.store.locks`), so a second local run on the same store is refused at once. ``out``
may be an fsspec URL (an object store): there the store is created in place and no lock is
taken (one writer is then the user's to ensure).
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import shutil
import signal
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from p2p_data.config import require, to_dict
from p2p_data.errors import UserError
from p2p_data.generation.cluster import generate_on_cluster
from p2p_data.generation.config import GenConfig, config_hash, store_attributes
from p2p_data.generation.episode import EXPLORER, AttemptSource, EpisodeRecord, make_unit
from p2p_data.store.commits import remove_temporaries
from p2p_data.store.episodes import (
    Store,
    committed_shards,
    create_store,
    disk_bytes,
    is_store,
    open_store,
    remove_store,
    write_shard,
)
from p2p_data.store.location import Location, is_url
from p2p_data.store.locks import writer_lock
from p2p_data.version import package_version

BAR_FORMAT = "{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}, {rate_noinv_fmt}]"
"""tqdm's bar with the rate always in episodes per second (never inverted to s/ep)."""


def default_workers() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@dataclass(frozen=True)
class RunOptions:
    """How a run is carried out; none of it changes the data."""

    out: Path | str
    """A folder, or an fsspec URL (``s3://bucket/prefix``; :mod:`p2p_data.store.location`)."""
    workers: int = 1
    resume: bool = False
    """Keep committed shards of an existing store made with the same config; make the rest."""
    overwrite: bool = False
    """Delete an existing store at ``out`` first."""
    progress: bool = True
    scheduler: str | None = None
    """Address of a Dask scheduler: make the shards there (:mod:`p2p_data.generation.cluster`);
    ``workers`` is then unused."""

    def __post_init__(self) -> None:
        require(self.workers >= 1, f"workers must be >= 1, got {self.workers}")
        require(not (self.resume and self.overwrite), "--resume and --overwrite exclude each "
                "other: resume keeps the existing episodes, overwrite deletes them")
        if not is_url(self.out):  # a URL stays text: Path would fold its "//"
            object.__setattr__(self, "out", Path(self.out))


@dataclass(frozen=True)
class GenSummary:
    """What a run did: episodes made now, committed in all, bytes on disk, wall time (s)."""

    out: Path
    made: int
    committed: int
    total: int
    bytes_on_disk: int
    seconds: float


def _config_differences(old: dict, new: dict, prefix: str = "") -> list[str]:
    diffs = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key), new.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            diffs += _config_differences(a, b, f"{prefix}{key}.")
        elif a != b:
            diffs.append(f"{prefix}{key}: {a!r} -> {b!r}")
    return diffs


def _resume(cfg: GenConfig, out: Path | str, attempts_by: str) -> Store:
    store = open_store(out)
    made_by = store.attrs.get("attempts_by", EXPLORER)
    if made_by != attempts_by:
        raise UserError(f"{out} holds attempts by {made_by}, not {attempts_by}; resume it "
                        f"with the same source, or choose another --out")
    if store.attrs["config_sha256"] != config_hash(cfg):
        diffs = _config_differences(store.attrs["config"], to_dict(cfg))
        raise UserError(f"{out} was made with another config ({'; '.join(diffs)}); pass "
                        f"--overwrite to replace it, or choose another --out")
    if store.attrs["package_version"] != package_version():
        raise UserError(f"{out} was made by pick2place {store.attrs['package_version']}, this "
                        f"is {package_version()}; resuming could mix episodes of two versions. "
                        f"Pass --overwrite to regenerate it")
    remove_temporaries(out)
    return store


def prepare_store(cfg: GenConfig, opts: RunOptions, attempts_by: str = EXPLORER) -> Store:
    """The store to write into: a new one, the one to resume, or a replaced one;
    ``attempts_by``: what chooses its attempts (:class:`AttemptSource`)."""
    out = opts.out
    if is_store(out):
        if opts.resume:
            return _resume(cfg, out, attempts_by)
        if not opts.overwrite:
            store = open_store(out)
            done = sum(len(m["episodes"]) for m in committed_shards(store).values())
            raise UserError(f"{out} already holds a store ({done} of {store.layout.n} episodes "
                            f"committed); pass --resume to finish it, --overwrite to replace "
                            f"it, or choose another --out")
        remove_store(out)
    elif not Location.of(out).is_empty_or_missing():
        raise UserError(f"{out} exists and is not a pick2place store; refusing to write into "
                        f"or delete it (choose another --out)")
    attrs = {**store_attributes(cfg), "attempts_by": attempts_by}
    if is_url(out):
        # an object store has no rename: made in place
        return create_store(out, cfg.layout(), attrs)
    return _create_atomically(Path(out), cfg, attrs)


def _create_atomically(out: Path, cfg: GenConfig, attrs: dict) -> Store:
    """A new empty store at ``out``, made beside it and renamed into place, so a run killed
    while creating it leaves no half-made store (the caller holds the writer lock, so a
    leftover of such a run is removed)."""
    tmp = out.absolute().parent / f".{out.name}.creating"
    if tmp.exists():
        shutil.rmtree(tmp)
    create_store(tmp, cfg.layout(), attrs)
    os.replace(tmp, out)  # onto a missing or empty folder
    return open_store(out)


def work_units(cfg: GenConfig, shards: list[int], workers: int) -> list[list[int]]:
    """Runs of consecutive episode indices, within one shard each, small enough to keep
    ``workers`` busy (unit size never changes the data)."""
    size = max(1, min(8, -(-sum(len(cfg.shard_range(k)) for k in shards) // (4 * workers))))
    units = []
    for k in shards:
        idx = list(cfg.shard_range(k))
        units += [idx[i:i + size] for i in range(0, len(idx), size)]
    return units


def _make_unit_args(args: tuple[GenConfig, list[int], AttemptSource | None]
                    ) -> list[EpisodeRecord]:
    return make_unit(*args)


def _worker_init() -> None:
    """Workers leave Ctrl-C to the parent, and on Linux die with it (a killed generator
    leaves no orphans behind)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        pr_set_pdeathsig = 1
        ctypes.CDLL(None).prctl(pr_set_pdeathsig, signal.SIGKILL)


def _results(cfg: GenConfig, units: list[list[int]], workers: int,
             source: AttemptSource | None) -> Iterator[list[EpisodeRecord]]:
    if workers == 1 or len(units) <= 1:  # nothing left to make needs no pool
        for unit in units:
            yield make_unit(cfg, unit, source)
        return
    ctx = multiprocessing.get_context("spawn")
    pool = ctx.Pool(min(workers, len(units)), initializer=_worker_init)
    try:
        yield from pool.imap_unordered(_make_unit_args, [(cfg, u, source) for u in units])
        pool.close()
    finally:
        pool.terminate()
        pool.join()


def _generate_here(cfg: GenConfig, store: Store, todo: list[int], workers: int,
                   done: Callable[[int], None], source: AttemptSource | None) -> None:
    """Make ``todo``'s episodes in local worker processes; this process writes each shard
    once all its episodes are back."""
    pending: dict[int, list[EpisodeRecord]] = {k: [] for k in todo}
    for records in _results(cfg, work_units(cfg, todo, workers), workers, source):
        shard = records[0].index // cfg.episodes_per_shard
        pending[shard] += records
        if len(pending[shard]) == len(cfg.shard_range(shard)):
            write_shard(store, shard, sorted(pending.pop(shard), key=lambda r: r.index))
        done(len(records))


def generate(cfg: GenConfig, opts: RunOptions, source: AttemptSource | None = None
             ) -> GenSummary:
    """Generate (or finish) the dataset ``cfg`` at ``opts.out``, holding its writer lock
    (:mod:`p2p_data.store.locks`: a second generator on the same store is refused); returns what
    was done. ``source`` chooses the stored attempts (default: the task's explorer); the
    store's ``attempts_by`` attribute records its name, and a store is resumed only by the
    same source."""
    if source is not None and opts.scheduler is not None:
        raise UserError("a store whose attempts come from another source than the task's "
                        "explorer is made locally: drop --scheduler")
    lock = nullcontext() if is_url(opts.out) else writer_lock(Path(opts.out))
    with lock:
        return _generate(cfg, opts, source)


def _generate(cfg: GenConfig, opts: RunOptions, source: AttemptSource | None) -> GenSummary:
    start = time.perf_counter()
    store = prepare_store(cfg, opts, EXPLORER if source is None else source.name)
    done = committed_shards(store)
    todo = [k for k in range(cfg.n_shards) if k not in done]
    total = sum(len(cfg.shard_range(k)) for k in todo)
    bar = tqdm(total=total, desc=f"{cfg.task}/{cfg.split}", unit="ep", disable=not opts.progress,
               dynamic_ncols=True, bar_format=BAR_FORMAT)
    with bar:
        if opts.scheduler is not None:
            generate_on_cluster(cfg, opts.out, todo, opts.scheduler, bar.update)
        else:
            _generate_here(cfg, store, todo, opts.workers, bar.update, source)
    committed = sum(len(m["episodes"]) for m in committed_shards(store).values())
    return GenSummary(opts.out, total, committed, cfg.n, disk_bytes(opts.out),
                      time.perf_counter() - start)
