"""Stage locks that die with their holder: Prefect's public ``LockManager`` protocol on kernel file locks.

Two runs computing the same stage (the same cache key) must compute it once: the second waits for the
first's result (Prefect's SERIALIZABLE isolation). Prefect's own file lock manager marks a lock by the
existence of a file, so a run killed while it holds one (power loss, out of memory, SIGKILL) leaves a
file that never expires, and every later run of that scenario waits on it for ever.

Here a lock is an exclusive ``flock(2)`` on ``<locks>/<key>.lock``. The kernel drops it the moment the
holding process ends, however it ends, so a dead holder never blocks anyone: the next run takes the
lock at once and recomputes the stage (or reads it from the cache, if it was committed). The file also
records who holds it (host, pid, stage, flow run, since when, lease), for the messages only: whether a
lock is held is the kernel's answer, never the file's.

- A lock held by a live run is waited for, with a progress line every ``progress_every_s`` naming the
  holder, and at most ``wait_timeout_s``: then :class:`StageLockTimeout` names the holder. The file
  descriptors are close-on-exec (Python's default), so a program the holder starts does not inherit it.
- ``hold_timeout`` (a lease) is recorded; a waiter that finds the holder's lease expired breaks the
  lock (it unlinks the file and locks a fresh one), as Prefect's own manager does.
- The holder unlinks the file on release. Every acquisition checks that the file it locked is still the
  one at the path (an inode comparison), so a file unlinked or replaced between ``open`` and ``flock``
  is never taken for the lock. Breaking a lease is done under a second, never-unlinked guard lock, so
  two waiters cannot both break and one unlink the other's fresh lock.
"""

from __future__ import annotations

import errno
import fcntl
import json
import logging
import os
import socket
import threading
import time
from dataclasses import dataclass
from datetime import datetime, timedelta, timezone
from pathlib import Path

import anyio.to_thread
from prefect.locking.protocol import LockManager

from terrain.errors import DtnplanError

logger = logging.getLogger("dtnplan.locks")

#: how often a waiter polls the lock [s]
POLL_S = 0.1


class StageLockTimeout(DtnplanError, TimeoutError):
    """A stage's lock stayed held by a live run for longer than the wait allowed (the message names it)."""

    def __init__(self, key: str, holder: str, waited_s: float, path: Path) -> None:
        self.key, self.holder, self.waited_s, self.path = key, holder, waited_s, str(path)
        super().__init__(
            f"{path}: waited {waited_s:.0f} s for the lock of cache key {key[:12]}..., held by {holder}; "
            f"that run is still computing the same stage. Let it finish or stop it (its lock goes with its "
            f"process), or raise DTNPLAN_LOCK_WAIT_TIMEOUT_S")


@dataclass
class _Held:
    holder: str
    fd: int
    inode: int


def _now() -> datetime:
    return datetime.now(timezone.utc)


def _run_context() -> dict:
    """The stage and flow run of the caller, where Prefect gives them (for the holder record)."""
    out = {}
    try:
        from prefect.context import FlowRunContext, TaskRunContext

        task_ctx, flow_ctx = TaskRunContext.get(), FlowRunContext.get()
        if task_ctx is not None:
            out["stage"] = task_ctx.task.name
            out["task_run"] = task_ctx.task_run.name
        if flow_ctx is not None and flow_ctx.flow_run is not None:
            out["flow_run"] = flow_ctx.flow_run.name
            out["flow_run_id"] = str(flow_ctx.flow_run.id)
    except Exception:  # the record is for messages only; a caller outside any run has no context
        pass
    return out


