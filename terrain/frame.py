"""The local East-North-Up (ENU) frame of Section 3.2 in [GJ] (Figure 3).

The frame is the tangent plane to the WGS 84 ellipsoid at a geodetic origin. Conversions are exact:
geodetic (lat, lon, ellipsoidal height) -> ECEF -> ENU by PROJ's ``cart`` and ``topocentric``
operations, never a flat-earth shortcut.

Heights. A DEM gives heights H in its own vertical datum (SRTM: the EGM96 geoid, i.e. mean sea level).
The ellipsoidal height is h = H + N with N the geoid undulation, taken constant over the small mission
area (``geoid_undulation_m``; it varies by centimetres over a few km). The origin's height is given in
the DEM's vertical datum too, so N cancels except for a relative effect below 1e-5. ENU ``z`` of a point
is therefore its height in the DEM's datum minus the origin's height, minus the tangent plane's rise
over the curved datum (about d^2 / (2 R): 0.3 m at 2 km, 1.4 m at 4.2 km), all computed exactly.

[GJ] Grøtli & Johansen, MILP motion- and communication-planning of UAVs in a delay-tolerant network.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from pyproj import Transformer

from .errors import TerrainInputError


@dataclass(frozen=True)
class EnuFrame:
    """Geodetic origin of a local ENU frame.

    Parameters
    ----------
    lat_deg, lon_deg : geodetic latitude and longitude of the origin [degrees, WGS 84]
    h_m : height of the origin in the DEM's vertical datum [m]
    geoid_undulation_m : N, ellipsoidal minus datum height over the area [m] (constant)
    geoid_model : where N comes from (terrain.geoid's model at the origin, set by the DEM ingest);
        empty while unset
    """

    lat_deg: float
    lon_deg: float
    h_m: float = 0.0
    geoid_undulation_m: float = 0.0
    geoid_model: str = ""

    def __post_init__(self) -> None:
        for name, lo, hi in (("lat_deg", -90.0, 90.0), ("lon_deg", -180.0, 360.0)):
            value = getattr(self, name)
            if not (math.isfinite(value) and lo <= value <= hi):
                raise TerrainInputError(f"EnuFrame.{name} = {value!r} is outside [{lo}, {hi}]")
        for name in ("h_m", "geoid_undulation_m"):
            if not math.isfinite(getattr(self, name)):
                raise TerrainInputError(f"EnuFrame.{name} = {getattr(self, name)!r} is not finite")

    @cached_property
    def _to_enu(self) -> Transformer:
        pipeline = (
            "+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad "
            "+step +proj=cart +ellps=WGS84 "
            f"+step +proj=topocentric +ellps=WGS84 +lat_0={self.lat_deg!r} +lon_0={self.lon_deg!r} "
            f"+h_0={self.h_m + self.geoid_undulation_m!r}"
        )
        return Transformer.from_pipeline(pipeline)

    def geodetic_to_enu(self, lat_deg, lon_deg, height_m):
        """ENU (x, y, z) [m] of points given by geodetic lat, lon [deg] and datum height [m]."""
        lat, lon, h = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (lat_deg, lon_deg, height_m)))
        x, y, z = self._to_enu.transform(lon, lat, h + self.geoid_undulation_m)
        return np.asarray(x), np.asarray(y), np.asarray(z)

    def enu_to_geodetic(self, x_m, y_m, z_m):
        """Geodetic lat, lon [deg] and datum height [m] of ENU points (x, y, z) [m]."""
        x, y, z = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (x_m, y_m, z_m)))
        lon, lat, h = self._to_enu.transform(x, y, z, direction="INVERSE")
        return np.asarray(lat), np.asarray(lon), np.asarray(h) - self.geoid_undulation_m

    def as_dict(self) -> dict:
        return {"lat_deg": self.lat_deg, "lon_deg": self.lon_deg, "h_m": self.h_m,
                "geoid_undulation_m": self.geoid_undulation_m, "geoid_model": self.geoid_model}


@dataclass(frozen=True)
class Box:
    """An axis-aligned rectangle in the ENU frame [m]."""

    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float

    def __post_init__(self) -> None:
        values = (self.x_min_m, self.x_max_m, self.y_min_m, self.y_max_m)
        if not all(math.isfinite(v) for v in values):
            raise TerrainInputError(f"Box {values} has a non-finite bound")
        if not (self.x_min_m < self.x_max_m and self.y_min_m < self.y_max_m):
            raise TerrainInputError(
                f"Box x [{self.x_min_m}, {self.x_max_m}] m, y [{self.y_min_m}, {self.y_max_m}] m is empty: "
                "each minimum must be below its maximum")

    @property
    def width_m(self) -> float:
        return self.x_max_m - self.x_min_m

    @property
    def height_m(self) -> float:
        return self.y_max_m - self.y_min_m

    def node_counts(self, cell_m: float) -> tuple[int, int]:
        """How many grid nodes along x and y cover the box exactly, spacing at most ``cell_m`` [m]."""
        if not (math.isfinite(cell_m) and cell_m > 0):
            raise TerrainInputError(f"cell size {cell_m!r} m must be a positive number")
        return (max(2, math.ceil(self.width_m / cell_m - 1e-9) + 1), max(2, math.ceil(self.height_m / cell_m - 1e-9) + 1))

    def node_axes(self, cell_m: float) -> tuple[np.ndarray, np.ndarray]:
        """Grid node coordinates covering the box exactly, spacing at most ``cell_m`` [m]."""
        nx, ny = self.node_counts(cell_m)
        return (np.linspace(self.x_min_m, self.x_max_m, nx), np.linspace(self.y_min_m, self.y_max_m, ny))

    def as_tuple(self) -> tuple[float, float, float, float]:
        return (self.x_min_m, self.x_max_m, self.y_min_m, self.y_max_m)
