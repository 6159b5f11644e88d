"""Shared fixtures: real and synthetic DEM files written for the tests."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib import cbook
from rasterio.crs import CRS

from terrain.geotiff import write_geotiff

JACKSBORO_CELL_DEG = 3.0 / 3600.0


@pytest.fixture(scope="session")
def jacksboro_tif(tmp_path_factory):
    """matplotlib's real DEM of the Jacksboro fault (Tennessee) as an EPSG:4326 GeoTIFF, 3'' cells."""
    data = cbook.get_sample_data("jacksboro_fault_dem.npz")
    elevation = data["elevation"].astype(np.float32)
    north = max(float(data["ymin"]), float(data["ymax"]))
    west = float(data["xmin"])
    assert abs(float(data["dx"]) - JACKSBORO_CELL_DEG) < 1e-12
    path = tmp_path_factory.mktemp("dem") / "jacksboro.tif"
    write_geotiff(path, elevation, north_up(west, north, JACKSBORO_CELL_DEG, JACKSBORO_CELL_DEG),
                  CRS.from_epsg(4326), nodata=-32768.0)
    return path


@pytest.fixture(scope="session")
def jacksboro_array():
    data = cbook.get_sample_data("jacksboro_fault_dem.npz")
    north = max(float(data["ymin"]), float(data["ymax"]))
    return data["elevation"].astype(float), float(data["xmin"]), north


def north_up(west: float, north: float, cell_x: float, cell_y: float):
    """A north-up affine transform (rasterio's from_origin, without its deprecated operator)."""
    from affine import Affine

    return Affine(cell_x, 0.0, west, 0.0, -cell_y, north)


@pytest.fixture(scope="session")
def flat_terrain():
    """(grid, TIN) of the tiny tests' flat terrain (tests/planner/tiny.py)."""
    from tests.planner.tiny import flat_grid, flat_tin

    grid = flat_grid()
    return grid, flat_tin(grid)
