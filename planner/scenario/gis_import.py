"""Tasks read from the GIS files inspection teams have: a power line or railway as a KML or GeoJSON
``LineString``, inspection points as ``Point`` features, or a CSV of latitudes and longitudes.

A scenario lists its sources as ``[[tasks_from]]`` tables (:class:`TasksFrom`). Files are read by GDAL
through pyogrio (any vector format GDAL reads: KML, GeoJSON, CSV, GeoPackage, Shapefile ...) and the
geometries parsed by shapely; coordinates in another CRS are transformed to WGS 84 by PROJ. Then:

- every line (a ``LineString``, or each part of a ``MultiLineString``) is one task: waypoints along it,
  evenly spaced at most ``spacing_m`` apart in the ENU frame, both ends included, in the line's order;
- points (``Point`` or ``MultiPoint``) with the same value of ``task_field`` form one task in file order;
  without that field each point is a task of its own;
- every waypoint flies ``standoff_agl_m`` above the DEM's ground under it (terrain.points.DemPoints);
  heights in the file are ignored.

A task is named by the feature's ``name_field`` (KML's Name, a GeoJSON ``name`` property; the match is
case-insensitive), else ``<file stem>-<k>``; a name met twice gets ``-2``, ``-3`` ...
A CSV needs columns GDAL recognises as coordinates (``lon``/``longitude``/``x`` and ``lat``/``latitude``/
``y``) and is taken in WGS 84.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pyogrio
import shapely
from pydantic import BaseModel, ConfigDict, Field
from pyproj import CRS, Transformer

from planner.scenario.schema import ScenarioError, validated
from terrain.errors import TerrainError
from terrain.points import DemPoints

#: waypoints of one line at most (its length over spacing_m): more is a spacing_m written too small
MAX_LINE_WAYPOINTS = 500
CSV_OPEN_OPTIONS = {"X_POSSIBLE_NAMES": "lon,longitude,lon_deg,x", "Y_POSSIBLE_NAMES": "lat,latitude,lat_deg,y",
                    "KEEP_GEOM_COLUMNS": "NO"}


class TasksFrom(BaseModel):
    """One GIS source of tasks (module docstring).

    file : the file, relative to the scenario file (or absolute)
    standoff_agl_m : every waypoint's height above the DEM's ground [m]
    spacing_m : the largest distance between two waypoints along a line [m]
    layer : the file's layer (default: its first)
    name_field, task_field : the attribute naming a task, and the one grouping points into tasks
    """

    model_config = ConfigDict(extra="forbid", frozen=True, use_attribute_docstrings=True)
    file: str
    """the GIS file (KML, GeoJSON, CSV, GeoPackage, ...), relative to the scenario file"""
    standoff_agl_m: float = Field(gt=0)
    """every waypoint's height above the DEM's ground"""
    spacing_m: float = Field(100.0, gt=0)
    """the largest distance between two waypoints along a line"""
    layer: str | None = None
    """the file's layer (default: its first)"""
    name_field: str = "name"
    """the attribute naming a task"""
    task_field: str = "task"
    """the attribute grouping points into one task"""


def line_waypoints(xy_m: np.ndarray, spacing_m: float) -> np.ndarray:
    """Points (k, 2) [m] along the polyline ``xy_m`` (n, 2), evenly spaced at most ``spacing_m`` apart by
    length along it, its two ends included."""
    seg = np.hypot(*np.diff(xy_m, axis=0).T)
    along = np.concatenate([[0.0], np.cumsum(seg)])
    length = float(along[-1])
    if length == 0.0:
        return xy_m[:1].copy()
    count = max(1, math.ceil(length / spacing_m - 1e-9))
    s = np.linspace(0.0, length, count + 1)
    return np.column_stack([np.interp(s, along, xy_m[:, 0]), np.interp(s, along, xy_m[:, 1])])


def _text(value) -> str | None:
    """An attribute's value as text, None where the feature leaves it empty (None, NaN or "")."""
    if value is None or (isinstance(value, float) and math.isnan(value)) or str(value) == "":
        return None
    return str(value)


def _feature(k: int, name: str | None, is_csv: bool) -> str:
    """How a feature is named in an error: its index (a CSV's row and line) and its name."""
    where = f"row {k + 1} (line {k + 2})" if is_csv else f"feature {k}"
    return where + (f" ({name!r})" if name else "")


def _csv_row(file: Path, k: int) -> dict:
    """Row ``k`` of a CSV file as written (text), for an error message."""
    with open(file, newline="", encoding="utf-8", errors="replace") as f:
        for j, row in enumerate(csv.DictReader(f)):
            if j == k:
                return row
    return {}


