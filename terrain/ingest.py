"""DEM ingest: a GeoTIFF in any CRS, or an SRTM ``.hgt`` tile, onto a regular ENU grid.

Each ENU grid node (x, y) gets the ground under it: the point (x, y, z) whose geodetic position lies
on the DEM surface. It is found exactly by a fixed-point iteration on z through ENU -> ECEF ->
geodetic -> the DEM's CRS (the up axis tilts from the local vertical by d / R, so a height change
moves the foot point horizontally by a fraction of a metre; three iterations reach micrometres).
Heights are sampled bilinearly between the DEM's sample centres.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import rasterio
import rasterio.errors
import rasterio.fill
from pyproj import CRS, Transformer
from rasterio.windows import Window

from .errors import DemCoverageError, DemCrsError, DemNodataError, DemReadError, TerrainInputError, VoidFilledWarning
from .frame import Box, EnuFrame
from .geoid import GEOID_MODEL, geoid_undulation_m
from .grid import DemSource, TerrainGrid
from .hgt import HGT_VERTICAL_DATUM, hgt_first_sample_centre, is_hgt

UNSPECIFIED_DATUM = "unspecified (heights taken in the datum of the origin's height)"
LOCAL_METRIC_DATUM = "local metric frame (heights taken in the datum of the origin's height)"
_ITERATIONS = 4


def open_dem(path: str | Path):
    """Open a DEM with rasterio, turning every failure into a :class:`DemReadError`."""
    path = Path(path)
    if not path.exists():
        raise DemReadError("DEM file not found", path=path)
    if path.is_dir():
        raise DemReadError("is a folder, not a DEM file", path=path)
    try:
        src = rasterio.open(path)
    except rasterio.errors.RasterioIOError as exc:
        raise DemReadError(f"cannot be read as a raster ({exc})", path=path) from None
    if is_hgt(path):
        expected = hgt_first_sample_centre(path)
        got = src.transform @ (0.5, 0.5)
        if max(abs(expected[0] - got[0]), abs(expected[1] - got[1])) > 1e-7:
            src.close()
            raise DemReadError(f"SRTM georeferencing {got} disagrees with the file name's {expected}",
                               path=path)
    return src


def dem_crs(src, path, *, local_metric: bool) -> CRS | None:
    """The DEM's horizontal CRS, or None for a declared local metric frame."""
    if src.crs is None:
        if not local_metric:
            raise DemCrsError(
                "has no coordinate reference system; refusing to guess. If its grid coordinates are "
                "metres in the local ENU frame, declare it so (local_metric=True, --local-metric)",
                path=path)
        return None
    crs = CRS.from_wkt(src.crs.to_wkt())
    if local_metric:
        raise DemCrsError(f"declared a local metric frame but it has a CRS ({crs.name})", path=path)
    if crs.is_compound:
        crs = crs.sub_crs_list[0]
    return crs


def describe_vertical_datum(src, path, declared: str | None) -> str:
    """Which vertical datum the DEM's heights are in: declared, from its CRS, or by format."""
    if declared:
        return declared
    if is_hgt(path):
        return HGT_VERTICAL_DATUM
    tagged = src.tags().get("VERTICAL_DATUM")
    if tagged:
        return tagged
    if src.crs is not None:
        crs = CRS.from_wkt(src.crs.to_wkt())
        if crs.is_compound and len(crs.sub_crs_list) > 1:
            return crs.sub_crs_list[1].name
    return UNSPECIFIED_DATUM


def frame_with_geoid(frame: EnuFrame, datum: str) -> EnuFrame:
    """The frame with its geoid undulation N (ellipsoidal minus datum height) for a DEM whose heights
    are in ``datum``: 0 where the datum is the ellipsoid itself, otherwise the geoid model's value at
    the origin (terrain.geoid, EGM2008); a frame that already names its model is kept as given."""
    if frame.geoid_model:
        return frame
    if "ellipsoid" in datum.lower():
        return replace(frame, geoid_undulation_m=0.0, geoid_model=f"none: the DEM's heights are ellipsoidal ({datum})")
    return replace(frame, geoid_undulation_m=geoid_undulation_m(frame.lat_deg, frame.lon_deg), geoid_model=GEOID_MODEL)


