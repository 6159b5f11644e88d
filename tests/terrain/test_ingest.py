"""DEM ingest on real data (matplotlib's Jacksboro DEM) and on written SRTM tiles."""

import warnings

import numpy as np
import pytest
import rasterio
from scipy.interpolate import RegularGridInterpolator

from terrain import (
    Box,
    DemCoverageError,
    DemCrsError,
    DemNodataError,
    DemReadError,
    EnuFrame,
    VoidFilledWarning,
    load_terrain,
    read_grid_geotiff,
    write_grid_geotiff,
)
from terrain.geotiff import write_geotiff
from tests.conftest import north_up as from_origin

from . import reference_geodesy as ref

JACKSBORO_ORIGIN = EnuFrame(36.59, -84.25, 300.0)


def test_real_dem_heights_match_an_independent_resampling(jacksboro_tif, jacksboro_array):
    elevation, west, north = jacksboro_array
    box = Box(-8000, 8000, -6000, 7000)
    grid = load_terrain(jacksboro_tif, JACKSBORO_ORIGIN, box, cell_m=250.0)
    # independent path: hand-written ENU -> geodetic of each node at its ground z, then SciPy's
    # bilinear interpolation over the DEM's sample centres in (lat, lon)
    cell = 3 / 3600
    rows, cols = elevation.shape
    lats = north - (np.arange(rows) + 0.5) * cell
    lons = west + (np.arange(cols) + 0.5) * cell
    interp = RegularGridInterpolator((lats[::-1], lons), elevation[::-1])
    gx, gy = np.meshgrid(grid.x_m, grid.y_m)
    enu = np.stack([gx, gy, grid.z_m], axis=-1)
    # heights in the DEM's datum are ellipsoidal heights less the geoid undulation N at the origin
    n_m = grid.frame.geoid_undulation_m
    lat, lon, h = ref.enu_to_geodetic(enu, (36.59, -84.25, 300.0 + n_m))
    h = h - n_m
    expected = interp(np.stack([lat, lon], axis=-1))
    assert np.max(np.abs(grid.elevation_m - expected)) < 1e-3
    # the ground point's own geodetic height is the DEM height: z is exact, not flat-earth
    assert np.max(np.abs(h - grid.elevation_m)) < 1e-3
    # z = elevation - origin height - curvature drop (about d^2 / 2R, under 10 m at 10 km)
    drop = (grid.elevation_m - 300.0) - grid.z_m
    d2 = gx ** 2 + gy ** 2
    assert np.allclose(drop, d2 / (2 * 6.37e6), atol=0.05 + 0.01 * d2 / (2 * 6.37e6))
    assert 236 <= grid.elevation_m.min() and grid.elevation_m.max() <= 1076


def test_geotiff_in_projected_crs_agrees_with_geographic(jacksboro_tif, tmp_path):
    # reproject the real DEM to UTM 17N with rasterio and ingest both: same ENU terrain
    from rasterio.warp import Resampling, calculate_default_transform, reproject

    dst_path = tmp_path / "utm.tif"
    with rasterio.open(jacksboro_tif) as src:
        transform, width, height = calculate_default_transform(src.crs, "EPSG:32617", src.width,
                                                               src.height, *src.bounds, resolution=30)
        out = np.full((height, width), -32768.0, dtype=np.float32)
        reproject(rasterio.band(src, 1), out, dst_transform=transform, dst_crs="EPSG:32617",
                  resampling=Resampling.bilinear, dst_nodata=-32768.0)
    write_geotiff(dst_path, out, transform, "EPSG:32617", nodata=-32768.0)
    box = Box(-5000, 5000, -5000, 5000)
    a = load_terrain(jacksboro_tif, JACKSBORO_ORIGIN, box, cell_m=200.0)
    b = load_terrain(dst_path, JACKSBORO_ORIGIN, box, cell_m=200.0)
    assert np.median(np.abs(a.z_m - b.z_m)) < 5.0
    assert abs(float(np.mean(a.z_m - b.z_m))) < 2.0


def _write_hgt(path, func, voids=None):
    n = 1201
    lat = 64 - np.arange(n)[:, None] / 1200.0 + 0 * np.arange(n)[None, :]
    lon = 10 + np.arange(n)[None, :] / 1200.0 + 0 * lat
    heights = np.rint(func(lat, lon)).astype(">i2")
    if voids is not None:
        heights[voids] = -32768
    heights.tofile(path)
    return path


def _plane(lat, lon):
    return -200 + 1000 * (lat - 63) + 500 * (lon - 10)  # includes negative elevations


def test_hgt_georeferencing_to_the_half_cell(tmp_path):
    path = _write_hgt(tmp_path / "N63E010.hgt", _plane)
    frame = EnuFrame(63.5, 10.5, 0.0)
    grid = load_terrain(path, frame, Box(-500, 500, -500, 500), cell_m=50.0)
    # the origin is a sample centre: the plane gives 425 m exactly there. Misreading pixel-is-point
    # as pixel-is-area would shift the tile by half a cell (1.5''), i.e. 0.42 m north and 0.21 m east.
    centre = float(grid.height_at(0.0, 0.0, "elevation"))
    assert abs(centre - (-200 + 500 + 250)) < 0.05
    assert grid.source.vertical_datum.startswith("EGM96")


