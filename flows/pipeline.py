"""Running a cached stage inside the flow: cache policy and result storage attached at run time,
cache hit or miss recorded, and a cached result whose stored files are gone recomputed."""

from __future__ import annotations

from tasks.caching import content_policy, result_storage
from tasks.store import ArtifactRef

from . import log_filters

log_filters.install()  # a stage's named error is logged by Prefect without its traceback


def _refs(value):
    if isinstance(value, ArtifactRef):
        yield value
    elif isinstance(value, dict):
        for v in value.values():
            yield from _refs(v)
    elif isinstance(value, (list, tuple)):
        for v in value:
            yield from _refs(v)


def run_stage(stage, run_name: str, **kwargs):
    """(result, cache_hit) of one stage; never trusts a cached reference to a missing file."""
    configured = stage.with_options(cache_policy=content_policy(), result_storage=result_storage(),
                                    persist_result=True, task_run_name=run_name)
    state = configured(return_state=True, **kwargs)
    result = state.result()
    hit = state.name == "Cached"
    if hit and not all(ref.verify() for ref in _refs(result)):
        state = configured.with_options(refresh_cache=True)(return_state=True, **kwargs)
        result = state.result()
        hit = False
    return result, hit
