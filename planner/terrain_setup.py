"""The terrain a scenario is planned over: its box of the DEM on the ENU grid, and the TIN of it."""

from __future__ import annotations

from pathlib import Path

from terrain import Box, EnuFrame, TerrainGrid, Tin, build_tin, load_terrain

from .scenario import Scenario


def scenario_terrain(scenario: Scenario, dem_path: str | Path, frame: EnuFrame, **ingest) -> tuple[TerrainGrid, Tin]:
    """Ingest ``dem_path`` over the scenario's box (10)-(11) and build the TIN its ``tin`` options ask for."""
    lim = scenario.limits
    grid = load_terrain(dem_path, frame, Box(lim.x_min_m, lim.x_max_m, lim.y_min_m, lim.y_max_m),
                        scenario.tin.cell_m, **ingest)
    return grid, build_tin(grid, scenario.tin.max_error_m, scenario.tin.max_triangles)
