"""A content-addressed store of the pipeline's big outputs under ``artifacts/store``.

Files are named by their sha256; tasks pass small :class:`ArtifactRef` values (path + sha256) between
them. Writes are atomic (a temporary file in the store, then a rename), so an overlapping run never
sees half a file, and two runs writing the same content write the same name.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from pydantic import BaseModel

from terrain.atomic import removed_on_failure, sha256_file

from .settings import artifacts_root

__all__ = ["ArtifactRef", "commit", "scratch", "sha256_file", "store_bytes", "store_dir", "store_file",
           "sweep_scratch"]


class ArtifactRef(BaseModel):
    """A stored file: its path, its content hash and what it holds."""

    path: str
    sha256: str
    kind: str

    def exists(self) -> bool:
        return Path(self.path).is_file()

    def verify(self) -> bool:
        return self.exists() and sha256_file(self.path) == self.sha256


def store_dir() -> Path:
    return artifacts_root() / "store"


#: a scratch file older than this [s] belongs to no live writer (a run killed while writing it)
SCRATCH_MAX_AGE_S = 6 * 3600.0


def remove_old_files(paths, min_age_s: float, unwanted=lambda path: True) -> int:
    """Remove the files of ``paths`` at least ``min_age_s`` old (by mtime) that are ``unwanted``;
    one another run removed first is skipped. Returns how many went."""
    import time

    gone = 0
    now = time.time()
    for path in paths:
        try:
            if path.is_file() and now - path.stat().st_mtime >= min_age_s and unwanted(path):
                path.unlink()
                gone += 1
        except FileNotFoundError:  # another run swept it first
            continue
    return gone


def sweep_scratch(max_age_s: float = SCRATCH_MAX_AGE_S) -> int:
    """Remove the store's scratch files (``.incoming-*``) older than ``max_age_s``: those a killed run
    left (no reader ever opens them; a live writer's are younger). Returns how many went."""
    return remove_old_files(store_dir().glob(".incoming-*") if store_dir().exists() else [], max_age_s)


@contextlib.contextmanager
def scratch(suffix: str):
    """A fresh temporary file inside the store (same filesystem, so the final rename is atomic) for
    the block to write; removed if the block fails (a disk that is full: terrain.errors.DiskFullError)."""
    store_dir().mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".incoming-", suffix=suffix, dir=store_dir())
    os.close(fd)
    with removed_on_failure(Path(tmp), tmp) as path:
        yield path


def commit(tmp: Path, kind: str) -> ArtifactRef:
    """Move a finished temporary file into the store under its content hash."""
    digest = sha256_file(tmp)
    target = store_dir() / digest[:2] / f"{digest}{''.join(Path(tmp).suffixes[-1:])}"
    target.parent.mkdir(parents=True, exist_ok=True)
    if target.exists() and sha256_file(target) == digest:
        tmp.unlink(missing_ok=True)
    else:
        os.replace(tmp, target)
    return ArtifactRef(path=str(target), sha256=digest, kind=kind)


def store_file(path: str | Path, kind: str) -> ArtifactRef:
    """Copy an input file (a DEM, a scenario) into the store."""
    with scratch(Path(path).suffix or ".bin") as tmp, open(path, "rb") as src, open(tmp, "wb") as dst:
        for block in iter(lambda: src.read(1 << 20), b""):
            dst.write(block)
    return commit(tmp, kind)


def store_bytes(data: bytes, suffix: str, kind: str) -> ArtifactRef:
    with scratch(suffix) as tmp:
        tmp.write_bytes(data)
    return commit(tmp, kind)