def _read(source: TasksFrom, file: Path, field: str, scenario_path=None):
    """(lon, lat arrays per geometry part, name per part, group per part or None) of one file; every
    feature gives a part, or the read fails naming the feature and what is wrong with it."""
    is_csv = file.suffix.lower() == ".csv"
    options = {**CSV_OPEN_OPTIONS, "KEEP_GEOM_COLUMNS": "YES"} if is_csv else {}

    def fail(message: str):
        raise ScenarioError(message, path=scenario_path, field=f"{field}.file", value=str(file))
    try:
        meta, _, wkb, values = pyogrio.raw.read(file, layer=source.layer, force_2d=True, **options)
    except (pyogrio.errors.DataSourceError, pyogrio.errors.DataLayerError, pyogrio.errors.FieldError, OSError) as exc:
        fail(f"{file} cannot be read as a GIS file ({exc})")
    names = {str(n).lower(): k for k, n in enumerate(meta["fields"])}
    if is_csv:
        xs, ys = (CSV_OPEN_OPTIONS[k].split(",") for k in ("X_POSSIBLE_NAMES", "Y_POSSIBLE_NAMES"))
        if not any(n in names for n in xs) or not any(n in names for n in ys):
            fail(f"{file}: a CSV of tasks needs a longitude column ({', '.join(xs)}) and a latitude column "
                 f"({', '.join(ys)}), in WGS 84 degrees; its columns are {', '.join(map(str, meta['fields'])) or 'none'}")
    if wkb is None or len(wkb) == 0:
        fail(f"{file} holds no features" + ("" if values is None or not len(values) or not len(values[0])
                                            else " with a geometry"))
    crs = CRS.from_user_input(meta["crs"]) if meta.get("crs") else CRS.from_epsg(4326)
    to_wgs84 = None if crs.equals(CRS.from_epsg(4326), ignore_axis_order=True) else \
        Transformer.from_crs(crs, CRS.from_epsg(4326), always_xy=True)
    column = names.get(source.name_field.lower())
    group = names.get(source.task_field.lower())
    coordinate_columns = [(meta["fields"][i], i) for n, i in names.items() if n in CSV_OPEN_OPTIONS["X_POSSIBLE_NAMES"]
                          .split(",") + CSV_OPEN_OPTIONS["Y_POSSIBLE_NAMES"].split(",")] if is_csv else []
    parts = []
    for k, raw in enumerate(wkb):
        name = None if column is None else _text(values[column][k])
        key = None if group is None else _text(values[group][k])  # an empty group: a task of its own
        where = _feature(k, name, is_csv)
        if raw is None:
            if is_csv:
                row = _csv_row(file, k)
                written = ", ".join(f"{c} = {row.get(c, '')!r}" for c, _ in coordinate_columns)
                fail(f"{where} of {file}: its coordinates are not numbers in degrees ({written})")
            fail(f"{where} of {file} has no geometry: every feature must be a LineString or a Point")
        try:
            geometry = shapely.from_wkb(raw)
        except shapely.errors.GEOSException as exc:
            fail(f"{where} of {file} has an invalid geometry ({exc}); a LineString needs at least two points")
        if geometry.is_empty:
            fail(f"{where} of {file} has an empty geometry: every feature must be a LineString or a Point")
        pieces = getattr(geometry, "geoms", [geometry])
        for piece in pieces:
            kind = piece.geom_type
            if kind not in ("LineString", "Point"):
                fail(f"{where} of {file} is a {kind}: tasks come from LineStrings and Points")
            xy = np.asarray(piece.coords, dtype=float)[:, :2]
            if not np.isfinite(xy).all():
                fail(f"{where} of {file} has a coordinate that is not a finite number")
            if to_wgs84 is not None:
                xy = np.column_stack(to_wgs84.transform(xy[:, 0], xy[:, 1]))
            if (np.abs(xy[:, 1]) > 90.0).any() or (np.abs(xy[:, 0]) > 360.0).any():
                j = int(np.flatnonzero((np.abs(xy[:, 1]) > 90.0) | (np.abs(xy[:, 0]) > 360.0))[0])
                fail(f"{where} of {file}: lon {xy[j, 0]:g}, lat {xy[j, 1]:g} is not a position on the earth "
                     "(longitude and latitude swapped, or another CRS than the file declares?)")
            parts.append((kind, xy[:, 0], xy[:, 1], name, key, where))
    return parts


def _unique(name: str, taken: set[str]) -> str:
    out, k = name, 1
    while out in taken:
        k += 1
        out = f"{name}-{k}"
    taken.add(out)
    return out


#: the key of a task entry that holds, per waypoint, where the user wrote it (popped by planner.scenario.geographic)
ORIGIN_KEY = "_written_as"


