"""Cache keys from input contents, parameters and the code version, with serialised execution.

Prefect's own TASK_SOURCE sees only a task's body, so the key carries a code version: the hash of
every source file of the libraries the pipeline calls. Inputs that are stored files count by their
sha256 (never by path or mtime). Two overlapping runs computing the same key compute it once:
SERIALIZABLE isolation with a file lock manager.
"""

from __future__ import annotations

import hashlib
import json
import time
from functools import lru_cache

from prefect.cache_policies import CacheKeyFnPolicy
from prefect.locking.filesystem import FileSystemLockManager

from .settings import PROJECT_ROOT, artifacts_root
from .store import ArtifactRef

CODE_PACKAGES = ("terrain", "propagation", "planner", "tasks")


@lru_cache(maxsize=1)
def code_version() -> str:
    """sha256 over the sources of the libraries and task wrappers (changes with any edit)."""
    h = hashlib.sha256()
    for package in CODE_PACKAGES:
        for path in sorted((PROJECT_ROOT / package).rglob("*.py")):
            h.update(str(path.relative_to(PROJECT_ROOT)).encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def _canonical(value):
    if isinstance(value, ArtifactRef):
        return {"artifact": value.sha256, "kind": value.kind}
    if isinstance(value, dict):
        if {"path", "sha256", "kind"} <= set(value):
            return {"artifact": value["sha256"], "kind": value["kind"]}
        return {k: _canonical(v) for k, v in sorted(value.items())}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    return value


def content_key(task_name: str, parameters: dict) -> str:
    payload = json.dumps({"task": task_name, "code": code_version(), "inputs": _canonical(parameters)},
                         sort_keys=True, default=str)
    return hashlib.sha256(payload.encode()).hexdigest()


def _key_fn(context, parameters):
    return content_key(context.task.name, parameters)


class SafeFileSystemLockManager(FileSystemLockManager):
    """Prefect's file lock manager, robust to a lock file caught half-written.

    Prefect creates the lock file, then writes its holder into it; a second run reading in between
    sees an empty file and fails to parse it (seen in overlapping runs). Here such a read is retried
    briefly, and a file still unreadable counts as held by someone else (so the reader waits).
    """

    def _get_lock_info(self, key, use_cache=True):
        for _ in range(40):
            try:
                return super()._get_lock_info(key, use_cache=use_cache)
            except ValueError:
                time.sleep(0.05)
        return {"holder": "<lock file being written>", "expiration": None, "path": self._lock_path_for_key(key)}

    async def _aget_lock_info(self, key, use_cache=True):
        import anyio

        for _ in range(40):
            try:
                return await super()._aget_lock_info(key, use_cache=use_cache)
            except ValueError:
                await anyio.sleep(0.05)
        return {"holder": "<lock file being written>", "expiration": None, "path": self._lock_path_for_key(key)}


def content_policy():
    root = artifacts_root()
    return CacheKeyFnPolicy(cache_key_fn=_key_fn).configure(
        isolation_level="SERIALIZABLE", lock_manager=SafeFileSystemLockManager(lock_files_directory=root / "locks"))


def result_storage():
    path = artifacts_root() / "prefect-results"
    path.mkdir(parents=True, exist_ok=True)
    return path
