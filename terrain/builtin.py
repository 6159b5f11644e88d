"""The built-in terrain: a seeded, deterministic synthetic DEM of the paper's mission area.

It is written as a real GeoTIFF in UTM zone 32N (EPSG:32632, heights in metres above mean sea level)
and read back through the same ingest path as user data. The relief is a fjord landscape at the
paper's scale (version 3): a valley floor near sea level (about 12 m) through the start area and
past the base station's headland; a north-south ridge (about 290 m) between the task W2 and the
tasks W1/W4, with a spur north of the base; a rocky knoll (top about 285 m) on the headland's
western shoulder, 230 m west-south-west of the base; the valley walls to the west and east and a
mountain to the south-west. On the broad relief lies fractal roughness by spectral synthesis
(:mod:`terrain.spectral`, spectral exponent 3.2, i.e. Hurst exponent 0.6, fractal dimension 2.4, as
eroded mountains), its amplitude growing with height above the floor: smooth sediment floors, rough
walls. Why so: flights between W2 and the eastern tasks must climb over or go round the ridge; the
base station (175 m, Table 3's position) stands on a mast of 65-80 m above its headland and sees
over most of the rough ground, but the knoll shadows the links from the start area's side of the
fjord at the UAVs' cruise altitudes, where the paper's Scenario 1 relays the data sensed at W2: the
R_con loop (Section 4.1) has links to tighten, as over the real terrain of the paper. Tables 1-2 stay feasible over the 32-triangle conservative TIN (every
waypoint at least d_TIN = 100 m above it; tested), and so do the example scenarios in ``scenarios/``.

Version 2 (``builtin:v2``, :data:`RELIEFS`) had the knoll 140 m further west and 60 m further north,
between the start area and the base, where the 77 m mast saw over it: the paper's scenarios routed
no data through a shadowed link and their loop converged in one iteration. The variant
``builtin:headland`` raises version 2's headland into a flat-topped plateau about 165 m high,
leaving a mast of about 11 m, as a station on a hilltop; the plateau stands in the way of the
flights between W3, W4 and W1, so the missions over it are longer and their gaps wider (README).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from pyproj import CRS, Transformer
from rasterio.transform import Affine

from .frame import Box, EnuFrame
from .geotiff import write_geotiff
from .spectral import SpectralNoise

BUILTIN_FRAME = EnuFrame(lat_deg=63.43, lon_deg=10.40, h_m=0.0)
BUILTIN_BOX = Box(2700.0, 4200.0, 500.0, 2600.0)
BUILTIN_SEED = 2016
BUILTIN_CRS = CRS.from_epsg(32632)
_VERSION = 3  # bump when the relief below changes


@dataclass(frozen=True)
class Massif:
    """A mountain of the broad relief: a super-Gaussian bump [m] (flat-topped for ``shape`` > 1,
    steep-sided like a glacially carved wall), stretched along ``angle_deg`` (from east)."""

    x_m: float
    y_m: float
    height_m: float
    sigma_along_m: float
    sigma_across_m: float
    angle_deg: float = 0.0
    shape: float = 1.0

    def height(self, x, y):
        a = np.radians(self.angle_deg)
        dx, dy = x - self.x_m, y - self.y_m
        u = (dx * np.cos(a) + dy * np.sin(a)) / self.sigma_along_m
        v = (-dx * np.sin(a) + dy * np.cos(a)) / self.sigma_across_m
        return self.height_m * np.exp(-0.5 * (u * u + v * v) ** self.shape)


#: the headland under the base station: a low rise, the station on a tall mast
HEADLAND = Massif(3750.0, 1450.0, 70.0, 200.0, 200.0)
#: the variant's headland: a flat-topped plateau (super-Gaussian of order 2) about 165 m high
HILLTOP_HEADLAND = replace(HEADLAND, height_m=140.0, sigma_along_m=160.0, sigma_across_m=160.0, shape=2.0)

#: version 2's knoll, between the start area and the base station
KNOLL_V2 = Massif(3380.0, 1480.0, 150.0, 170.0, 120.0, angle_deg=20.0)
#: the knoll of version 3: 140 m further east and 60 m further south, on the headland's western
#: shoulder 230 m from the base, narrower; its top stands about 285 m above sea level, as version 2's
SHOULDER_KNOLL = replace(KNOLL_V2, x_m=3520.0, y_m=1420.0, height_m=170.0, sigma_along_m=117.0, sigma_across_m=90.0)

#: the broad relief of the fjord landscape (ENU [m]): the fjord floor runs west-east through the
#: start area and south of the base, an arm runs north past the tasks W1; mountains stand between
MASSIFS = (
    Massif(3440.0, 2300.0, 270.0, 560.0, 190.0, angle_deg=85.0),   # the ridge between W2 and W1
    SHOULDER_KNOLL,                                                # a knoll west-south-west of the base
    Massif(3700.0, 1820.0, 120.0, 200.0, 110.0, angle_deg=40.0),   # a spur north of the base
    Massif(2600.0, 650.0, 220.0, 450.0, 300.0, angle_deg=30.0),    # the south-west mountain
    Massif(4950.0, 1400.0, 260.0, 320.0, 600.0),                   # the fjord's eastern wall
    HEADLAND,                                                      # the headland under the base
    Massif(2250.0, 2200.0, 240.0, 420.0, 600.0),                   # the western wall
)
#: version 2's broad relief: the same but for the knoll
MASSIFS_V2 = tuple(KNOLL_V2 if m is SHOULDER_KNOLL else m for m in MASSIFS)


@dataclass(frozen=True)
class Relief:
    """Parameters of the synthetic relief [m]: a fjord floor near sea level, the massifs above, and
    fractal roughness (planner-independent, :mod:`terrain.spectral`) whose amplitude grows with height
    above the floor (smooth sediment floors, rough steep walls)."""

    floor_m: float = 12.0
    massifs: tuple[Massif, ...] = MASSIFS
    rough_floor_m: float = 3.0
    rough_per_height: float = 0.06
    beta: float = 3.2


#: the built-in terrains by the name a scenario's ``terrain.dem`` (or ``--terrain``) gives
RELIEFS = {
    "builtin": Relief(),
    "builtin:v2": Relief(massifs=MASSIFS_V2),
    "builtin:headland": Relief(massifs=tuple(HILLTOP_HEADLAND if m is HEADLAND else m for m in MASSIFS_V2)),
}


def synthetic_height_m(x_m, y_m, seed: int = BUILTIN_SEED, relief: Relief = Relief()) -> np.ndarray:
    """Height above mean sea level [m] of the synthetic terrain at ENU (x, y) [m]."""
    x, y = np.broadcast_arrays(np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float))
    broad = np.full(x.shape, relief.floor_m)
    for massif in relief.massifs:
        broad = broad + massif.height(x, y)
    noise = SpectralNoise(seed, x0_m=1000.0, y0_m=-1500.0, size_m=6000.0, beta=relief.beta)
    amplitude = relief.rough_floor_m + relief.rough_per_height * (broad - relief.floor_m)
    return np.maximum(broad + amplitude * noise.sample(x, y), 0.0)


def write_builtin_dem(path: str | Path, *, seed: int = BUILTIN_SEED, cell_m: float = 10.0,
                      margin_m: float = 600.0, frame: EnuFrame = BUILTIN_FRAME,
                      box: Box = BUILTIN_BOX, name: str = "builtin") -> Path:
    """Write the synthetic DEM ``name`` (a key of RELIEFS) as a UTM GeoTIFF covering ``box`` plus
    ``margin_m`` [m]."""
    relief = relief_named(name)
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
    heights = synthetic_height_m(x, y, seed, relief).astype(np.float32)
    tags = {"DTNPLAN_SYNTHETIC": f"{name} seed={seed} version={_VERSION}", "VERTICAL_DATUM": "mean sea level"}
    return write_geotiff(path, heights, Affine(cell_m, 0.0, west, 0.0, -cell_m, north), BUILTIN_CRS,
                         nodata=-9999.0, tags=tags)


def relief_named(name: str) -> Relief:
    """The relief of the built-in terrain ``name``; ValueError naming the known ones otherwise."""
    if name not in RELIEFS:
        raise ValueError(f"unknown built-in terrain {name!r}; known: {', '.join(RELIEFS)}")
    return RELIEFS[name]


def builtin_dem_path(directory: str | Path, seed: int = BUILTIN_SEED, name: str = "builtin") -> Path:
    """The built-in DEM ``name``'s file in ``directory``, written there first if missing."""
    key = hashlib.sha256(f"{seed}:{_VERSION}:{relief_named(name)}".encode()).hexdigest()[:12]
    stem = name.replace(":", "-")
    path = Path(directory) / f"{stem}-dem-{seed}-{key}.tif"
    if not path.exists():
        write_builtin_dem(path, seed=seed, name=name)
    return path