def read_tasks_from(source: TasksFrom, dem: DemPoints, scenario_path=None, field: str = "tasks_from[0]",
                    taken: set[str] | None = None) -> list[dict]:
    """The tasks of one source as scenario entries ``{name, waypoints_m}`` (ENU [m]), each with, under
    ORIGIN_KEY, where each waypoint was written (file, feature or row, lat/lon)."""
    file = Path(source.file)
    if not file.is_absolute() and scenario_path is not None:
        file = Path(scenario_path).parent / file
    if not file.exists():
        raise ScenarioError(f"GIS file {file} not found", path=scenario_path, field=f"{field}.file", value=str(file))
    if file.is_dir():
        raise ScenarioError(f"{file} is a folder: give the GIS file itself (a .kml, .geojson, .csv, .gpkg, .shp ...)",
                            path=scenario_path, field=f"{field}.file", value=str(file))
    taken = set() if taken is None else taken
    frame = dem.frame
    tasks: list[tuple[str | None, np.ndarray, np.ndarray]] = []  # (name, lat, lon) of each task's waypoints
    groups: dict[str, int] = {}
    sources: list[list[str]] = []  # per task, per waypoint: the feature it came from, as the user wrote it
    for kind, lon, lat, name, key, where in _read(source, file, field, scenario_path):
        if kind == "LineString":
            plane = dem.plane_xy(lat, lon)
            length_m = float(np.sum(np.hypot(*np.diff(plane, axis=0).T)))
            if length_m / source.spacing_m > MAX_LINE_WAYPOINTS:
                raise ScenarioError(f"{where} of {file.name}: a line of {length_m:.0f} m at spacing_m "
                                    f"{source.spacing_m:g} gives {math.ceil(length_m / source.spacing_m) + 1} "
                                    f"waypoints (at most {MAX_LINE_WAYPOINTS + 1}); raise spacing_m to at least "
                                    f"{length_m / MAX_LINE_WAYPOINTS:.0f}", path=scenario_path,
                                    field=f"{field}.spacing_m", value=source.spacing_m)
            xy = line_waypoints(plane, source.spacing_m)
            lat_w, lon_w, _ = frame.enu_to_geodetic(xy[:, 0], xy[:, 1], np.zeros(len(xy)))
            tasks.append((name, np.atleast_1d(lat_w), np.atleast_1d(lon_w)))
            sources.append([f"{where} of {file.name}, waypoint {j} along it" for j in range(len(xy))])
        elif key is not None and key in groups:
            k = groups[key]
            tasks[k] = (tasks[k][0], np.append(tasks[k][1], lat), np.append(tasks[k][2], lon))
            sources[k].append(f"{where} of {file.name}")
        else:
            if key is not None:
                groups[key] = len(tasks)
            tasks.append((name if key is None else (name or key), lat, lon))
            sources.append([f"{where} of {file.name}"])
    out = []
    for k, (name, lat, lon) in enumerate(tasks):
        inside = dem.covers(lat, lon)
        if not inside.all():
            j = int(np.flatnonzero(~inside)[0])
            raise ScenarioError(f"task {k + 1} of {file.name}: lat {lat[j]:.6f}, lon {lon[j]:.6f} lies outside the DEM "
                                f"{dem.path}", path=scenario_path, field=f"{field}.file", value=str(file))
        try:
            height = dem.datum_height_m(lat, lon, alt_agl_m=np.full(len(lat), source.standoff_agl_m))
        except TerrainError as exc:  # e.g. nodata under a waypoint
            raise ScenarioError(f"task {k + 1} of {file.name}: {exc}", path=scenario_path, field=f"{field}.file",
                                value=str(file)) from None
        enu = dem.to_enu(lat, lon, height)
        written = [f"{field}: {src} (lat {a:.6f}, lon {b:.6f}, {source.standoff_agl_m:g} m above the ground)"
                   for src, a, b in zip(sources[k], lat, lon)]
        out.append({"name": _unique(name or f"{file.stem}-{k + 1}", taken),
                    "waypoints_m": [[float(v) for v in row] for row in enu], ORIGIN_KEY: written})
    return out


def read_task_sources(raw, dem: DemPoints, scenario_path=None, taken_names=()) -> list[dict]:
    """The tasks of a scenario's ``tasks_from`` list, in order (ScenarioError naming the entry on bad input);
    a name in ``taken_names`` (the scenario's own vehicles, bases and tasks) or met before gets ``-2`` ..."""
    if not isinstance(raw, list):
        raise ScenarioError("must be a list of tables ([[tasks_from]])", path=scenario_path, field="tasks_from", value=raw)
    taken: set[str] = set(taken_names)
    out: list[dict] = []
    for i, entry in enumerate(raw):
        field = f"tasks_from[{i}]"
        source = validated(TasksFrom, entry, field, scenario_path)
        out += read_tasks_from(source, dem, scenario_path, field, taken)
    return out
