"""The terrain model at line scale: TIN, model size and the plan's height above the ground, per box size.

    python benchmarks/line_terrain.py [--sizes 2.4 5 10] [--time-limit 120] [--no-solve] [--out DIR]

The boxes are cut from the ``jacksboro-line`` example (a 12 km line over the real Jacksboro DEM, three
UAVs, every waypoint 150 m above the ground, d_TIN 100 m, N = 120 at dt 5 s): a box of the given
width (km) around the base, with the waypoints inside it. Per box and terrain formulation ("log-local":
dtnplan's, planner.model.terrain_sets; "paper": one binary per triangle, every triangle at every step):
the "auto" TIN's triangles, largest lift and largest height above the DEM, the seconds to ingest and
choose the TIN (what ``dtnplan scenario check`` spends on it), the terrain group's binaries and
constraints, and the model's build seconds (the paper's model is not built past 200 000 terrain
binaries: its counts come from the index sets). With a solve (dtnplan's formulation only): the plan's
status and mission, and along the planned trajectory the TIN's height above the DEM (largest, median)
and the plan's height above the ground (lowest, median). One JSON line per row follows the table.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from planner import FormulationOptions, PlannerData, SolveOptions, build_model, load_scenario, plan_once  # noqa: E402
from planner.model.build import terrain_binaries  # noqa: E402
from planner.scenario.terrain_setup import scenario_dem, scenario_terrain  # noqa: E402

FORMULATIONS = {"log-local": FormulationOptions(),
                "paper": FormulationOptions(terrain_encoding="one-hot", terrain_local_triangles=False)}
#: the paper's formulation is counted, not built, above this many terrain binaries
BUILD_AT_MOST = 200_000


def box_scenario(scenario, width_km: float):
    """The scenario cut to a box ``width_km`` wide (and as much of the full box's height) around the
    base station, with the waypoints inside it (tasks left empty are dropped)."""
    base = np.asarray(scenario.base_stations[0].position_m)
    lim = scenario.limits
    half = width_km * 500.0
    full_w, full_h = lim.x_max_m - lim.x_min_m, lim.y_max_m - lim.y_min_m
    half_h = min(full_h / 2, half * full_h / full_w) if half * 2 < full_w else full_h / 2
    x0, x1 = max(lim.x_min_m, base[0] - half), min(lim.x_max_m, base[0] + half)
    y0, y1 = max(lim.y_min_m, base[1] - half_h), min(lim.y_max_m, base[1] + half_h)
    tasks = []
    for t in scenario.tasks:
        inside = [w for w in t.waypoints_m if x0 <= w[0] <= x1 and y0 <= w[1] <= y1]
        if inside:
            tasks.append(t.model_copy(update={"waypoints_m": inside}))
    limits = lim.model_copy(update={"x_min_m": x0, "x_max_m": x1, "y_min_m": y0, "y_max_m": y1})
    return scenario.model_copy(update={"tasks": tasks, "limits": limits, "geographic": None})


def terrain_rows(data, name: str) -> dict:
    """Terrain binaries and constraints of ``data``'s model, and its build seconds (None past BUILD_AT_MOST)."""
    bits = terrain_binaries(data)
    sets = data.terrain_sets.values()
    one_hot = data.options.terrain_encoding == "one-hot"
    constraints = sum(5 + len(s.vertices) + (0 if one_hot else s.n_bits) for s in sets)
    row = {"formulation": name, "terrain_binaries": bits, "terrain_constraints": constraints,
           "terrain_continuous": sum(len(s.vertices) + (0 if one_hot else len(s.triangles)) for s in sets),
           "build_s": None, "binaries": None}
    if bits <= BUILD_AT_MOST:
        t0 = time.perf_counter()
        built = build_model(data)
        row["build_s"] = round(time.perf_counter() - t0, 1)
        row["binaries"] = built.size()["binaries"]
    return row


def along_plan(plan, tin, grid) -> dict:
    traj = plan.trajectory[~plan.trajectory.landed | (plan.trajectory.step == 0)]
    x, y, z = traj.x_m.to_numpy(), traj.y_m.to_numpy(), traj.z_m.to_numpy()
    ground = grid.height_at(x, y)
    above = tin.height_at(x, y) - ground
    return {"tin_above_dem_max_m": round(float(np.nanmax(above)), 1),
            "tin_above_dem_median_m": round(float(np.nanmedian(above)), 1),
            "agl_min_m": round(float(np.min(z - ground)), 1), "agl_median_m": round(float(np.median(z - ground)), 1)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=float, nargs="+", default=[2.4, 5.0, 10.0], help="box widths [km]")
    parser.add_argument("--scenario", default="jacksboro-line")
    parser.add_argument("--time-limit", type=float, default=120.0, help="seconds per solve (default 120)")
    parser.add_argument("--no-solve", action="store_true", help="sizes only")
    parser.add_argument("--out", type=Path, default=Path("artifacts/benchmarks"))
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        full = load_scenario(args.scenario, tmp)
        for size in args.sizes:
            sc = box_scenario(full, size)
            t0 = time.perf_counter()
            grid, tin = scenario_terrain(sc, *scenario_dem(full, tmp))
            tin_s = time.perf_counter() - t0
            common = {"box_km": size, "box_m": [round(sc.limits.x_max_m - sc.limits.x_min_m),
                                                 round(sc.limits.y_max_m - sc.limits.y_min_m)],
                      "waypoints": sum(len(t.waypoints_m) for t in sc.tasks), "triangles": tin.n_triangles,
                      "max_lift_m": round(tin.max_lift_m, 1), "max_above_dem_m": round(tin.max_above_m, 1),
                      "terrain_s": round(tin_s, 1)}
            for name, options in FORMULATIONS.items():
                data = PlannerData(sc, tin, options=options)
                row = {**common, **terrain_rows(data, name)}
                if name == "log-local" and not args.no_solve:
                    result = plan_once(sc, tin, grid=grid, formulation=options,
                                       solve_options=SolveOptions(time_limit_s=args.time_limit, progress=False))
                    row.update(status=result.solve.status, mission_s=None if result.plan is None else result.plan.mission_s,
                               gap=result.solve.gap, checker_ok=result.checker_ok if result.plan is not None else None)
                    if result.plan is not None:
                        row.update(along_plan(result.plan, tin, grid))
                rows.append(row)
                print(json.dumps(row), flush=True)
    cols = ["box_km", "formulation", "triangles", "max_lift_m", "max_above_dem_m", "terrain_s", "terrain_binaries",
            "terrain_constraints", "build_s", "status", "mission_s", "tin_above_dem_max_m", "agl_min_m", "agl_median_m"]
    print()
    print(" ".join(f"{c:>14}" for c in cols))
    for r in rows:
        print(" ".join(f"{str(r.get(c, '')):>14}" for c in cols))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "line_terrain.json").write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