class _DemSampler:
    """Bilinear sampling of one DEM band, in the DEM's own coordinates, over a read window."""

    def __init__(self, src, path, band: int, u, v, max_void_fraction: float, node_xy):
        self.path = path
        inv = ~src.transform
        col, row = inv @ (u, v)
        col, row = col - 0.5, row - 0.5  # sample centres sit at half-integer pixel coordinates
        h, w = src.height, src.width
        outside = (col < -0.5) | (col > w - 0.5) | (row < -0.5) | (row > h - 0.5)
        if outside.any():
            xs, ys = node_xy[0][outside], node_xy[1][outside]
            area = (float(xs.min()), float(xs.max()), float(ys.min()), float(ys.max()))
            raise DemCoverageError(
                f"the requested box is not covered: {int(outside.sum())} of {outside.size} grid nodes "
                f"({100 * outside.mean():.1f} %) fall outside the raster, in ENU x [{area[0]:.0f}, "
                f"{area[1]:.0f}] m, y [{area[2]:.0f}, {area[3]:.0f}] m",
                path=path, missing_box_m=area, missing_fraction=float(outside.mean()))
        margin = 3
        r0 = max(0, int(math.floor(row.min())) - margin)
        r1 = min(h, int(math.floor(row.max())) + margin + 2)
        c0 = max(0, int(math.floor(col.min())) - margin)
        c1 = min(w, int(math.floor(col.max())) + margin + 2)
        self.r0, self.c0 = r0, c0
        data = src.read(band, window=Window(c0, r0, c1 - c0, r1 - r0), masked=True)
        values = np.ma.filled(data.astype(np.float64), np.nan)
        values[~np.isfinite(values)] = np.nan
        self.values = values
        self.filled_void_cells = self._handle_voids(row, col, max_void_fraction, node_xy)

    def _corner_cells(self, row, col):
        rows, cols = self.values.shape
        ri = np.clip(np.floor(row).astype(np.int64) - self.r0, 0, rows - 1)
        ci = np.clip(np.floor(col).astype(np.int64) - self.c0, 0, cols - 1)
        r_next = np.clip(ri + 1, 0, rows - 1)
        c_next = np.clip(ci + 1, 0, cols - 1)
        return ri, ci, r_next, c_next

    def _handle_voids(self, row, col, max_void_fraction, node_xy) -> int:
        void = np.isnan(self.values)
        if not void.any():
            return 0
        ri, ci, rn, cn = self._corner_cells(row, col)
        used = np.zeros_like(void)
        for r, c in ((ri, ci), (ri, cn), (rn, ci), (rn, cn)):
            used[r, c] = True
        void_used = void & used
        n_void = int(void_used.sum())
        if n_void == 0:
            return 0
        touched = void[ri, ci] | void[ri, cn] | void[rn, ci] | void[rn, cn]
        xs, ys = node_xy[0][touched], node_xy[1][touched]
        area = (float(xs.min()), float(xs.max()), float(ys.min()), float(ys.max()))
        where = f"ENU x [{area[0]:.0f}, {area[1]:.0f}] m, y [{area[2]:.0f}, {area[3]:.0f}] m"
        fraction = n_void / int(used.sum())
        if fraction > max_void_fraction:
            raise DemNodataError(
                f"{n_void} nodata cells ({100 * fraction:.2f} % of the cells the box needs, more than the "
                f"{100 * max_void_fraction:.2f} % that may be filled) inside the box, in {where}",
                path=self.path, void_box_m=area, void_cells=n_void)
        filled = rasterio.fill.fillnodata(np.where(void, 0.0, self.values), mask=(~void).astype(np.uint8),
                                          max_search_distance=max(self.values.shape))
        if np.isnan(filled[used]).any():
            raise DemNodataError(f"nodata cells in {where} could not be filled", path=self.path,
                                 void_box_m=area, void_cells=n_void)
        self.values = np.where(void, filled, self.values)
        warnings.warn(f"{self.path}: filled {n_void} nodata cells inside the box by interpolation "
                      f"({where})", VoidFilledWarning, stacklevel=4)
        return n_void

    def sample(self, u, v, transform):
        col, row = (~transform) @ (u, v)
        col, row = col - 0.5, row - 0.5
        rows, cols = self.values.shape
        rl = np.clip(row - self.r0, 0, rows - 1)
        cl = np.clip(col - self.c0, 0, cols - 1)
        r = np.clip(np.floor(rl).astype(np.int64), 0, max(rows - 2, 0))
        c = np.clip(np.floor(cl).astype(np.int64), 0, max(cols - 2, 0))
        fr = np.clip(rl - r, 0, 1) if rows > 1 else np.zeros_like(rl)
        fc = np.clip(cl - c, 0, 1) if cols > 1 else np.zeros_like(cl)
        r1 = np.minimum(r + 1, rows - 1)
        c1 = np.minimum(c + 1, cols - 1)
        vals = self.values
        return (vals[r, c] * (1 - fr) * (1 - fc) + vals[r, c1] * (1 - fr) * fc
                + vals[r1, c] * fr * (1 - fc) + vals[r1, c1] * fr * fc)