def describe_holder(record: dict | None) -> str:
    """One phrase naming a lock's holder from its record (or saying the record is unreadable)."""
    if not record:
        return "a run whose holder record is not written yet"
    where = f"pid {record.get('pid')} on host {record.get('host')}"
    if record.get("host") == socket.gethostname() and isinstance(record.get("pid"), int):
        where += "" if _pid_alive(record["pid"]) else " (not running: a process it started holds the lock)"
    what = f"stage {record['stage']!r}" if record.get("stage") else "a stage"
    if record.get("flow_run"):
        what += f" of flow run {record['flow_run']!r}"
    return f"{what}, {where}, since {record.get('acquired_at', '?')}"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class ProcessLockManager(LockManager):
    """Prefect's ``LockManager`` protocol on ``flock(2)``: a lock is released when its process ends.

    One instance per lock directory per process (:meth:`for_directory`) holds this process's locks;
    it pickles as its directory and settings (a Dask worker rebuilds its own).
    """

    _instances: dict[tuple[str, float, float], "ProcessLockManager"] = {}
    _instances_mutex = threading.Lock()

    def __init__(self, lock_files_directory: Path, *, wait_timeout_s: float = 3600.0,
                 progress_every_s: float = 30.0) -> None:
        self.lock_files_directory = Path(lock_files_directory).expanduser().resolve()
        self.wait_timeout_s = float(wait_timeout_s)
        self.progress_every_s = float(progress_every_s)
        self._held: dict[str, _Held] = {}
        self._mutex = threading.RLock()

    @classmethod
    def for_directory(cls, lock_files_directory: Path, **settings) -> "ProcessLockManager":
        manager = cls(lock_files_directory, **settings)
        key = (str(manager.lock_files_directory), manager.wait_timeout_s, manager.progress_every_s)
        with cls._instances_mutex:
            return cls._instances.setdefault(key, manager)

    def __reduce__(self):
        return (_rebuild, (str(self.lock_files_directory), self.wait_timeout_s, self.progress_every_s))

    # ---- files -------------------------------------------------------------------------------
    def lock_path(self, key: str) -> Path:
        return self.lock_files_directory / f"{key}.lock"

    def read_record(self, key: str) -> dict | None:
        """The holder record in the lock file (None where absent or half-written): for messages only."""
        try:
            record = json.loads(self.lock_path(key).read_bytes() or b"null")
        except (OSError, ValueError):
            return None
        return record if isinstance(record, dict) else None

    def _try_lock(self, key: str) -> tuple[int, int] | None:
        """(fd, inode) of the lock file at the path, exclusively locked by this call; None where held."""
        self.lock_files_directory.mkdir(parents=True, exist_ok=True)
        path = self.lock_path(key)
        while True:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                os.close(fd)
                if exc.errno in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                    return None
                raise
            inode = os.fstat(fd).st_ino
            try:
                current = os.stat(path).st_ino
            except FileNotFoundError:
                current = None
            if current == inode:
                return fd, inode
            os.close(fd)  # unlinked or replaced between open and flock: lock the file now at the path

    def _unlink_and_close(self, key: str, fd: int, inode: int) -> None:
        path = self.lock_path(key)
        try:
            if os.stat(path).st_ino == inode:
                path.unlink()
        except FileNotFoundError:
            pass
        os.close(fd)

    def _write_record(self, fd: int, record: dict) -> None:
        data = json.dumps(record, sort_keys=True).encode()
        os.ftruncate(fd, 0)
        os.pwrite(fd, data, 0)

    def _break_expired_lease(self, key: str) -> bool:
        """Unlink the lock file where its holder's lease has expired (under the guard lock)."""
        record = self.read_record(key)
        expires = record.get("lease_expires") if record else None
        if not expires or datetime.fromisoformat(expires) >= _now():
            return False
        guard = os.open(self.lock_files_directory / f"{key}.guard", os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        try:
            fcntl.flock(guard, fcntl.LOCK_EX)
            again = self.read_record(key)  # under the guard: still the same expired record?
            if again != record:
                return False
            logger.warning("breaking the lock of %s: its lease expired at %s", describe_holder(record), expires)
            self.lock_path(key).unlink(missing_ok=True)
            return True
        finally:
            os.close(guard)

    # ---- the protocol ------------------------------------------------------------------------
    def acquire_lock(self, key: str, holder: str, acquire_timeout: float | None = None,
                     hold_timeout: float | None = None) -> bool:
        """Take the lock of ``key`` for ``holder``, waiting while a live run holds it.

        Returns False after ``acquire_timeout`` s (Prefect's protocol); with no ``acquire_timeout``,
        raises :class:`StageLockTimeout` after the manager's ``wait_timeout_s``."""
        with self._mutex:
            held = self._held.get(key)
            if held is not None and held.holder == holder and self._still_ours(key, held):
                return True
        return self._poll(key, acquire_timeout, lambda: self._take(key, holder, hold_timeout))

    def _take(self, key: str, holder: str, hold_timeout: float | None) -> bool:
        """Take the lock now if nobody holds it (another holder in this process waits like any other)."""
        with self._mutex:
            if key in self._held:
                return False
            got = self._try_lock(key)
            if got is None:
                return False
            fd, inode = got
            expires = None if hold_timeout is None else (_now() + timedelta(seconds=hold_timeout))
            self._write_record(fd, {
                "holder": holder, "host": socket.gethostname(), "pid": os.getpid(),
                "acquired_at": _now().isoformat(timespec="seconds"),
                "lease_expires": None if expires is None else expires.isoformat(), **_run_context()})
            self._held[key] = _Held(holder, fd, inode)
            return True

    def _poll(self, key: str, timeout: float | None, done) -> bool:
        """Call ``done()`` until it is true (True), breaking an expired lease, with a progress line every
        ``progress_every_s``; False after ``timeout`` s, StageLockTimeout after ``wait_timeout_s`` without."""
        started = last_progress = time.monotonic()
        while not done():
            if self._break_expired_lease(key):
                continue
            waited = time.monotonic() - started
            if self._waited_out(key, waited, timeout):
                return False
            if time.monotonic() - last_progress >= self.progress_every_s:
                last_progress = time.monotonic()
                self._progress(key, waited)
            time.sleep(POLL_S)
        return True

    async def aacquire_lock(self, key: str, holder: str, acquire_timeout: float | None = None,
                            hold_timeout: float | None = None) -> bool:
        return await anyio.to_thread.run_sync(self.acquire_lock, key, holder, acquire_timeout, hold_timeout)

    def release_lock(self, key: str, holder: str) -> None:
        with self._mutex:
            held = self._held.get(key)
            if held is None or held.holder != holder:
                if self.is_locked(key):
                    raise ValueError(f"No lock held by {holder} for transaction with key {key}")
                return  # released already, or broken after its lease: nothing to do (as Prefect's managers)
            del self._held[key]
            self._unlink_and_close(key, held.fd, held.inode)

    def is_locked(self, key: str) -> bool:
        with self._mutex:
            if key in self._held:
                return True
            if not self.lock_path(key).exists():
                return False
            got = self._try_lock(key)
            if got is None:
                return True
            self._unlink_and_close(key, *got)  # a file left by a dead holder: tidy it away
            return False

    def is_lock_holder(self, key: str, holder: str) -> bool:
        with self._mutex:
            held = self._held.get(key)
            return held is not None and held.holder == holder and self._still_ours(key, held)

    def wait_for_lock(self, key: str, timeout: float | None = None) -> bool:
        """Wait until nobody holds ``key``: False after ``timeout`` s; with none, raises
        :class:`StageLockTimeout` after ``wait_timeout_s``."""
        return self._poll(key, timeout, lambda: not self.is_locked(key))

    async def await_for_lock(self, key: str, timeout: float | None = None) -> bool:
        return await anyio.to_thread.run_sync(self.wait_for_lock, key, timeout)

    # ---- helpers -----------------------------------------------------------------------------
    def _still_ours(self, key: str, held: _Held) -> bool:
        """False where the file was unlinked under us (our lease broken): the lock is then not ours."""
        try:
            return os.stat(self.lock_path(key)).st_ino == held.inode
        except FileNotFoundError:
            return False

    def _waited_out(self, key: str, waited_s: float, timeout: float | None) -> bool:
        if timeout is not None:
            return waited_s >= timeout
        if waited_s >= self.wait_timeout_s:
            raise StageLockTimeout(key, describe_holder(self.read_record(key)), waited_s, self.lock_path(key))
        return False

    def _progress(self, key: str, waited_s: float) -> None:
        message = (f"waiting {waited_s:.0f} s (at most {self.wait_timeout_s:.0f} s) for "
                   f"{describe_holder(self.read_record(key))}: it computes the same stage")
        try:
            from prefect.logging import get_run_logger

            get_run_logger().info(message)
        except Exception:  # outside a Prefect run
            logger.info(message)


def _rebuild(directory: str, wait_timeout_s: float, progress_every_s: float) -> ProcessLockManager:
    return ProcessLockManager.for_directory(Path(directory), wait_timeout_s=wait_timeout_s,
                                            progress_every_s=progress_every_s)
