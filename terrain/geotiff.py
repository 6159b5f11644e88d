"""GeoTIFF writing (atomic) and the ENU terrain grid as a GeoTIFF that reads back exactly."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import rasterio
from rasterio.transform import Affine

from .atomic import atomic_path
from .errors import DemReadError
from .frame import EnuFrame
from .grid import DemSource, TerrainGrid

ENU_GRID_TAG = "DTNPLAN_ENU_GRID"


def write_geotiff(path: str | Path, bands: np.ndarray, transform: Affine, crs, *,
                  nodata: float | None = None, tags: dict | None = None,
                  band_names: list[str] | None = None) -> Path:
    """Write (bands, rows, cols) float data as a tiled, compressed GeoTIFF, atomically."""
    bands = np.asarray(bands)
    if bands.ndim == 2:
        bands = bands[None]
    profile = dict(driver="GTiff", height=bands.shape[1], width=bands.shape[2], count=bands.shape[0],
                   dtype=bands.dtype.name, transform=transform, crs=crs, nodata=nodata,
                   compress="deflate", predictor=3 if bands.dtype.kind == "f" else 2)
    with atomic_path(path, suffix=".tif") as tmp:
        with rasterio.open(tmp, "w", **profile) as dst:
            dst.write(bands)
            if tags:
                dst.update_tags(**tags)
            for i, name in enumerate(band_names or [], start=1):
                dst.set_band_description(i, name)
    return Path(path)


def write_grid_geotiff(grid: TerrainGrid, path: str | Path) -> Path:
    """The ENU grid as a 2-band GeoTIFF (1: ENU z [m], 2: height in the DEM's datum [m]).

    Pixel centres are the grid nodes; the file has no CRS (its coordinates are ENU metres) and its
    frame, source and datum are in the ``DTNPLAN_ENU_GRID`` tag, so :func:`read_grid_geotiff`
    restores the grid exactly.
    """
    dx = float(grid.x_m[1] - grid.x_m[0])
    dy = float(grid.y_m[1] - grid.y_m[0])
    transform = Affine(dx, 0.0, float(grid.x_m[0]) - dx / 2, 0.0, -dy, float(grid.y_m[-1]) + dy / 2)
    meta = {"frame": grid.frame.as_dict(), "x_m": grid.x_m.tolist(), "y_m": grid.y_m.tolist(),
            "source": {"path": grid.source.path, "crs_wkt": grid.source.crs_wkt,
                       "vertical_datum": grid.source.vertical_datum,
                       "filled_void_cells": grid.source.filled_void_cells}}
    bands = np.stack([grid.z_m[::-1], grid.elevation_m[::-1]]).astype(np.float64)
    return write_geotiff(path, bands, transform, None, tags={ENU_GRID_TAG: json.dumps(meta)},
                         band_names=["enu_z_m", "elevation_m"])


def read_grid_geotiff(path: str | Path) -> TerrainGrid:
    """Read back a grid written by :func:`write_grid_geotiff`."""
    from .ingest import open_dem

    with open_dem(path) as src:
        tag = src.tags().get(ENU_GRID_TAG)
        if tag is None:
            raise DemReadError(f"is not an ENU terrain grid (no {ENU_GRID_TAG} tag); "
                               "read DEMs with terrain.load_terrain", path=path)
        meta = json.loads(tag)
        z, elevation = src.read(1)[::-1], src.read(2)[::-1]
    return TerrainGrid(x_m=np.asarray(meta["x_m"]), y_m=np.asarray(meta["y_m"]), z_m=z.astype(float),
                       elevation_m=elevation.astype(float), frame=EnuFrame(**meta["frame"]),
                       source=DemSource(**meta["source"]))
