"""Every check of a scenario short of a solve (``dtnplan scenario check``, and ``dtnplan run`` before
its flow starts): schema and radio (at load), then over its terrain the TIN budget and the clearance
of every start, waypoint and landing (planner.scenario.tin_budget, planner.scenario.clearance), the horizon, and the
model's size (planner.model.build). Each failure is a ScenarioError naming the field and value."""

from __future__ import annotations

from pathlib import Path

from planner.model.build import check_horizon, check_size, estimated_binaries, terrain_binaries
from planner.model.data import PlannerData
from planner.scenario.clearance import check_clearance, check_ground
from planner.scenario.geographic import as_written
from planner.scenario.schema import Scenario, ScenarioError, free_space_range_m
from planner.scenario.terrain_setup import scenario_dem, scenario_terrain


def require_communication(scenario: Scenario, source: str | None = None) -> None:
    """ScenarioError (field communication) for a scenario without a communication section: it has no
    radio loop to run (``source``, the name or file the user gave, is named in the hint)."""
    if scenario.communication is None:
        raise ScenarioError(f"scenario {scenario.name!r} has no communication section, so there is no radio loop to "
                            f"run; solve it once with `dtnplan plan {source or scenario.name}`", field="communication")


def check_scenario(scenario: Scenario, directory: str | Path, dem=None, origin=None, **ingest) -> dict:
    """Run every check; the summary of what was found (raises ScenarioError, or the terrain's errors
    for a DEM that cannot be read, at the first failure). An error on a position the user wrote in
    geographic form or in a GIS file also names it as written (planner.scenario.geographic.as_written)."""
    try:
        return _check_scenario(scenario, directory, dem, origin, **ingest)
    except ScenarioError as exc:
        raise as_written(scenario, exc) from None


def _check_scenario(scenario: Scenario, directory, dem, origin, **ingest) -> dict:
    dem_path, frame = scenario_dem(scenario, directory, dem, origin)
    grid, tin = scenario_terrain(scenario, dem_path, frame, **ingest)
    data = PlannerData(scenario, tin)
    check_ground(scenario, grid)
    check_size(data)
    check_horizon(data)
    check_clearance(data)
    out = {"scenario": scenario.name, "vehicles": len(scenario.vehicles), "tasks": len(scenario.tasks),
           "base_stations": len(scenario.base_stations), "steps": data.n, "dem": str(dem_path),
           "origin": [grid.frame.lat_deg, grid.frame.lon_deg, grid.frame.h_m],
           "geoid_undulation_m": grid.frame.geoid_undulation_m, "grid_nodes": list(grid.shape[::-1]),
           "tin_triangles": tin.n_triangles, "tin_max_lift_m": tin.max_lift_m, "tin_max_above_dem_m": tin.max_above_m,
           "tin_max_above_dem_in_focus_m": tin.summary()["max_above_focus_m"], "tin_focus_m": scenario.tin.focus_m,
           "estimated_binaries": estimated_binaries(data), "terrain_binaries": terrain_binaries(data),
           "max_binaries": scenario.solver.max_binaries}
    if scenario.communication is not None:
        out["free_space_reach_m"] = free_space_range_m(scenario.communication.l_max_db, scenario.radio.f_mhz)
        out["r_con_initial_m"] = scenario.communication.r_con_initial_m
    return out
