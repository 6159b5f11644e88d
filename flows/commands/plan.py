"""``dtnplan plan``: solve one scenario's MILP once (no radio iteration) and print the plan's summary."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from planner import SolveOptions, StrategyOptions, load_scenario, plan_once, write_mps
from planner.model.diagnose import diagnose_infeasibility, explain
from planner.model.highs import INFEASIBLE
from planner.scenario.terrain_setup import scenario_dem, scenario_terrain
from tasks.settings import artifacts_root
from terrain.atomic import atomic_path

from .common import add_deterministic, add_scenario_and_terrain


def add_parser(sub) -> None:
    p = sub.add_parser("plan", help="solve a scenario's MILP once and check the plan",
                       description="Build the paper's MILP for a scenario over the terrain, solve it with HiGHS "
                                   "and pass the plan through the independent checker.")
    add_scenario_and_terrain(p)
    p.add_argument("--time-limit", type=float, help="seconds (default: the scenario's solver.time_limit_s)")
    p.add_argument("--threads", type=int)
    add_deterministic(p)
    p.add_argument("--plain", action="store_true", help="cold solve, without the constructed start")
    p.add_argument("--out", type=Path, help="write the plan's tables as Parquet files into this folder")
    p.add_argument("--mps", type=Path, help="also write the model as an MPS file")
    p.add_argument("--json", action="store_true", help="print one JSON summary line")
    p.add_argument("--diagnose-time", type=float, default=10.0, metavar="S",
                   help="seconds per constraint group when an infeasible model is diagnosed (default 10; 0: no diagnosis)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    dem, frame = scenario_dem(scenario, artifacts_root() / "builtin", args.terrain, args.origin)
    grid, tin = scenario_terrain(scenario, dem, frame)
    options = SolveOptions(time_limit_s=args.time_limit or scenario.solver.time_limit_s,
                           mip_gap=scenario.solver.mip_gap, threads=args.threads or scenario.solver.threads,
                           seed=scenario.solver.seed, progress=not args.json,
                           deterministic=scenario.solver.counts_work(args.deterministic))
    if not args.json:
        print(f"{scenario.name}: {len(scenario.vehicles)} UAVs, {len(scenario.tasks)} tasks, N = {scenario.n_steps}, "
              f"TIN {tin.n_triangles} triangles; solving (time limit {options.time_limit_s:g} s, "
              f"{'counted in work: reproducible' if options.deterministic else 'wall clock'}) ...", flush=True)
    result = plan_once(scenario, tin, grid=grid, solve_options=options,
                       strategy=StrategyOptions.plain() if args.plain else None)
    if args.mps:
        write_mps(result.built.model, args.mps)
    causes = None
    if result.solve.status == INFEASIBLE and args.diagnose_time > 0:  # which group, and which inputs, make it so
        if not args.json:
            print(f"the model is infeasible; diagnosing (each constraint group left out in turn, "
                  f"{args.diagnose_time:g} s each) ...", flush=True)
        table = diagnose_infeasibility(result.built.data, time_limit_s=args.diagnose_time,
                                       deterministic=options.deterministic)
        causes = explain(table, scenario)
    s = result.solve
    summary = {"scenario": scenario.name, **result.built.size(), "status": s.status, "objective": s.objective,
               "bound": s.bound, "gap": s.gap, "first_plan_s": s.first_plan_s, "solve_s": s.solve_s,
               "wall_s": s.wall_s, "deterministic": s.deterministic,
               "mission_s": result.plan.mission_s if result.plan else None, "checker_ok": result.checker_ok}
    if causes is not None:
        summary["likely_causes"] = causes
    if args.out and result.plan:
        for name in ("trajectory", "visits", "flows", "buffers", "links"):
            with atomic_path(args.out / f"{name}.parquet") as tmp:
                pq.write_table(pa.Table.from_pandas(getattr(result.plan, name), preserve_index=False), tmp)
    if args.json:
        print(json.dumps(summary))
        return 0 if result.plan else 1
    print(f"status: {s.status} ({s.message})")
    for line in causes or ():
        print(f"  likely cause: {line}")
    if result.plan:
        print(f"mission time {result.plan.mission_s:.0f} s ({result.plan.mission_steps} steps), objective "
              f"{s.objective:.2f}, bound {s.bound if s.bound is None else round(s.bound, 2)}, gap "
              f"{'-' if s.gap is None else f'{100 * s.gap:.1f} %'}; first plan after {s.first_plan_s:.1f} s")
        for task in scenario.tasks:
            rows = result.plan.visits[result.plan.visits.task == task.name]
            print(f"  {task.name}: {rows.vehicle.iloc[0] if len(rows) else '-'} at steps {rows.step.tolist()}")
        print("checker: " + ("every constraint holds" if result.checker_ok else
                             f"{len(result.violations)} violations\n{result.violations.to_string()}"))
        if args.out:
            print(f"tables written to {args.out}")
    return 0 if result.plan else 1
