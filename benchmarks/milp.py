"""The paper's Scenarios 0, 1 and 2 on the built-in terrain: model size, build and solve figures.

    python benchmarks/milp.py [--scenario paper-s1] [--time-limit 600] [--threads 1]

Prints a table and, per scenario, one JSON line with the keys scenario, binaries, continuous,
constraints, build_s, first_feasible_s, incumbent, bound, gap, mission_s, checker_ok (null where there
is no plan). This is the plain formulation with HiGHS from a cold start.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from planner import PlannerData, SolveOptions, build_model, extract_plan, load_scenario, solve_model, verify_plan  # noqa: E402
from terrain import BUILTIN_FRAME, build_tin, builtin_dem_path, load_terrain  # noqa: E402

SCENARIOS = ("paper-s0", "paper-s1", "paper-s2")


def terrain_for(scenario, directory):
    lim = scenario.limits
    from terrain import Box

    grid = load_terrain(builtin_dem_path(directory), BUILTIN_FRAME, Box(lim.x_min_m, lim.x_max_m, lim.y_min_m,
                                                                         lim.y_max_m), scenario.tin.cell_m)
    return grid, build_tin(grid, scenario.tin.max_error_m, scenario.tin.max_triangles)


def run(name: str, time_limit_s: float, threads: int, progress: bool, directory) -> dict:
    scenario = load_scenario(name)
    grid, tin = terrain_for(scenario, directory)
    data = PlannerData(scenario, tin)
    built = build_model(data)
    size = built.size()
    result = solve_model(built.model, SolveOptions(time_limit_s=time_limit_s, mip_gap=scenario.solver.mip_gap,
                                                   threads=threads, seed=scenario.solver.seed, progress=progress))
    checker_ok = mission_s = None
    if result.has_plan:
        plan = extract_plan(built)
        checker_ok = bool(verify_plan(scenario, plan, tin=tin, grid=grid, r_con_m=data.r_con_m).empty)
        mission_s = plan.mission_s
    return {"scenario": name, **size, "build_s": round(built.build_s, 3), "first_feasible_s": result.first_plan_s,
            "incumbent": result.objective, "bound": result.bound, "gap": result.gap, "mission_s": mission_s,
            "checker_ok": checker_ok, "status": result.status}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", choices=SCENARIOS, action="append", help="run only this scenario (repeatable)")
    parser.add_argument("--time-limit", type=float, default=600.0, help="seconds per solve (default 600)")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--quiet", action="store_true", help="no progress lines while solving")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.scenario or SCENARIOS:
            print(f"{name}: building and solving (time limit {args.time_limit:g} s) ...", flush=True)
            rows.append(run(name, args.time_limit, args.threads, not args.quiet, tmp))
    fmt = lambda v, spec: "-" if v is None else format(v, spec)  # noqa: E731
    print(f"\n{'scenario':10} {'binaries':>8} {'contin.':>8} {'constr.':>8} {'build s':>8} {'1st plan s':>10} "
          f"{'incumbent':>10} {'bound':>10} {'gap':>7} {'mission s':>9} {'checker':>7}")
    for r in rows:
        print(f"{r['scenario']:10} {r['binaries']:8d} {r['continuous']:8d} {r['constraints']:8d} {r['build_s']:8.2f} "
              f"{fmt(r['first_feasible_s'], '10.1f')} {fmt(r['incumbent'], '10.1f')} {fmt(r['bound'], '10.1f')} "
              f"{fmt(None if r['gap'] is None else 100 * r['gap'], '6.1f')}% {fmt(r['mission_s'], '9.0f')} "
              f"{'-' if r['checker_ok'] is None else ('ok' if r['checker_ok'] else 'FAIL'):>7}")
    for r in rows:
        print(json.dumps({k: r[k] for k in ("scenario", "binaries", "continuous", "constraints", "build_s",
                                             "first_feasible_s", "incumbent", "bound", "gap", "mission_s",
                                             "checker_ok")}))


if __name__ == "__main__":
    main()