def test_hgt_negative_heights_are_data_not_voids(tmp_path):
    path = _write_hgt(tmp_path / "N63E010.hgt", lambda lat, lon: -50 + 0 * lat)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        grid = load_terrain(path, EnuFrame(63.5, 10.5, 0.0), Box(-300, 300, -300, 300), cell_m=50.0)
    assert np.allclose(grid.elevation_m, -50.0)


def test_small_voids_are_filled_with_a_warning_that_counts_them(tmp_path):
    voids = (slice(598, 601), slice(598, 601))  # a 3 x 3 block near the tile centre
    path = _write_hgt(tmp_path / "N63E010.hgt", _plane, voids)
    with pytest.warns(VoidFilledWarning, match=r"filled 9 nodata cells"):
        grid = load_terrain(path, EnuFrame(63.5, 10.5, 0.0), Box(-1000, 1000, -1000, 1000), cell_m=20.0)
    assert grid.source.filled_void_cells == 9
    (tmp_path / "complete").mkdir()
    complete = _write_hgt(tmp_path / "complete" / "N63E010.hgt", _plane)
    expected = load_terrain(complete, EnuFrame(63.5, 10.5, 0.0), Box(-1000, 1000, -1000, 1000), cell_m=20.0)
    assert np.max(np.abs(grid.elevation_m - expected.elevation_m)) < 5.0


def test_large_voids_are_an_error_naming_the_area(tmp_path):
    voids = (slice(550, 650), slice(560, 640))
    path = _write_hgt(tmp_path / "N63E010.hgt", _plane, voids)
    with pytest.raises(DemNodataError, match=r"N63E010.hgt.*nodata cells.*ENU x \[") as info:
        load_terrain(path, EnuFrame(63.5, 10.5, 0.0), Box(-3000, 3000, -3000, 3000), cell_m=50.0)
    x0, x1, y0, y1 = info.value.void_box_m
    assert x0 < 0 < x1 and y0 < 0 < y1  # the void sits around the origin
    assert info.value.void_cells > 5000


def test_misnamed_hgt_is_refused(tmp_path):
    path = _write_hgt(tmp_path / "tile.hgt", _plane)
    with pytest.raises(DemReadError, match="tile.hgt"):
        load_terrain(path, EnuFrame(63.5, 10.5, 0.0), Box(-100, 100, -100, 100))


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(DemReadError, match=r"nothere.tif: DEM file not found"):
        load_terrain(tmp_path / "nothere.tif", EnuFrame(0, 0), Box(0, 1, 0, 1))
    junk = tmp_path / "junk.tif"
    junk.write_text("not a raster")
    with pytest.raises(DemReadError, match=r"junk.tif: cannot be read as a raster"):
        load_terrain(junk, EnuFrame(0, 0), Box(0, 1, 0, 1))


def test_no_crs_is_refused_unless_declared_local_metric(tmp_path):
    path = tmp_path / "local.tif"
    heights = np.add.outer(np.arange(50.0)[::-1], np.arange(60.0)).astype(np.float32)  # z = row' + col
    write_geotiff(path, heights, from_origin(0, 500, 10, 10), None)
    with pytest.raises(DemCrsError, match=r"local.tif: has no coordinate reference system"):
        load_terrain(path, EnuFrame(63.0, 10.0, 0.0), Box(0, 500, 0, 400))
    grid = load_terrain(path, EnuFrame(63.0, 10.0, 5.0), Box(5, 595, 5, 495), cell_m=10,
                        local_metric=True)
    # node (x, y) sits on the sample centre of column (x - 5) / 10 and row-from-bottom (y - 5) / 10
    assert np.allclose(grid.elevation_m[0, 0], 0.0) and np.allclose(grid.z_m[0, 0], -5.0)
    assert np.allclose(grid.height_at(305.0, 205.0, "elevation"), 20 + 30)


def test_box_not_covered_names_the_missing_area(jacksboro_tif):
    with pytest.raises(DemCoverageError, match=r"jacksboro.tif: the requested box is not covered") as info:
        load_terrain(jacksboro_tif, JACKSBORO_ORIGIN, Box(10000, 40000, -1000, 1000), cell_m=500.0)
    x0, x1, _, _ = info.value.missing_box_m
    assert x0 > 10000 and x1 == 40000
    assert 0 < info.value.missing_fraction < 1


def test_enu_grid_geotiff_round_trip_and_atomic_write(jacksboro_tif, tmp_path):
    grid = load_terrain(jacksboro_tif, JACKSBORO_ORIGIN, Box(-2000, 2000, -1500, 1500), cell_m=100.0)
    out = write_grid_geotiff(grid, tmp_path / "terrain.tif")
    back = read_grid_geotiff(out)
    assert np.array_equal(back.z_m, grid.z_m) and np.array_equal(back.elevation_m, grid.elevation_m)
    assert back.frame == grid.frame and back.source == grid.source
    before = out.read_bytes()

    class Broken(type(grid)):
        @property
        def z_m(self):  # noqa: D401 - a grid whose write fails half-way
            raise RuntimeError("disk full")

    with pytest.raises(Exception):
        write_grid_geotiff(object.__new__(Broken), out)
    assert out.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["terrain.tif"]
