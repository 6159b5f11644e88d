"""An independent, hand-written WGS 84 geodetic <-> ECEF <-> ENU, for checking terrain.frame."""

from __future__ import annotations

import numpy as np

A = 6378137.0
F = 1 / 298.257223563
E2 = F * (2 - F)


def geodetic_to_ecef(lat_deg, lon_deg, h_m):
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    n = A / np.sqrt(1 - E2 * np.sin(lat) ** 2)
    return np.stack([(n + h_m) * np.cos(lat) * np.cos(lon), (n + h_m) * np.cos(lat) * np.sin(lon),
                     (n * (1 - E2) + h_m) * np.sin(lat)], axis=-1)


def ecef_to_geodetic(xyz):
    x, y, z = xyz[..., 0], xyz[..., 1], xyz[..., 2]
    lon = np.arctan2(y, x)
    p = np.hypot(x, y)
    lat = np.arctan2(z, p * (1 - E2))
    for _ in range(10):
        n = A / np.sqrt(1 - E2 * np.sin(lat) ** 2)
        h = p / np.cos(lat) - n
        lat = np.arctan2(z, p * (1 - E2 * n / (n + h)))
    n = A / np.sqrt(1 - E2 * np.sin(lat) ** 2)
    return np.degrees(lat), np.degrees(lon), p / np.cos(lat) - n


def rotation(lat0_deg, lon0_deg):
    lat, lon = np.radians(lat0_deg), np.radians(lon0_deg)
    return np.array([[-np.sin(lon), np.cos(lon), 0.0],
                     [-np.sin(lat) * np.cos(lon), -np.sin(lat) * np.sin(lon), np.cos(lat)],
                     [np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)]])


def geodetic_to_enu(lat_deg, lon_deg, h_m, origin):
    lat0, lon0, h0 = origin
    d = geodetic_to_ecef(lat_deg, lon_deg, h_m) - geodetic_to_ecef(lat0, lon0, h0)
    return d @ rotation(lat0, lon0).T


def enu_to_geodetic(enu, origin):
    lat0, lon0, h0 = origin
    return ecef_to_geodetic(enu @ rotation(lat0, lon0) + geodetic_to_ecef(lat0, lon0, h0))
