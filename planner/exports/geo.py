"""ENU -> geodetic for the exports, and the vertical reference of each output.

The run's ENU frame (its origin's lat, lon, height in the DEM's datum, and the geoid undulation N)
is read from the run's ``terrain.tif``. ENU -> geodetic goes exactly through ECEF
(:class:`terrain.EnuFrame`). Heights come out in the DEM's vertical datum: mean sea level for the
paper's (and SRTM) data. MAVLink frame 0 and KML ``absolute`` take them as they are (MSL);
GeoJSON (RFC 7946) takes ellipsoidal heights, h = MSL + N; MAVLink frame 3 takes heights above
the vehicle's home (its initial position).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from terrain import EnuFrame

MSL = "mean sea level (the DEM's vertical datum)"
ELLIPSOID = "WGS 84 ellipsoid (DEM datum height + geoid undulation N)"
RELATIVE = "above the vehicle's home (initial position)"


@dataclass(frozen=True)
class GeoPoints:
    lat_deg: np.ndarray
    lon_deg: np.ndarray
    msl_m: np.ndarray
    ellipsoid_m: np.ndarray


def to_geodetic(frame: EnuFrame, xyz_m) -> GeoPoints:
    xyz = np.atleast_2d(np.asarray(xyz_m, dtype=float))
    lat, lon, h = frame.enu_to_geodetic(xyz[:, 0], xyz[:, 1], xyz[:, 2])
    return GeoPoints(lat, lon, h, h + frame.geoid_undulation_m)


def to_enu(frame: EnuFrame, lat_deg, lon_deg, msl_m) -> np.ndarray:
    x, y, z = frame.geodetic_to_enu(lat_deg, lon_deg, msl_m)
    return np.column_stack([x, y, z])
