"""The lower bounds the strategy starts from, per scenario: the mission bound on eta
(planner.bounds.mission) and the turns' bound on J (planner.bounds.turns), with their costs.

    python benchmarks/bounds.py [--scenario three-uav ...]

Prints one line per scenario: UAVs x tasks, the least mission [steps], the J_acc bound at that
mission, the bound on J, whether every search was exact, and the seconds each bound took (fresh data,
one run each). Compare the bound on J with an incumbent from benchmarks/milp.py: their ratio is the
gap the strategy can report.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from planner import PlannerData, load_scenario  # noqa: E402
from planner.bounds.mission import mission_lower_bound  # noqa: E402
from planner.bounds.turns import objective_lower_bound  # noqa: E402
from planner.scenario.terrain_setup import scenario_dem, scenario_terrain  # noqa: E402

SCENARIOS = ("paper-s0", "paper-s1", "paper-s2", "three-uav", "mixed-fleet", "four-uav", "two-bases", "no-fly",
             "long-horizon", "ridge-valley", "geo-powerline")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", action="append", help="a scenario name or file (repeatable; default: all)")
    args = parser.parse_args()
    print(f"{'scenario':<14} {'fleet':>6} {'eta':>4} {'J_acc >=':>9} {'J >=':>9} {'exact':>5} {'eta s':>6} {'turns s':>7}")
    for name in args.scenario or SCENARIOS:
        scenario = load_scenario(name)
        with tempfile.TemporaryDirectory() as tmp:
            _, tin = scenario_terrain(scenario, *scenario_dem(scenario, tmp))
        data = PlannerData(scenario, tin)
        t0 = time.perf_counter()
        eta = mission_lower_bound(data).eta_steps
        t1 = time.perf_counter()
        bound = objective_lower_bound(data)
        t2 = time.perf_counter()
        fleet = f"{len(scenario.vehicles)}x{len(scenario.tasks)}"
        print(f"{scenario.name:<14} {fleet:>6} {eta:>4} {bound.acceleration:>9.2f} {bound.objective:>9.2f} "
              f"{'yes' if bound.exact else 'no':>5} {t1 - t0:>6.2f} {t2 - t1:>7.2f}", flush=True)


if __name__ == "__main__":
    main()
