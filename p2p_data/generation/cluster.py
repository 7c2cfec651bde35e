"""Generation on an existing Dask cluster (``p2p-gen ... --scheduler ADDRESS``).

One Dask task per uncommitted shard: the worker makes the shard's episodes
(:func:`p2p_data.generation.episode.make_unit`) and writes and commits the shard itself
(:func:`p2p_data.store.episodes.write_shard`), so each shard has exactly one writer and no episode
data passes through the client. The client (the ``p2p-gen`` process) creates or resumes the
store and holds its writer lock (:mod:`p2p_data.store.locks`) for the whole run; the workers write
without it. Every worker must reach the store at the same path: a shared filesystem, or an
object store URL (:mod:`p2p_data.store.location`).
Episode i is a pure function of the config and i, so the store is byte-identical to a
local run's.

If the client dies, tasks already running may still finish and commit their shards; wait
for the cluster to go idle before resuming the store from another machine.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from p2p_data.errors import UserError
from p2p_data.generation.config import GenConfig
from p2p_data.generation.episode import make_unit
from p2p_data.store.episodes import open_store, write_shard
from p2p_data.store.location import is_url

CONNECT_TIMEOUT_S = 20


def make_and_write_shard(cfg: GenConfig, store_path: str, shard: int) -> int:
    """On a worker: make shard ``shard``'s episodes, write and commit them; the count."""
    records = make_unit(cfg, list(cfg.shard_range(shard)))
    write_shard(open_store(store_path), shard, records)
    return len(records)


def dask_client(scheduler: str):  # -> distributed.Client
    """A client of the Dask scheduler at ``scheduler``; one-line errors when dask.distributed
    is missing or the scheduler cannot be reached."""
    try:
        from distributed import Client
    except ImportError:
        raise UserError("--scheduler needs dask.distributed; install it with "
                        "pip install 'pick2place[cluster]'") from None
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError) as exc:
        raise UserError(f"cannot reach the Dask scheduler at {scheduler} ({exc}); start one "
                        f"(dask scheduler) or check the address") from None


def generate_on_cluster(cfg: GenConfig, store_path: Path | str, shards: list[int], scheduler: str,
                        done: Callable[[int], None]) -> None:
    """Make and commit ``shards`` of the store at ``store_path`` on the cluster at
    ``scheduler``; ``done(n)`` after each shard's ``n`` episodes are committed."""
    from distributed import as_completed

    path = str(store_path) if is_url(store_path) else str(Path(store_path).absolute())
    with dask_client(scheduler) as client:
        futures = [client.submit(make_and_write_shard, cfg, path, k, pure=False,
                                 key=f"p2p-shard-{cfg.task}-{k}-{id(cfg)}") for k in shards]
        for future in as_completed(futures):
            done(future.result())
