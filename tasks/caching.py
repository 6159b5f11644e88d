"""Cache keys from input contents, parameters and the code version, with serialised execution.

Prefect's own TASK_SOURCE sees only a task's body, so the key carries a code version: the hash of
every source file of the libraries the pipeline calls. Inputs that are stored files count by their
sha256 (never by path or mtime). Two overlapping runs computing the same key compute it once:
SERIALIZABLE isolation with stage locks that end with their process (:mod:`tasks.locks`).
"""

from __future__ import annotations

import hashlib
import json
from functools import lru_cache

from prefect.cache_policies import CacheKeyFnPolicy

from .locks import ProcessLockManager
from .settings import PROJECT_ROOT, artifacts_root, settings
from .store import ArtifactRef, remove_old_files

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


def lock_manager() -> ProcessLockManager:
    """This process's stage locks under ``artifacts/locks`` (released by the kernel when a run dies)."""
    config = settings()
    return ProcessLockManager.for_directory(artifacts_root() / "locks", wait_timeout_s=config.lock_wait_timeout_s,
                                            progress_every_s=config.lock_progress_every_s)


def content_policy():
    return CacheKeyFnPolicy(cache_key_fn=_key_fn).configure(isolation_level="SERIALIZABLE",
                                                            lock_manager=lock_manager())


def result_storage():
    path = artifacts_root() / "prefect-results"
    path.mkdir(parents=True, exist_ok=True)
    return path


#: a cache record younger than this [s] may still be being written by a live run: never swept
RECORD_MIN_AGE_S = 60.0


def sweep_partial_records(min_age_s: float = RECORD_MIN_AGE_S) -> int:
    """Remove the cache records (``artifacts/prefect-results``) that Prefect cannot read back: those a
    run killed, or refused by a full disk, while writing them left half-written (Prefect writes them
    in place). Prefect would take them for a miss and write them again; removed, no reader meets
    them. A record younger than ``min_age_s`` is left to its writer. Returns how many went."""
    from prefect.filesystems import LocalFileSystem
    from prefect.results import ResultStore

    folder = artifacts_root() / "prefect-results"
    if not folder.is_dir():
        return 0
    store = ResultStore(result_storage=LocalFileSystem(basepath=str(folder)))
    return remove_old_files(folder.iterdir(), min_age_s, lambda path: not store.exists(path.name))
