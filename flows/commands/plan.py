"""``dtnplan plan``: solve one scenario's MILP once (no radio iteration) as a run, and print the plan's summary.

The run folder is the flow's (manifest, tables, figures, terrain; flows.plan_flow.plan_single_run),
made without Prefect: ``dtnplan inspect``, ``export`` and ``audit`` read it like any run.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
import sys
from pathlib import Path

from .common import add_deterministic, add_scenario_and_terrain


def add_parser(sub) -> None:
    p = sub.add_parser("plan", help="solve a scenario's MILP once and check the plan (a run, no radio loop)",
                       description="Build the paper's MILP for a scenario over the terrain, solve it with HiGHS, pass "
                                   "the plan through the independent checker and analyse its links with ITM, as a run "
                                   "folder that inspect, export and audit read (no Prefect, no radio loop).")
    add_scenario_and_terrain(p)
    p.add_argument("--local-metric", action="store_true", help="the DEM has no CRS: its coordinates are ENU metres")
    p.add_argument("--time-limit", type=float, help="seconds (default: the scenario's solver.time_limit_s)")
    p.add_argument("--threads", type=int)
    add_deterministic(p)
    p.add_argument("--plain", action="store_true", help="cold solve, without the constructed start")
    p.add_argument("--run-id", help="name of the run folder (default: time and a random suffix)")
    p.add_argument("--out", type=Path, help="the run folder (default: artifacts/runs/<run id>)")
    p.add_argument("--mps", type=Path, help="also copy the model, as an MPS file, here")
    p.add_argument("--json", action="store_true", help="print one JSON summary line, and nothing else")
    p.add_argument("--diagnose-time", type=float, default=10.0, metavar="S",
                   help="seconds per constraint group when an infeasible model is diagnosed after the solve (default 10; "
                        "0: not): only where the solve did not find out within its time limit what its lack "
                        "of a plan means (a solve resumed from a given start)")
    p.add_argument("--workers", type=_worker_count, metavar="N",
                   help="hand the strategy's independent work (a long mission's corridor completions) to a local "
                        "Dask cluster of N worker processes (default: in-process); in deterministic mode the "
                        "plan is the same for any N")
    p.add_argument("--dask-address", help="an existing Dask scheduler for that work, e.g. tcp://HOST:8786")
    p.set_defaults(handler=run)


def _worker_count(text: str) -> int:
    """--workers: a whole number of worker processes, at least 1."""
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"--workers {text!r}: give a whole number of worker processes, at least 1")
    return n


def run(args: argparse.Namespace) -> int:
    from flows.workers import plan_workers
    from planner import StrategyOptions

    strategy = dataclasses.asdict(StrategyOptions.plain()) if args.plain else None
    with plan_workers(args.workers, args.dask_address):
        result = _plan(args, strategy)
    return _report(args, result)


def _plan(args: argparse.Namespace, strategy: dict | None) -> dict:
    from flows.plan_flow import plan_single_run

    return plan_single_run(args.scenario, terrain=args.terrain, origin=args.origin, local_metric=args.local_metric,
                           time_limit_s=args.time_limit, deterministic=args.deterministic, run_id=args.run_id,
                           run_dir=args.out, strategy=strategy, threads=args.threads, diagnose_s=args.diagnose_time,
                           progress=not args.json)


def _report(args: argparse.Namespace, result: dict) -> int:
    from flows.plan_flow import PLANNED
    from flows.runs import load_manifest
    from planner.reporting.tables import read_table
    from planner.scenario.schema import Scenario
    from terrain.atomic import atomic_path

    directory, manifest = load_manifest(result["run_dir"])
    scenario = Scenario.model_validate_json((directory / "scenario.json").read_text())  # as the run planned it
    it = manifest["iterations"][0]
    if args.mps and it["outputs"]["mps"] is None:
        print(f"no MPS file written to {args.mps}: the model is too large to build within the time limit "
              "(solved in corridors around its starts)", file=sys.stderr)
    elif args.mps:
        args.mps.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(args.mps, suffix=".mps") as tmp:
            shutil.copyfile(it["outputs"]["mps"]["path"], tmp)
    s = result["solve"]
    has_plan = result["status"] == PLANNED
    summary = {"scenario": scenario.name, "run_id": result["run_id"], "run_dir": result["run_dir"], **(result["size"] or {}),
               "status": s["status"], "objective": s["objective"], "bound": s["bound"], "gap": s["gap"],
               "first_plan_s": s["first_plan_s"], "solve_s": s["solve_s"], "wall_s": s["wall_s"],
               "deterministic": s["deterministic"], "mission_s": it.get("mission_s"),
               "checker_ok": has_plan and it.get("n_checker_violations") == 0,
               "n_violated_links": it.get("n_violated_links")}
    if manifest.get("diagnosis"):
        summary["likely_causes"] = manifest["diagnosis"]["causes"]
        summary["finding"] = manifest["diagnosis"].get("finding")
    if args.json:
        print(json.dumps(summary))
        return 0 if has_plan else 1
    print(f"status: {s['status']} ({s.get('message', '')})".replace(" ()", ""))
    label = "no plan" if summary.get("finding") else "likely cause"  # the solve's own finding, or a diagnosis
    for line in summary.get("likely_causes", ()):
        print(f"  {label}: {line}")
    if has_plan:
        gap = "-" if s["gap"] is None else f"{100 * s['gap']:.1f} %"
        bound = "-" if s["bound"] is None else round(s["bound"], 2)
        print(f"mission time {it['mission_s']:.0f} s, objective {s['objective']:.2f}, bound {bound}, gap {gap}; "
              f"first plan after {s['first_plan_s']:.1f} s")
        visits = read_table(directory, "visits")
        for task in scenario.tasks:
            rows = visits[visits.task == task.name]
            print(f"  {task.name}: {rows.vehicle.iloc[0] if len(rows) else '-'} at steps {rows.step.tolist()}")
        if it.get("n_checker_violations"):
            import pandas as pd

            violations = pd.read_parquet(it["outputs"]["violations"]["path"])
            print(f"checker violations:\n{violations.to_string()}")
    from planner.reporting.verdict import final_verdict

    links = read_table(directory, "links") if summary["n_violated_links"] is not None else None
    for line in final_verdict(result["status"], read_table(directory, "iterations"), links):
        print(line)
    if summary["n_violated_links"]:
        print("  (one solve: `dtnplan run` iterates R_con until no data-carrying link exceeds L_max)")
    name = result["run_id"] if args.out is None else directory
    print(f"run {result['run_id']}: {directory}  (dtnplan inspect / export / audit {name})")
    return 0 if has_plan else 1
