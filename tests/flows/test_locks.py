"""Stage locks (tasks.locks): a holder that dies releases its lock at once, however it dies; a live
holder is waited for with progress naming it, up to a timeout that names it; leases are honoured."""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from tasks.locks import ProcessLockManager, StageLockTimeout

ROOT = Path(__file__).resolve().parents[2]

HOLDER = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from tasks.locks import ProcessLockManager
    manager = ProcessLockManager(Path(sys.argv[1]))
    hold = float(sys.argv[3]) if len(sys.argv) > 3 else None
    assert manager.acquire_lock(sys.argv[2], "holder-in-child", hold_timeout=hold)
    print("held", flush=True)
    time.sleep(600)
""")


def hold_in_child(directory: Path, key: str, hold_timeout_s: float | None = None) -> subprocess.Popen:
    args = [sys.executable, "-c", HOLDER, str(directory), key] + ([] if hold_timeout_s is None else [str(hold_timeout_s)])
    child = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "held"
    return child


def test_a_lock_whose_holder_was_killed_is_taken_at_once(tmp_path):
    child = hold_in_child(tmp_path, "stage-key")
    manager = ProcessLockManager(tmp_path)
    try:
        assert manager.is_locked("stage-key")
        record = manager.read_record("stage-key")
        assert record["pid"] == child.pid and record["holder"] == "holder-in-child"
        assert manager.acquire_lock("stage-key", "next-run", acquire_timeout=0.3) is False  # alive: it waits
    finally:
        os.kill(child.pid, signal.SIGKILL)
        child.wait()
    # the dead holder's file is still there, with its record: only the kernel's lock went with it
    assert (tmp_path / "stage-key.lock").exists() and manager.read_record("stage-key")["pid"] == child.pid
    started = time.monotonic()
    assert manager.acquire_lock("stage-key", "next-run", acquire_timeout=5.0)
    assert time.monotonic() - started < 2.0
    assert manager.is_lock_holder("stage-key", "next-run")
    assert manager.read_record("stage-key")["pid"] == os.getpid()
    manager.release_lock("stage-key", "next-run")
    assert not manager.is_locked("stage-key") and not (tmp_path / "stage-key.lock").exists()


def test_a_live_holder_is_waited_for_with_progress_and_a_timeout_naming_it(tmp_path, caplog):
    child = hold_in_child(tmp_path, "stage-key")
    manager = ProcessLockManager(tmp_path, wait_timeout_s=1.0, progress_every_s=0.3)
    try:
        with caplog.at_level(logging.INFO, logger="dtnplan.locks"), pytest.raises(StageLockTimeout) as caught:
            manager.acquire_lock("stage-key", "next-run")
        assert f"pid {child.pid}" in str(caught.value) and "stage-key.lock" in str(caught.value)
        assert caught.value.waited_s >= 1.0
        progress = [r.getMessage() for r in caplog.records if "waiting" in r.getMessage()]
        assert progress and all(f"pid {child.pid}" in line for line in progress)
        with pytest.raises(StageLockTimeout):
            manager.wait_for_lock("stage-key")  # what a cache read does while another run computes
        assert manager.wait_for_lock("stage-key", timeout=0.2) is False  # Prefect's protocol: False
    finally:
        os.kill(child.pid, signal.SIGKILL)
        child.wait()
    assert manager.wait_for_lock("stage-key", timeout=2.0) is True


def test_two_holders_in_one_process_take_turns(tmp_path):
    manager = ProcessLockManager(tmp_path)
    assert manager.acquire_lock("k", "first")
    assert manager.acquire_lock("k", "first")  # the holder itself again: it holds it already
    assert not manager.is_lock_holder("k", "second")
    assert manager.acquire_lock("k", "second", acquire_timeout=0.3) is False
    with pytest.raises(ValueError, match="No lock held by second"):
        manager.release_lock("k", "second")
    got = {}
    waiter = threading.Thread(target=lambda: got.setdefault("ok", manager.acquire_lock("k", "second", 10.0)))
    waiter.start()
    time.sleep(0.3)
    assert "ok" not in got  # still waiting
    manager.release_lock("k", "first")
    waiter.join(5.0)
    assert got == {"ok": True} and manager.is_lock_holder("k", "second")
    manager.release_lock("k", "second")
    assert not manager.is_locked("k")


def test_two_managers_exclude_each_other_as_two_processes_do(tmp_path):
    a, b = ProcessLockManager(tmp_path), ProcessLockManager(tmp_path)
    assert a.acquire_lock("k", "a")
    assert b.is_locked("k") and b.acquire_lock("k", "b", acquire_timeout=0.2) is False
    a.release_lock("k", "a")
    assert b.acquire_lock("k", "b", acquire_timeout=0.2)
    b.release_lock("k", "b")


def test_an_expired_lease_is_broken_and_the_old_holder_no_longer_holds(tmp_path):
    child = hold_in_child(tmp_path, "leased", hold_timeout_s=0.5)  # alive, but its lease runs out
    manager = ProcessLockManager(tmp_path)
    try:
        assert manager.read_record("leased")["lease_expires"] is not None
        started = time.monotonic()
        assert manager.acquire_lock("leased", "next-run", acquire_timeout=5.0)
        assert 0.3 < time.monotonic() - started < 3.0
        assert manager.read_record("leased")["holder"] == "next-run"
    finally:
        os.kill(child.pid, signal.SIGKILL)
        child.wait()
    other = ProcessLockManager(tmp_path)
    assert other.is_locked("leased")  # the new holder's lock is a real one
    manager.release_lock("leased", "next-run")


def test_a_broken_lease_is_no_longer_held_by_its_first_holder(tmp_path):
    first, second = ProcessLockManager(tmp_path), ProcessLockManager(tmp_path)
    assert first.acquire_lock("k", "first", hold_timeout=0.2)
    assert second.acquire_lock("k", "second", acquire_timeout=5.0)
    assert not first.is_lock_holder("k", "first") and second.is_lock_holder("k", "second")
    first.release_lock("k", "first")  # releasing a broken lease leaves the new holder's lock alone
    assert second.is_lock_holder("k", "second") and first.is_locked("k")
    second.release_lock("k", "second")


def test_a_manager_pickles_as_its_directory(tmp_path):
    import cloudpickle

    manager = ProcessLockManager.for_directory(tmp_path, wait_timeout_s=7.0, progress_every_s=2.0)
    assert manager.acquire_lock("k", "me")
    copy = cloudpickle.loads(cloudpickle.dumps(manager))
    assert copy is manager  # the same process gets its own manager back, with the locks it holds
    assert (copy.lock_files_directory, copy.wait_timeout_s) == (tmp_path.resolve(), 7.0)
    manager.release_lock("k", "me")


def test_the_wait_timeout_comes_from_the_settings(tmp_path, monkeypatch):
    from tasks.caching import lock_manager

    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path))
    monkeypatch.setenv("DTNPLAN_LOCK_WAIT_TIMEOUT_S", "12.5")
    manager = lock_manager()
    assert manager.wait_timeout_s == 12.5 and manager.lock_files_directory == (tmp_path / "locks").resolve()
