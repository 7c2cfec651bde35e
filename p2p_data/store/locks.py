"""The writer lock: one local generator writes a store at a time.

The lock is ``fcntl.flock`` on a small file beside the store folder, ``.<name>.lock`` in its
parent (beside, not inside, so ``--overwrite`` can delete the folder while holding it). The
operating system releases it when its holder exits, however it exits (SIGKILL included), so
a crashed run never leaves a stale lock; the file keeps the holder's pid for the message.
Readers take no lock: they trust only committed shards (:mod:`p2p_data.store.commits`).
POSIX only.
"""

from __future__ import annotations

import fcntl
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from p2p_data.errors import UserError


def lock_path(store: Path) -> Path:
    store = Path(store).absolute()
    return store.parent / f".{store.name}.lock"


class StoreLocked(UserError):
    """Another process holds the store's writer lock."""


@contextmanager
def writer_lock(store: Path) -> Iterator[None]:
    """Hold ``store``'s writer lock for the block; :class:`StoreLocked` if another holds it."""
    path = lock_path(store)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            raise StoreLocked(f"{store} is being written by another generator (pid {holder}); "
                              f"wait for it to finish, or stop it and run again with "
                              f"--resume") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        try:
            yield
        finally:
            os.ftruncate(fd, 0)
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)
