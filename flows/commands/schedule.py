"""``dtnplan schedule SCENARIO --cron``: serve the plan flow as a scheduled deployment.

Schedules need a long-running Prefect server (``prefect server start``, with PREFECT_API_URL set for
this command); the temporary local server cannot run them.
"""

from __future__ import annotations

import argparse

from ..errors import CommandError


def add_parser(sub) -> None:
    p = sub.add_parser("schedule", help="serve scheduled re-planning runs against a Prefect server")
    p.add_argument("scenario", help="scenario name or file")
    p.add_argument("--cron", required=True, help='cron expression, e.g. "0 5 * * *" (05:00 every day)')
    p.add_argument("--name", help="deployment name (default: replan-<scenario>)")
    p.add_argument("--terrain", help="DEM file (default: the built-in terrain)")
    p.add_argument("--max-iterations", type=int, default=6)
    p.set_defaults(handler=run)


def build_deployment(scenario: str, cron: str, name: str | None = None, terrain: str | None = None,
                     max_iterations: int = 6):
    from flows.plan_flow import plan_flow

    return plan_flow.to_deployment(name=name or f"replan-{scenario}", cron=cron,
                                   parameters={"scenario": scenario, "terrain": terrain,
                                               "max_iterations": max_iterations})


def run(args: argparse.Namespace) -> int:
    import os

    from prefect import serve

    if not os.environ.get("PREFECT_API_URL"):
        raise CommandError("scheduled runs need a running Prefect server: start one with `prefect server start` "
                         "and set PREFECT_API_URL (e.g. http://127.0.0.1:4200/api)")
    deployment = build_deployment(args.scenario, args.cron, args.name, args.terrain, args.max_iterations)
    print(f"serving {deployment.name} on cron {args.cron!r}; Ctrl-C stops")
    serve(deployment)
    return 0
