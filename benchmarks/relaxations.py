"""Which constraint groups keep a scenario from a shorter mission (issue 11): feasibility of the
horizon cut to ``--steps`` steps with groups of the model left out, HiGHS alone, one solve each.

    python benchmarks/relaxations.py [--scenario three-uav] [--steps 24] [--drop collision --drop terrain
                                     --drop collision,terrain] [--time-limit 280]

A plan with a group left out but none with it says that group is what the mission bound (which
relaxes terrain and collision) misses; "no_plan" means undecided within the limit. Prints one line
per relaxation: the groups left out, the status, the seconds.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from planner import PlannerData, SolveOptions, build_model, load_scenario, solve_model  # noqa: E402
from planner.scenario.terrain_setup import scenario_dem, scenario_terrain  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="three-uav")
    parser.add_argument("--steps", type=int, default=24, help="the horizon cut to this many steps (e.g. the mission bound)")
    parser.add_argument("--drop", action="append", help="groups left out, comma-separated (repeatable; default: "
                                                        "collision, terrain, and both)")
    parser.add_argument("--time-limit", type=float, default=280.0, help="seconds per solve")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    with tempfile.TemporaryDirectory() as tmp:
        grid, tin = scenario_terrain(scenario, *scenario_dem(scenario, tmp))
    cut = scenario.model_copy(update={"horizon_s": args.steps * scenario.dt_s})
    for drop in args.drop or ("collision", "terrain", "collision,terrain"):
        skip = tuple(g for g in drop.split(",") if g)
        built = build_model(PlannerData(cut, tin), skip_groups=skip)
        t0 = time.perf_counter()
        result = solve_model(built.model, SolveOptions(time_limit_s=args.time_limit, mip_gap=1.0, progress=False,
                                                       highs_options={"mip_max_improving_sols": 1}))
        print(f"{scenario.name}, {args.steps} steps, without {'+'.join(skip) or 'nothing'}: {result.status} "
              f"after {time.perf_counter() - t0:.1f} s", flush=True)


if __name__ == "__main__":
    main()