def load_terrain(path: str | Path, frame: EnuFrame, box: Box, cell_m: float = 10.0, *,
                 local_metric: bool = False, vertical_datum: str | None = None,
                 max_void_fraction: float = 0.01, band: int = 1, max_grid_nodes: int | None = None) -> TerrainGrid:
    """Read a DEM and resample it onto a regular ENU grid covering ``box``.

    Parameters
    ----------
    path : GeoTIFF (any CRS) or SRTM ``.hgt`` tile
    frame : the ENU frame's geodetic origin; its height is in the DEM's vertical datum [m]
    box : ENU rectangle to cover [m]
    cell_m : largest node spacing [m]; the grid spans ``box`` exactly
    local_metric : the DEM has no CRS and its coordinates are ENU metres already; then
        z = DEM height - origin height (no curvature correction: the frame is taken as given)
    vertical_datum : the DEM's vertical datum, if the file does not say (stated in the result)
    max_void_fraction : largest share of the cells the box needs that may be nodata and filled by
        interpolation (with a :class:`VoidFilledWarning`); more is a :class:`DemNodataError`
    max_grid_nodes : the most grid nodes the box may need (default MAX_GRID_NODES); more is refused
        at once with a :class:`DemReadError` naming the size, the memory and a cell that fits
    """
    path = Path(path)
    if not (0 <= max_void_fraction < 1):
        raise TerrainInputError(f"max_void_fraction {max_void_fraction!r} must lie in [0, 1)")
    check_grid_size(box, cell_m, path, max_grid_nodes)
    xs, ys = box.node_axes(cell_m)
    gx, gy = np.meshgrid(xs, ys)
    src = open_dem(path)
    with src:
        if band < 1 or band > src.count:
            raise DemReadError(f"has {src.count} band(s); band {band} does not exist", path=path)
        crs = dem_crs(src, path, local_metric=local_metric)
        datum = LOCAL_METRIC_DATUM if local_metric else describe_vertical_datum(src, path, vertical_datum)
        frame = frame_with_geoid(frame, datum)
        if crs is None:
            sampler = _DemSampler(src, path, band, gx, gy, max_void_fraction, (gx, gy))
            elevation = sampler.sample(gx, gy, src.transform)
            z = elevation - frame.h_m
        else:
            to_dem = Transformer.from_crs(CRS.from_epsg(4326), crs, always_xy=True)
            lat, lon, _ = frame.enu_to_geodetic(gx, gy, np.zeros_like(gx))
            u, v = to_dem.transform(lon, lat)
            sampler = _DemSampler(src, path, band, u, v, max_void_fraction, (gx, gy))
            z = np.zeros_like(gx)
            for _ in range(_ITERATIONS):
                lat, lon, h = frame.enu_to_geodetic(gx, gy, z)
                u, v = to_dem.transform(lon, lat)
                elevation = sampler.sample(u, v, src.transform)
                z = z + (elevation - h)
            lat, lon, h = frame.enu_to_geodetic(gx, gy, z)
            elevation = sampler.sample(*to_dem.transform(lon, lat), src.transform)
            residual = float(np.max(np.abs(elevation - h)))
            if residual > 1e-3:
                raise DemReadError(f"ENU height iteration did not converge (residual {residual:.3g} m)",
                                   path=path)
        source = DemSource(path=str(path), crs_wkt=None if crs is None else crs.to_wkt(),
                           vertical_datum=datum, filled_void_cells=sampler.filled_void_cells)
    return TerrainGrid(x_m=xs, y_m=ys, z_m=z, elevation_m=elevation, frame=frame, source=source)


