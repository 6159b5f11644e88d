"""ENU -> geodetic for the exports, and the vertical reference of each output.

The run's ENU frame (its origin's lat, lon, height in the DEM's datum, and the geoid undulation N)
is read from the run's ``terrain.tif``. ENU -> geodetic goes exactly through ECEF
(:class:`terrain.EnuFrame`). Heights come out in the DEM's vertical datum: mean sea level for the
paper's (and SRTM) data. MAVLink frame 0 and KML ``absolute`` take them as they are (MSL);
GeoJSON (RFC 7946) takes ellipsoidal heights, h = MSL + N (N from the geoid model at the origin,
terrain.geoid); MAVLink frame 3 takes heights above the vehicle's home: the ground under its start
(or a declared take-off site), where the autopilot arms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.errors import ExportError
from terrain import EnuFrame

MSL = "the DEM's vertical datum, mean sea level for SRTM and most DEMs (export.json: heights.vertical_datum)"
ELLIPSOID = "WGS 84 ellipsoid (DEM datum height + geoid undulation N)"
RELATIVE = "above the vehicle's home (the DEM's ground under its start, or the declared take-off site)"


def heights_statement(vertical_datum: str, frame: EnuFrame) -> dict:
    """The one description of a run's heights that every output states (``heights`` in export.json, the
    manifest, ``dtnplan scenario show --json``, the GeoPackage's metadata, the GeoJSON's properties):
    the DEM's vertical datum as the ingest found it, in which every "MSL" height (``height_m``,
    ``height_msl_m``, MAVLink frame 0, KML absolute) is given, and the ellipsoidal heights from it."""
    return {"vertical_datum": vertical_datum,
            "msl_heights": f"above the DEM's vertical datum: {vertical_datum}",
            "ellipsoidal_heights": f"above the WGS 84 ellipsoid: the datum height + N, N = "
                                   f"{frame.geoid_undulation_m:.2f} m at the origin ({frame.geoid_model or 'no geoid model'})",
            "geoid_model": frame.geoid_model, "geoid_undulation_m": frame.geoid_undulation_m}


@dataclass(frozen=True)
class Home:
    """A vehicle's home position: geodetic [deg] and its ground height above mean sea level [m]."""

    lat_deg: float
    lon_deg: float
    msl_m: float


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


def ground_msl_m(frame: EnuFrame, grid, x_m: float, y_m: float) -> float:
    """The DEM's ground [m above the DEM's datum, MSL] at an ENU point, from the run's terrain grid."""
    return float(grid.height_at(np.atleast_1d(float(x_m)), np.atleast_1d(float(y_m)), "elevation")[0])


def home_point(frame: EnuFrame, grid, start_xyz_m, declared_lat_lon=None):
    """The vehicle's home: the ground point under its start, or under a declared take-off site
    (lat, lon [deg]); either must lie on the run's terrain grid."""
    if declared_lat_lon is None:
        x, y = float(start_xyz_m[0]), float(start_xyz_m[1])
    else:
        lat, lon = declared_lat_lon
        ex, ey, _ = frame.geodetic_to_enu(lat, lon, 0.0)
        x, y = float(ex), float(ey)
        if not (grid.x_m[0] <= x <= grid.x_m[-1] and grid.y_m[0] <= y <= grid.y_m[-1]):
            raise ExportError(f"--home {lat} {lon} lies outside the run's terrain (ENU {x:.0f}, {y:.0f} m; the grid "
                             f"covers x {grid.x_m[0]:.0f}..{grid.x_m[-1]:.0f}, y {grid.y_m[0]:.0f}..{grid.y_m[-1]:.0f} m)")
    z = float(grid.height_at(np.atleast_1d(x), np.atleast_1d(y))[0])
    geo = to_geodetic(frame, [[x, y, z]])
    return Home(float(geo.lat_deg[0]), float(geo.lon_deg[0]), ground_msl_m(frame, grid, x, y))
