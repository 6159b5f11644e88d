"""``dtnplan schedule SCENARIO --cron``: serve the plan flow as a scheduled deployment.

Schedules need a long-running Prefect server (``prefect server start``, with PREFECT_API_URL set for
this command); the temporary local server cannot run them. The deployment is served by this process
(``prefect.serve``): the simplest thing a team runs, one process per planning station, with no work
pool or worker to keep alive; each run is the same flow ``dtnplan run`` runs, with the same inputs,
recorded as the deployment's parameters (the scenario and DEM as absolute paths, so the served
process finds them whatever its folder). ``prefect deployment run dtnplan-plan/<name>`` starts a run
at once.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import CommandError
from .common import add_run_options, add_scenario_and_terrain, checked_scenario


def add_parser(sub) -> None:
    p = sub.add_parser("schedule", help="serve scheduled re-planning runs against a Prefect server")
    add_scenario_and_terrain(p)
    p.add_argument("--cron", required=True, help='cron expression, e.g. "0 5 * * *" (05:00 every day)')
    p.add_argument("--name", help="deployment name (default: replan-<scenario>)")
    add_run_options(p)
    p.set_defaults(handler=run)


def deployment_parameters(scenario: str, terrain: str | None = None, origin=None, local_metric: bool = False,
                          max_iterations: int = 6, time_limit_s: float | None = None,
                          deterministic: bool | None = None) -> dict:
    """The plan flow's parameters for a scheduled run: what ``dtnplan run`` would pass, with the
    scenario (a name, or a file made absolute) and the DEM file as absolute paths."""
    from planner.scenario.files import find_scenario
    from terrain.builtin import RELIEFS

    path = Path(scenario)
    name = str(find_scenario(scenario).resolve()) if (path.suffix or path.exists()) else scenario
    find_scenario(name)  # an unknown name fails here, not at the first scheduled run
    builtin = terrain in RELIEFS
    if terrain is not None and not builtin and not Path(terrain).exists():
        raise CommandError(f"--terrain {terrain}: DEM file not found")
    return {"scenario": name, "terrain": terrain if terrain is None or builtin else str(Path(terrain).resolve()),
            "origin": None if origin is None else [float(v) for v in origin], "local_metric": bool(local_metric),
            "max_iterations": int(max_iterations), "time_limit_s": None if time_limit_s is None else float(time_limit_s),
            "deterministic": None if deterministic is None else bool(deterministic)}


def build_deployment(scenario: str, cron: str, name: str | None = None, **inputs):
    """The plan flow's deployment on ``cron`` with :func:`deployment_parameters` of ``inputs``."""
    from flows.plan_flow import plan_flow

    parameters = deployment_parameters(scenario, **inputs)
    return plan_flow.to_deployment(name=name or f"replan-{Path(scenario).stem}", cron=cron, parameters=parameters)


def run(args: argparse.Namespace) -> int:
    import os

    if not os.environ.get("PREFECT_API_URL"):
        raise CommandError("scheduled runs need a running Prefect server: start one with `prefect server start` "
                           "and set PREFECT_API_URL (e.g. http://127.0.0.1:4200/api)")
    checked_scenario(args)  # a scenario that cannot run is refused now, not at its first scheduled time
    from prefect import serve

    deployment = build_deployment(args.scenario, args.cron, args.name, terrain=args.terrain, origin=args.origin,
                                  local_metric=args.local_metric, max_iterations=args.max_iterations,
                                  time_limit_s=args.time_limit, deterministic=args.deterministic)
    print(f"serving {deployment.name} on cron {args.cron!r} with {deployment.parameters}; Ctrl-C stops", flush=True)
    serve(deployment)
    return 0