def dem_enu_extent(path: str | Path, frame: EnuFrame, *, local_metric: bool = False) -> Box:
    """An axis-aligned ENU box inside the DEM's sample centres (its edges mapped into ENU)."""
    path = Path(path)
    with open_dem(path) as src:
        crs = dem_crs(src, path, local_metric=local_metric)
        h, w = src.height, src.width
        rows = np.linspace(0.5, h - 0.5, 200)
        cols = np.linspace(0.5, w - 0.5, 200)
        edges = {
            "first_col": src.transform @ (np.full_like(rows, 0.5), rows),
            "last_col": src.transform @ (np.full_like(rows, w - 0.5), rows),
            "first_row": src.transform @ (cols, np.full_like(cols, 0.5)),
            "last_row": src.transform @ (cols, np.full_like(cols, h - 0.5)),
        }
        if crs is not None:
            to_geo = Transformer.from_crs(crs, CRS.from_epsg(4326), always_xy=True)
            for name, (u, v) in edges.items():
                lon, lat = to_geo.transform(np.asarray(u), np.asarray(v))
                x, y, _ = frame.geodetic_to_enu(lat, lon, np.zeros_like(lat))
                edges[name] = (x, y)
    xa, xb = np.asarray(edges["first_col"][0]), np.asarray(edges["last_col"][0])
    ya, yb = np.asarray(edges["first_row"][1]), np.asarray(edges["last_row"][1])
    west, east = (xa, xb) if xa.mean() < xb.mean() else (xb, xa)
    south, north = (ya, yb) if ya.mean() < yb.mean() else (yb, ya)
    return Box(float(west.max()), float(east.min()), float(south.max()), float(north.min()))


def dem_centre(path: str | Path) -> tuple[float, float]:
    """Geodetic (lat, lon) [deg] of the DEM's centre, for a default ENU origin."""
    path = Path(path)
    with open_dem(path) as src:
        crs = dem_crs(src, path, local_metric=False)
        u, v = src.transform @ (src.width / 2, src.height / 2)
        lon, lat = Transformer.from_crs(crs, CRS.from_epsg(4326), always_xy=True).transform(u, v)
    return float(lat), float(lon)


def dem_resolution_m(path: str | Path, *, local_metric: bool = False) -> float:
    """The DEM's sample spacing on the ground [m], the finer of its two axes, at its centre (a
    geographic DEM's degrees become metres there: 3 arc-seconds are about 93 m north-south)."""
    path = Path(path)
    with open_dem(path) as src:
        crs = dem_crs(src, path, local_metric=local_metric)
        du, dv = abs(src.transform.a), abs(src.transform.e)
        if crs is None or not crs.is_geographic:
            factor = 1.0 if crs is None else crs.axis_info[0].unit_conversion_factor
            return float(min(du, dv) * factor)
        u, v = src.transform @ (src.width / 2, src.height / 2)
    lat = math.radians(v)
    metres_per_degree = math.pi * 6371008.8 / 180.0  # mean Earth radius: a spacing, not a position
    return float(min(du * metres_per_degree * math.cos(lat), dv * metres_per_degree))


#: grid nodes the ingest and TIN may hold before a box is refused (about 1.5 GB of arrays)
MAX_GRID_NODES = 20_000_000


def check_grid_size(box: Box, cell_m: float, path: str | Path, max_nodes: int | None = None) -> int:
    """The number of ENU grid nodes ``box`` at ``cell_m`` needs; DemReadError past ``max_nodes``, with
    the memory it would take and a cell that would fit."""
    max_nodes = MAX_GRID_NODES if max_nodes is None else max_nodes
    nx, ny = box.node_counts(cell_m)
    nodes = nx * ny
    if nodes > max_nodes:
        need = cell_m * math.sqrt(nodes / max_nodes)
        raise DemReadError(f"the box x [{box.x_min_m:.0f}, {box.x_max_m:.0f}] m, y [{box.y_min_m:.0f}, {box.y_max_m:.0f}] m at a "
                           f"{cell_m:g} m cell needs {nodes:,} grid nodes (about "
                           f"{nodes * 80 / 1e9:.1f} GB while the TIN is built), over the limit of {max_nodes:,}: "
                           f"use a coarser cell (at least {math.ceil(need)} m) or a smaller box",
                           path=Path(path))
    return nodes
