"""Terrain stage: DEM ingest into a local ENU frame, height and profile queries, and the TIN.

A plain library: it knows nothing of Prefect or of the planner.
"""

from .builtin import BUILTIN_BOX, BUILTIN_FRAME, BUILTIN_SEED, builtin_dem_path, write_builtin_dem
from .errors import (
                     DemCoverageError,
                     DemCrsError,
                     DemNodataError,
                     DemReadError,
                     DtnplanError,
                     TerrainError,
                     TerrainInputError,
                     TerrainQueryError,
                     VoidFilledWarning,
)
from .frame import Box, EnuFrame
from .geotiff import read_grid_geotiff, write_grid_geotiff
from .grid import DemSource, TerrainGrid
from .ingest import dem_centre, dem_enu_extent, dem_resolution_m, load_terrain
from .profiles import Profiles, terrain_profiles
from .tin import Tin, build_tin

__all__ = [
    "BUILTIN_BOX", "BUILTIN_FRAME", "BUILTIN_SEED", "Box", "DemCoverageError", "DemCrsError",
    "DemNodataError", "DemReadError", "DemSource", "DtnplanError", "EnuFrame", "Profiles", "TerrainError",
    "TerrainInputError",
    "TerrainGrid", "TerrainQueryError", "Tin", "VoidFilledWarning", "build_tin", "builtin_dem_path",
    "dem_centre", "dem_enu_extent", "dem_resolution_m", "load_terrain", "read_grid_geotiff", "terrain_profiles",
    "write_builtin_dem", "write_grid_geotiff",
]
