"""Real elevation data shipped by a package, written as a GeoTIFF for the ingest path.

matplotlib ships a real DEM in its sample data: ``jacksboro_fault_dem.npz``, a 3 arc-second
(~90 m) USGS grid of the Jacksboro fault in the Cumberland Mountains, Tennessee (36.45-36.73 N,
84.08-84.41 W; 236-1076 m above mean sea level), used by its hillshading examples. It is rugged
terrain of ridges and valleys at the scale of a UAV mission, so scenarios over real relief can be
made on any machine without a download. The file is written as a geographic (EPSG:4326) GeoTIFF and
read back through :func:`terrain.load_terrain` like any user DEM.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
from rasterio.transform import Affine

from .frame import EnuFrame
from .geotiff import write_geotiff

#: an ENU origin in a valley of the Jacksboro DEM, with ridges 300 m above it within 3 km
JACKSBORO_FRAME = EnuFrame(lat_deg=36.60, lon_deg=-84.25, h_m=0.0)
_SAMPLE = "jacksboro_fault_dem.npz"


def _sample() -> dict:
    from matplotlib import cbook

    data = cbook.get_sample_data(_SAMPLE)
    return {k: np.asarray(data[k]) for k in data}


def write_jacksboro_dem(path: str | Path) -> Path:
    """Write matplotlib's Jacksboro-fault DEM as an EPSG:4326 GeoTIFF (heights in metres, MSL)."""
    d = _sample()
    z = d["elevation"].astype(np.float32)
    dx, dy = float(d["dx"]), float(d["dy"])
    # row 0 is the northern edge: the sample's "ymin" (36.733) is its northern latitude
    north = max(float(d["ymin"]), float(d["ymax"]))
    west = float(d["xmin"])
    transform = Affine(dx, 0.0, west, 0.0, -dy, north)
    tags = {"SOURCE": f"matplotlib sample data {_SAMPLE} (USGS, Jacksboro fault, TN)",
            "VERTICAL_DATUM": "mean sea level"}
    return write_geotiff(path, z, transform, "EPSG:4326", tags=tags)


def jacksboro_dem_path(directory: str | Path) -> Path:
    """The Jacksboro DEM's GeoTIFF in ``directory``, written there first if missing."""
    import matplotlib

    src = Path(matplotlib.get_data_path()) / "sample_data" / _SAMPLE
    key = hashlib.sha256(src.read_bytes()).hexdigest()[:12]
    path = Path(directory) / f"jacksboro-dem-{key}.tif"
    if not path.exists():
        write_jacksboro_dem(path)
    return path
