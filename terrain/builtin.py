"""The built-in terrain: a seeded, deterministic synthetic DEM of the paper's mission area.

It is written as a real GeoTIFF in UTM zone 32N (EPSG:32632, heights in metres above mean sea level)
and read back through the same ingest path as user data. Its relief is made for the paper's Tables 1-2
with d_TIN = 100 m: a valley floor around 55 m, a low hill under the base station, and a north-south
ridge (about 295 m) between the western task W2 and the eastern tasks, which flights between them must
climb over and which can shadow radio links; seeded low bumps add texture.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pyproj import CRS, Transformer
from rasterio.transform import Affine

from .frame import Box, EnuFrame
from .geotiff import write_geotiff

BUILTIN_FRAME = EnuFrame(lat_deg=63.43, lon_deg=10.40, h_m=0.0)
BUILTIN_BOX = Box(2700.0, 4200.0, 500.0, 2600.0)
BUILTIN_SEED = 2016
BUILTIN_CRS = CRS.from_epsg(32632)
_VERSION = 1  # bump when the relief below changes


@dataclass(frozen=True)
class Relief:
    """Parameters of the synthetic relief [m]."""

    floor_m: float = 55.0
    base_hill_xy_m: tuple[float, float] = (3750.0, 1450.0)
    base_hill_m: float = 55.0
    base_hill_sigma_m: float = 220.0
    ridge_x_m: float = 3420.0
    ridge_sigma_m: float = 110.0
    ridge_m: float = 240.0
    ridge_start_y_m: float = 1600.0
    ridge_ramp_m: float = 80.0
    n_bumps: int = 14
    bump_m: float = 12.0


def synthetic_height_m(x_m, y_m, seed: int = BUILTIN_SEED, relief: Relief = Relief()) -> np.ndarray:
    """Height above mean sea level [m] of the synthetic terrain at ENU (x, y) [m]."""
    x, y = np.broadcast_arrays(np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float))
    bx, by = relief.base_hill_xy_m
    h = relief.floor_m + relief.base_hill_m * np.exp(-((x - bx) ** 2 + (y - by) ** 2)
                                                     / (2 * relief.base_hill_sigma_m ** 2))
    along = 0.5 * (1 + np.tanh((y - relief.ridge_start_y_m) / relief.ridge_ramp_m))
    h = h + relief.ridge_m * along * np.exp(-((x - relief.ridge_x_m) ** 2) / (2 * relief.ridge_sigma_m ** 2))
    rng = np.random.default_rng(seed)
    for _ in range(relief.n_bumps):
        cx, cy = rng.uniform(2200, 4700), rng.uniform(0, 3100)
        amp = rng.uniform(-1, 1) * relief.bump_m
        sigma = rng.uniform(120, 350)
        h = h + amp * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * sigma ** 2))
    return h


def write_builtin_dem(path: str | Path, *, seed: int = BUILTIN_SEED, cell_m: float = 10.0,
                      margin_m: float = 600.0, frame: EnuFrame = BUILTIN_FRAME,
                      box: Box = BUILTIN_BOX) -> Path:
    """Write the synthetic DEM as a UTM GeoTIFF covering ``box`` plus ``margin_m`` [m]."""
    to_utm = Transformer.from_crs(CRS.from_epsg(4326), BUILTIN_CRS, always_xy=True)
    corners = [(box.x_min_m - margin_m, box.y_min_m - margin_m), (box.x_max_m + margin_m, box.y_min_m - margin_m),
               (box.x_min_m - margin_m, box.y_max_m + margin_m), (box.x_max_m + margin_m, box.y_max_m + margin_m)]
    lat, lon, _ = frame.enu_to_geodetic([c[0] for c in corners], [c[1] for c in corners], [0.0] * 4)
    e, n = to_utm.transform(lon, lat)
    west, east = np.floor(min(e) / cell_m) * cell_m, np.ceil(max(e) / cell_m) * cell_m
    south, north = np.floor(min(n) / cell_m) * cell_m, np.ceil(max(n) / cell_m) * cell_m
    cols, rows = int(round((east - west) / cell_m)), int(round((north - south) / cell_m))
    ce, cn = np.meshgrid(west + (np.arange(cols) + 0.5) * cell_m, north - (np.arange(rows) + 0.5) * cell_m)
    lon_c, lat_c = to_utm.transform(ce, cn, direction="INVERSE")
    x, y, _ = frame.geodetic_to_enu(lat_c, lon_c, np.zeros_like(lat_c))
    heights = synthetic_height_m(x, y, seed).astype(np.float32)
    tags = {"DTNPLAN_SYNTHETIC": f"seed={seed} version={_VERSION}", "VERTICAL_DATUM": "mean sea level"}
    return write_geotiff(path, heights, Affine(cell_m, 0.0, west, 0.0, -cell_m, north), BUILTIN_CRS,
                         nodata=-9999.0, tags=tags)


def builtin_dem_path(directory: str | Path, seed: int = BUILTIN_SEED) -> Path:
    """The built-in DEM's file in ``directory``, written there first if missing."""
    key = hashlib.sha256(f"{seed}:{_VERSION}:{Relief()}".encode()).hexdigest()[:12]
    path = Path(directory) / f"builtin-dem-{seed}-{key}.tif"
    if not path.exists():
        write_builtin_dem(path, seed=seed)
    return path
