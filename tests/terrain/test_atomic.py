"""Writes the file system refuses for want of room: a clear error naming the file, nothing partial left.

The refusal is real: the kernel's file-size limit (RLIMIT_FSIZE, with SIGXFSZ ignored so that the write
fails with EFBIG instead of killing the process), the same errno family as a full disk (ENOSPC).
"""

import resource
import signal
from contextlib import contextmanager

import pytest

from terrain.atomic import atomic_path
from terrain.errors import DiskFullError, DtnplanError


@contextmanager
def file_size_limit(limit_bytes: int):
    """Every write of this process past ``limit_bytes`` in a file fails with EFBIG inside the block."""
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    previous = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        signal.signal(signal.SIGXFSZ, previous)


def test_a_write_refused_for_room_names_the_file_and_keeps_the_old_one(tmp_path):
    target = tmp_path / "plan.parquet"
    target.write_bytes(b"the plan written before")
    with file_size_limit(4096), pytest.raises(DiskFullError) as caught:
        with atomic_path(target) as tmp, open(tmp, "wb") as fh:
            fh.write(b"x" * 100_000)
    assert isinstance(caught.value, DtnplanError) and isinstance(caught.value, OSError)
    assert str(target) in str(caught.value) and "MiB free" in str(caught.value)
    assert target.read_bytes() == b"the plan written before"  # nothing lost
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.parquet"]  # nothing partial left


def test_other_write_errors_pass_unchanged(tmp_path):
    with pytest.raises(ValueError, match="not a refusal for room"):
        with atomic_path(tmp_path / "a.txt") as tmp:
            tmp.write_text("half")
            raise ValueError("not a refusal for room")
    assert not list(tmp_path.iterdir())


def test_a_store_write_refused_for_room_leaves_no_scratch_file(tmp_path, monkeypatch):
    from tasks.store import store_bytes, store_dir

    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path))
    kept = store_bytes(b"small", ".txt", "probe")
    with file_size_limit(4096), pytest.raises(DiskFullError, match="could not be written"):
        store_bytes(b"y" * 100_000, ".npz", "probe")
    assert kept.verify()
    assert not list(store_dir().glob(".incoming-*"))
