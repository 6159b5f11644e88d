"""``dtnplan run``: the main job, the whole planning flow with its radio loop, reports and figures."""

from __future__ import annotations

import argparse

import pandas as pd

from .common import add_run_options, add_scenario_and_terrain, checked_scenario


def add_parser(sub) -> None:
    p = sub.add_parser("run", help="plan a scenario: MILP and radio loop, reports, figures (the main job)",
                       description="Run the plan flow: DEM ingest, TIN, then MILP solve, ITM link analysis and "
                                   "R_con tightening until every data-carrying link meets L_max.")
    add_scenario_and_terrain(p)
    add_run_options(p)
    p.add_argument("--run-id", help="name of the run folder (default: time and a random suffix)")
    p.add_argument("--verbose", action="store_true",
                   help="also Prefect's lines about its run states ('Finished in state Completed()', ...)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    checked_scenario(args)  # bad input fails here, before Prefect starts
    from flows import log_filters
    from flows.plan_flow import plan_flow

    log_filters.show_state_lines(args.verbose)
    from planner.loop.stopping import WITH_PLAN
    from planner.reporting.tables import read_table

    result = plan_flow(scenario=args.scenario, terrain=args.terrain, origin=args.origin,
                       local_metric=args.local_metric, max_iterations=args.max_iterations,
                       time_limit_s=args.time_limit, deterministic=args.deterministic, run_id=args.run_id)
    iterations = read_table(result["run_dir"], "iterations")
    print()
    print(f"run {result['run_id']}: {result['status']} after {result['iterations']} iteration(s)")
    print(f"folder: {result['run_dir']}")
    with pd.option_context("display.width", 120, "display.max_columns", 20):
        print(iterations.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    print("reports: trajectory, visits, links, flows, buffers, iterations (.parquet); figures/*.png; manifest.json")
    from planner.reporting.verdict import final_verdict

    for line in final_verdict(result["status"], iterations, read_table(result["run_dir"], "links")):
        print(line)
    return 0 if result["status"] in WITH_PLAN else 1
