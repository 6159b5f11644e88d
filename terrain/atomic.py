"""Atomic file writes (write to a temporary file beside the target, then rename over it) and file digests."""

from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import shutil
import tempfile
import threading
from pathlib import Path

from .errors import DiskFullError

#: the errors of a write refused for want of room: no space left, a file-size limit, a quota
FULL_ERRNOS = frozenset({errno.ENOSPC, errno.EFBIG, errno.EDQUOT})

_UMASK_LOCK = threading.Lock()


def _umask() -> int:
    with _UMASK_LOCK:  # os.umask can only be read by setting it
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def free_mib(folder: str | Path) -> float:
    """The free space [MiB] of the file system holding ``folder`` (nan where it cannot be read)."""
    try:
        return shutil.disk_usage(folder).free / 2**20
    except OSError:
        return float("nan")


def as_disk_full(exc: BaseException, path: str | Path) -> DiskFullError | None:
    """``exc`` as a :class:`DiskFullError` naming ``path`` where it is a refusal for want of room, else None."""
    if not isinstance(exc, OSError) or isinstance(exc, DiskFullError) or exc.errno not in FULL_ERRNOS:
        return None
    folder = Path(path).parent
    return DiskFullError(f"{path}: could not be written: {exc.strerror or exc} ({free_mib(folder):.1f} MiB free in "
                         f"{folder}); the partial file was removed. Free space there, or set DTNPLAN_ARTIFACTS to "
                         f"a folder on a larger disk")


@contextlib.contextmanager
def removed_on_failure(tmp_path: Path, target: str | Path):
    """Run the block that writes ``tmp_path``; on any exception remove it and raise again (a refusal
    for want of room as a :class:`DiskFullError` naming ``target``)."""
    try:
        yield tmp_path
    except BaseException as exc:
        tmp_path.unlink(missing_ok=True)
        full = as_disk_full(exc, target)
        if full is not None:
            raise full from exc
        raise


@contextlib.contextmanager
def atomic_path(path: str | Path, suffix: str | None = None):
    """Yield a temporary path in the target's folder; on success rename it onto ``path``.

    On any exception the temporary file is removed and ``path`` is left as it was, so a failed
    write never loses what was there before; a disk that is full raises :class:`DiskFullError`. The file gets the permissions a plain write would give
    it (those of the file it replaces, else 0666 less the umask), not mkstemp's 0600.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=suffix or target.suffix or ".tmp",
                               dir=target.parent)
    os.close(fd)
    with removed_on_failure(Path(tmp), target) as tmp_path:
        yield tmp_path
        mode = target.stat().st_mode & 0o777 if target.exists() else 0o666 & ~_umask()
        os.chmod(tmp_path, mode)
        os.replace(tmp_path, target)


def sha256_file(path: str | Path) -> str:
    """The sha256 of a file's bytes, as hex."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
