"""The terrain a scenario is planned over: its box of the DEM on the ENU grid, and the TIN of it."""

from __future__ import annotations

from pathlib import Path

from planner.scenario.schema import Scenario, ScenarioError, TerrainSource
from planner.scenario.tin_budget import scenario_tin
from planner.scenario.tin_focus import between_steps_m, scenario_focus
from terrain import (BUILTIN_FRAME, Box, DemCoverageError, EnuFrame, TerrainGrid, Tin, build_tin, builtin_dem_path,
                     load_terrain)
from terrain.builtin import RELIEFS, relief_named
from terrain.samples import JACKSBORO_FRAME, jacksboro_dem_path


def scenario_terrain(scenario: Scenario, dem_path: str | Path, frame: EnuFrame, **ingest) -> tuple[TerrainGrid, Tin]:
    """Ingest ``dem_path`` over the scenario's box (10)-(11) and build the TIN its ``tin`` options ask for
    (planner.scenario.tin_budget.scenario_tin: "auto" picks the budget; a budget too small is refused)."""
    lim = scenario.limits
    box = Box(lim.x_min_m, lim.x_max_m, lim.y_min_m, lim.y_max_m)
    try:
        grid = load_terrain(dem_path, frame, box, scenario.tin.cell_m, **ingest)
    except DemCoverageError as exc:  # the box is the scenario's: name it
        raise ScenarioError(f"the flight box x [{box.x_min_m:.0f}, {box.x_max_m:.0f}] m, y [{box.y_min_m:.0f}, "
                            f"{box.y_max_m:.0f}] m around the origin ({frame.lat_deg:.6f}, {frame.lon_deg:.6f}) "
                            f"reaches beyond the DEM {dem_path}: {exc}; shrink limits or give a DEM that covers it",
                            field="limits", value=box.as_tuple()) from None
    focus = scenario_focus(scenario, grid)
    between = between_steps_m(scenario)
    return grid, scenario_tin(scenario, lambda budget, max_error_m=None: build_tin(
        grid, scenario.tin.max_error_m if max_error_m is None else max_error_m, budget, focus=focus,
        between_steps_m=between))


def scenario_dem(scenario: Scenario, directory: str | Path, dem: str | Path | None = None,
                 origin: tuple[float, float, float] | None = None) -> tuple[Path, EnuFrame]:
    """The DEM file and ENU frame a scenario is planned over: ``dem`` and ``origin`` where given (a
    user's command line), else the scenario's ``terrain`` table. The built-in and sample DEMs are
    written into ``directory`` when missing. A scenario whose positions were given in geographic form
    was converted over its own terrain, so another DEM or origin is refused (ScenarioError)."""
    if scenario.geographic and (dem is not None or origin is not None):
        raise ScenarioError("the scenario gives positions in geographic form, converted into ENU over its own "
                            f"[terrain] (DEM {scenario.geographic['dem']}, origin {scenario.geographic['frame']['lat_deg']:g}, "
                            f"{scenario.geographic['frame']['lon_deg']:g}); another --terrain or --origin would move "
                            "them: change the scenario's [terrain] table instead", field="terrain")
    return dem_and_frame(scenario.terrain, directory, dem, origin)


def dem_and_frame(source: TerrainSource, directory: str | Path, dem: str | Path | None = None,
                  origin: tuple[float, float, float] | None = None) -> tuple[Path, EnuFrame]:
    """The DEM file and ENU frame of a ``terrain`` table, ``dem`` and ``origin`` overriding it (see
    :func:`scenario_dem`)."""
    frame = EnuFrame(*origin) if origin else None
    if dem is not None and (str(dem) in RELIEFS or str(dem).startswith("builtin:")):
        try:
            relief_named(str(dem))
        except ValueError as exc:
            raise ScenarioError(str(exc), field="--terrain", value=str(dem)) from None
        return builtin_dem_path(directory, name=str(dem)), frame or BUILTIN_FRAME
    if dem is not None:
        return Path(dem), frame or _origin(source) or BUILTIN_FRAME
    if source.dem in RELIEFS:
        return builtin_dem_path(directory, name=source.dem), frame or _origin(source) or BUILTIN_FRAME
    if source.dem == "sample:jacksboro":
        return jacksboro_dem_path(directory), frame or _origin(source) or JACKSBORO_FRAME
    return Path(source.dem), frame or _origin(source)


def _origin(source: TerrainSource) -> EnuFrame | None:
    if source.origin_lat_deg is None:
        return None
    return EnuFrame(source.origin_lat_deg, source.origin_lon_deg, source.origin_h_m)
