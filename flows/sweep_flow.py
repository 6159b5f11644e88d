"""What-if sweeps as one Prefect flow whose members run in parallel on Dask.

``sweep_flow`` composes: it validates every member first (planner.scenario.variants), writes each member's scenario
into the sweep's folder, submits one ``plan-member`` task per member (each the whole plan flow, so its
stages keep their own cache: the shared ingest and TIN are computed once and hit in every other
member) through prefect-dask's DaskTaskRunner, then collects the members' manifests into
``sweep.parquet`` and figures (planner.reporting.sweep). The runner is a local ``distributed.LocalCluster``
(``workers`` processes, one thread each) or, given ``dask_address``, an existing Dask scheduler: any
cluster Dask deploys on (Kubernetes, Slurm, cloud), as long as its workers share the artefacts folder.
"""

from __future__ import annotations

import datetime as dt
import json
import os
import uuid
from contextlib import contextmanager
from pathlib import Path

from prefect import flow, task
from prefect.cache_policies import NO_CACHE

from planner import load_scenario
from planner.reporting.sweep import member_row, write_sweep_report
from planner.scenario.checks import require_communication
from planner.scenario.files import write_scenario
from planner.scenario.variants import members, parse_setting
from tasks.settings import artifacts_root
from terrain.atomic import atomic_path


@task(name="plan-member", cache_policy=NO_CACHE)  # its stages cache themselves, by content
def plan_member(scenario_path: str, terrain: str | None, origin: list[float] | None, local_metric: bool,
                max_iterations: int, time_limit_s: float | None, deterministic: bool | None, run_id: str) -> dict:
    """One member: the whole plan flow on the member's scenario file; its summary."""
    from flows.plan_flow import plan_flow

    return plan_flow(scenario=scenario_path, terrain=terrain, origin=origin, local_metric=local_metric,
                     max_iterations=max_iterations, time_limit_s=time_limit_s, deterministic=deterministic,
                     run_id=run_id)


@flow(name="dtnplan-sweep", log_prints=True)
def sweep_flow(scenario: str, settings: list[str], terrain: str | None = None, origin: list[float] | None = None,
               local_metric: bool = False, max_iterations: int = 6, time_limit_s: float | None = None,
               deterministic: bool | None = None, sweep_id: str | None = None) -> dict:
    """Plan every member of the sweep of ``scenario`` over ``settings`` (``dotted.path=v1,v2``); returns
    the sweep's folder and its table's path."""
    base = load_scenario(scenario)
    require_communication(base, scenario)
    parsed = [parse_setting(s) for s in settings]
    variants = members(base, parsed)  # every member validated before anything runs
    sweep_id = sweep_id or f"{dt.datetime.now(dt.timezone.utc):%Y%m%dT%H%M%SZ}-{uuid.uuid4().hex[:6]}"
    folder = artifacts_root() / "sweeps" / sweep_id
    (folder / "members").mkdir(parents=True, exist_ok=True)
    print(f"[sweep {sweep_id}] {len(variants)} members of {base.name}: " + ", ".join(s.name for s in parsed))
    futures = []
    for k, (params, member) in enumerate(variants):
        path = write_scenario(member, folder / "members" / f"m{k}.yaml")
        futures.append(plan_member.with_options(task_run_name=f"plan-member [m{k}]").submit(
            str(path), terrain, origin, local_metric, max_iterations, time_limit_s, deterministic, f"{sweep_id}-m{k}"))
    rows = []
    for k, ((params, member), future) in enumerate(zip(variants, futures)):
        future.wait()
        done = future.state.is_completed()
        rows.append(member_row(k, params, future.result() if done else None,
                               None if done else str(future.state.message or future.state.name)))
        print(f"[sweep {sweep_id}] m{k} {params}: {rows[-1]['status']}, mission {rows[-1]['mission_s']} s")
    record = {"sweep_id": sweep_id, "scenario": base.name, "source": scenario, "settings": settings,
              "created": dt.datetime.now(dt.timezone.utc).isoformat(), "members": len(rows)}
    with atomic_path(folder / "sweep.json") as tmp:
        Path(tmp).write_text(json.dumps(record, indent=2))
    table = write_sweep_report(folder, rows, [s.name for s in parsed])
    return {"sweep_id": sweep_id, "folder": str(folder), "table": str(table), "members": len(rows)}


@contextmanager
def shared_api():
    """A Prefect API that Dask's worker processes reach too: PREFECT_API_URL where it is set, else this
    process's temporary server, started here and named in the environment before the workers start
    (each would otherwise start a temporary server of its own on the same database)."""
    if os.environ.get("PREFECT_API_URL"):
        yield os.environ["PREFECT_API_URL"]
        return
    from prefect.server.api.server import SubprocessASGIServer
    from prefect.settings import PREFECT_API_URL, temporary_settings

    server = SubprocessASGIServer()
    server.start(timeout=120)
    os.environ["PREFECT_API_URL"] = server.api_url
    try:
        with temporary_settings(updates={PREFECT_API_URL: server.api_url}):
            yield server.api_url
    finally:
        os.environ.pop("PREFECT_API_URL", None)
        server.stop()


def run_sweep(scenario: str, settings: list[str], *, dask_address: str | None = None, workers: int = 2,
              **inputs) -> dict:
    """:func:`sweep_flow` on a DaskTaskRunner: an existing scheduler at ``dask_address``, else a local
    cluster of ``workers`` processes with one thread each."""
    from prefect_dask import DaskTaskRunner

    runner = DaskTaskRunner(address=dask_address) if dask_address else DaskTaskRunner(
        cluster_kwargs={"n_workers": workers, "threads_per_worker": 1, "processes": True, "dashboard_address": None})
    with shared_api():
        return sweep_flow.with_options(task_runner=runner)(scenario=scenario, settings=settings, **inputs)
