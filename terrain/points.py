"""Geodetic points over a DEM: the ground under a latitude and longitude, and the ENU position of a
point given by latitude, longitude and a height above mean sea level or above that ground.

Heights. ``alt_amsl_m`` is a height above mean sea level. For a DEM whose heights are in a mean-sea-
level (geoid) datum (SRTM, national height systems, and a DEM that does not say) it is a height in the
DEM's own datum; for a DEM with ellipsoidal heights it becomes ellipsoidal by h = H + N, N from the
geoid model at the point (terrain.geoid). ``alt_agl_m`` is a height above the DEM's ground at the point,
along the local vertical: the DEM's height there (bilinear between its sample centres, as the ingest
samples it) plus the height above ground. Either then goes to ENU exactly, by the frame's own
conversion (:meth:`terrain.EnuFrame.geodetic_to_enu`), with the geoid undulation the ingest gives the
frame for this DEM (terrain.ingest.frame_with_geoid), so the points and the ingested grid share one frame.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pyproj import CRS, Transformer

from .errors import TerrainInputError
from .frame import EnuFrame
from .geoid import geoid_undulation_m
from .ingest import _DemSampler, dem_crs, describe_vertical_datum, frame_with_geoid, open_dem


class DemPoints:
    """Geodetic points over the DEM at ``path``, in the ENU frame ``frame`` (completed with the geoid
    undulation for this DEM's datum, as the ingest completes it: ``self.frame``)."""

    def __init__(self, path: str | Path, frame: EnuFrame, *, band: int = 1, vertical_datum: str | None = None):
        self.path = Path(path)
        self.band = band
        with open_dem(self.path) as src:
            self.crs = dem_crs(src, self.path, local_metric=False)
            self.datum = describe_vertical_datum(src, self.path, vertical_datum)
            self.transform = src.transform
            self.shape = (src.height, src.width)
        self.frame = frame_with_geoid(frame, self.datum)
        self.ellipsoidal = "ellipsoid" in self.datum.lower()
        self._to_dem = Transformer.from_crs(CRS.from_epsg(4326), self.crs, always_xy=True)

    def covers(self, lat_deg, lon_deg) -> np.ndarray:
        """Whether each point lies between the DEM's outer sample centres' cells (bool array)."""
        u, v = self._to_dem.transform(np.asarray(lon_deg, dtype=float), np.asarray(lat_deg, dtype=float))
        col, row = (~self.transform) @ (u, v)
        h, w = self.shape
        return (np.asarray(col) >= 0) & (np.asarray(col) <= w) & (np.asarray(row) >= 0) & (np.asarray(row) <= h)

    def ground_m(self, lat_deg, lon_deg) -> np.ndarray:
        """The DEM's height [m, its own datum] at each point, bilinear between its sample centres."""
        lat = np.atleast_1d(np.asarray(lat_deg, dtype=float))
        lon = np.atleast_1d(np.asarray(lon_deg, dtype=float))
        u, v = self._to_dem.transform(lon, lat)
        x, y, _ = self.frame.geodetic_to_enu(lat, lon, np.zeros_like(lat))
        with open_dem(self.path) as src:
            sampler = _DemSampler(src, self.path, self.band, u, v, 0.0, (x, y))
            return np.asarray(sampler.sample(u, v, src.transform), dtype=float)

    def datum_height_m(self, lat_deg, lon_deg, *, alt_amsl_m=None, alt_agl_m=None) -> np.ndarray:
        """Each point's height in the DEM's datum [m], from exactly one of its height above mean sea
        level and its height above the ground (a NaN entry in one array takes the other's value)."""
        lat = np.atleast_1d(np.asarray(lat_deg, dtype=float))
        lon = np.atleast_1d(np.asarray(lon_deg, dtype=float))
        amsl = np.full(lat.shape, np.nan) if alt_amsl_m is None else np.atleast_1d(np.asarray(alt_amsl_m, dtype=float))
        agl = np.full(lat.shape, np.nan) if alt_agl_m is None else np.atleast_1d(np.asarray(alt_agl_m, dtype=float))
        if (np.isnan(amsl) == np.isnan(agl)).any():
            raise TerrainInputError("every point needs exactly one height: above mean sea level or above the ground")
        out = amsl.copy()
        if self.ellipsoidal and (~np.isnan(amsl)).any():
            i = ~np.isnan(amsl)
            out[i] = amsl[i] + np.array([geoid_undulation_m(a, b) for a, b in zip(lat[i], lon[i])])
        j = ~np.isnan(agl)
        if j.any():
            out[j] = self.ground_m(lat[j], lon[j]) + agl[j]
        return out

    def plane_xy(self, lat_deg, lon_deg) -> np.ndarray:
        """ENU (x, y) (n, 2) [m] of points at height 0 in the DEM's datum: a horizontal position, for
        polygons, box edges and lines whose heights come later (or not at all)."""
        lat = np.atleast_1d(np.asarray(lat_deg, dtype=float))
        return self.to_enu(lat, lon_deg, np.zeros_like(lat))[:, :2]

    def to_enu(self, lat_deg, lon_deg, height_m) -> np.ndarray:
        """ENU positions (n, 3) [m] of points at ``height_m`` in the DEM's datum."""
        x, y, z = self.frame.geodetic_to_enu(lat_deg, lon_deg, height_m)
        return np.column_stack([np.atleast_1d(x), np.atleast_1d(y), np.atleast_1d(z)])
