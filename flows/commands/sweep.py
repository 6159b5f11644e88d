"""``dtnplan sweep SCENARIO --set path=v1,v2 ...``: what-if sweeps, members in parallel on Dask."""

from __future__ import annotations

import argparse

import pandas as pd

from .common import add_run_options, add_scenario_and_terrain, checked_scenario


def add_parser(sub) -> None:
    p = sub.add_parser("sweep", help="plan every combination of parameter values (in parallel on Dask)",
                       description="The cross product of the --set values as one Prefect flow whose members (each "
                                   "the whole plan flow) run in parallel on a local Dask cluster or an existing "
                                   "scheduler; writes artifacts/sweeps/<id>/sweep.parquet and figures.")
    add_scenario_and_terrain(p)
    p.add_argument("--set", dest="settings", action="append", required=True, metavar="PATH=V1,V2",
                   help="a parameter and its values, e.g. communication.t_delay_s=0,10,25 (repeatable; "
                        "vehicles.0.v_max_mps, vehicles.*.buffer_mbit address list items)")
    p.add_argument("--dask-address", help="an existing Dask scheduler, e.g. tcp://HOST:8786 (default: a local cluster)")
    p.add_argument("--workers", type=int, default=2, help="local cluster's worker processes (default 2)")
    add_run_options(p)
    p.add_argument("--sweep-id", help="name of the sweep folder (default: time and a random suffix)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from planner.scenario.variants import members, parse_setting

    scenario = checked_scenario(args)
    variants = members(scenario, [parse_setting(s) for s in args.settings])  # every member valid, before Dask starts
    print(f"{scenario.name}: {len(variants)} members; planning them on "
          f"{args.dask_address or f'a local cluster of {args.workers} workers'} ...", flush=True)
    from flows.sweep_flow import run_sweep

    result = run_sweep(args.scenario, args.settings, dask_address=args.dask_address, workers=args.workers,
                       terrain=args.terrain, origin=args.origin, local_metric=args.local_metric,
                       max_iterations=args.max_iterations, time_limit_s=args.time_limit,
                       deterministic=args.deterministic, sweep_id=args.sweep_id)
    table = pd.read_parquet(result["table"])
    print()
    print(f"sweep {result['sweep_id']}: {result['members']} members; folder {result['folder']}")
    with pd.option_context("display.width", 160, "display.max_columns", 20):
        print(table.drop(columns=["error"]).to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    for row in table[table.status == "failed"].itertuples():
        print(f"member {row.member} failed: {row.error}")
    return 0 if (table.status != "failed").all() else 1
