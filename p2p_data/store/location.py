"""Where a store lives: a local folder, or an fsspec URL (``s3://``, ``memory://``, ``gs://``).

:class:`Location` is the one place that touches the file system: the store, its commit
markers and the dataset go through it, so the same code writes and reads a local folder or
an object store. A local location is a plain folder (``pathlib`` and ``os``); a URL goes
through ``fsspec`` (its credentials and options from the usual environment, e.g.
``AWS_ACCESS_KEY_ID``, or fsspec's ``FSSPEC_S3_ENDPOINT_URL`` for an S3-compatible server).

Atomic writes: locally a temporary file, fsync and rename; on an object store one PUT of
the whole object, which readers see entirely or not at all. Object stores have no rename
and no ``flock``, so there a new store is created in place and no writer lock is taken
(:mod:`p2p_data.generation.generate`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import fsspec
from fsspec.implementations.local import LocalFileSystem


def is_url(where: str | os.PathLike) -> bool:
    return "://" in os.fspath(where)


@dataclass(frozen=True, eq=False)
class Location:
    """A folder or object prefix: ``url`` as the user gave it, ``path`` within ``fs``."""

    url: str
    fs: Any
    path: str

    @classmethod
    def of(cls, where: str | os.PathLike | Location) -> Location:
        if isinstance(where, Location):
            return where
        text = os.fspath(where)
        if is_url(text):
            fs, path = fsspec.core.url_to_fs(text)
            return cls(text.rstrip("/"), fs, path.rstrip("/"))
        return cls(text, LocalFileSystem(), str(Path(text).absolute()))

    def __str__(self) -> str:
        return self.url

    @property
    def local(self) -> Path | None:
        """The local folder, or None for a URL."""
        return Path(self.path) if isinstance(self.fs, LocalFileSystem) else None

    @property
    def name(self) -> str:
        return self.path.rstrip("/").rsplit("/", 1)[-1]

    def child(self, *parts: str) -> Location:
        tail = "/".join(parts)
        return Location(f"{self.url}/{tail}", self.fs, f"{self.path}/{tail}")

    def exists(self) -> bool:
        return bool(self.fs.exists(self.path))

    def is_file(self) -> bool:
        return bool(self.fs.isfile(self.path))

    def is_empty_or_missing(self) -> bool:
        """No object or file at or under this location."""
        if self.local is not None:
            p = self.local
            return not p.exists() or (p.is_dir() and not any(p.iterdir()))
        return not self.fs.exists(self.path) or not self.fs.find(self.path)

    def read_bytes(self) -> bytes:
        return self.fs.cat_file(self.path)

    def read_text(self) -> str:
        return self.read_bytes().decode()

    def write_atomic(self, data: bytes) -> None:
        """Write the whole file so readers see all of it or nothing (module docstring)."""
        if self.local is None:
            self.fs.pipe_file(self.path, data)
            return
        path = self.local
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)

    def delete(self) -> None:
        """Remove the file or object if it exists."""
        if self.fs.exists(self.path):
            self.fs.rm_file(self.path)

    def remove_tree(self) -> None:
        self.fs.rm(self.path, recursive=True)

    def files(self) -> dict[str, int]:
        """Every file under this location: its path relative to it, and its size in bytes."""
        if not self.fs.exists(self.path):
            return {}
        found = self.fs.find(self.path, detail=True)
        n = len(self.path.rstrip("/")) + 1
        return {k[n:]: int(v.get("size") or 0) for k, v in found.items()}

    def tree_bytes(self) -> int:
        return sum(self.files().values())

    def mkdirs(self) -> None:
        if self.local is not None:
            self.local.mkdir(parents=True, exist_ok=True)

    def zarr_store(self, read_only: bool) -> Any:
        """A zarr v3 store over this location (``LocalStore``, or ``FsspecStore``)."""
        from zarr.storage import FsspecStore, LocalStore

        if self.local is not None:
            return LocalStore(self.local, read_only=read_only)
        return FsspecStore.from_url(self.url, read_only=read_only)
