"""Geographic scenarios: positions given as latitude, longitude and a height, converted into the ENU frame.

Wherever a scenario gives an ENU position it may give a geographic one instead, under the same name
without ``_m``: ``{lat_deg, lon_deg, alt_amsl_m}`` (above mean sea level) or ``{lat_deg, lon_deg,
alt_agl_m}`` (above the DEM's ground there):

=====================================  =====================================================
ENU field                              geographic field
=====================================  =====================================================
``vehicles[i].initial_position_m``     ``vehicles[i].initial_position``
``base_stations[i].position_m``        ``base_stations[i].position``
``tasks[i].waypoints_m``               ``tasks[i].waypoints`` (a list of points)
``landing_m``                          ``landing``
``no_fly_zones[i].polygon_m``          ``no_fly_zones[i].polygon`` (``{lat_deg, lon_deg}`` vertices),
                                       heights ``alt_min_amsl_m`` / ``alt_max_amsl_m``
``limits.{x,y,z}_{min,max}_m``         ``limits.{south,north,west,east}_deg``, ``alt_min_amsl_m``,
                                       ``alt_max_amsl_m``
=====================================  =====================================================

and ``[[tasks_from]]`` tables read tasks from GIS files (planner.scenario.gis_import). The conversion is the
terrain stage's own (terrain.points.DemPoints over the scenario's ``[terrain]`` DEM and origin), so a
geographic scenario and the same scenario written in ENU plan alike. A latitude-longitude box is not a
rectangle in ENU: the limits are the largest ENU rectangle inside it (its edges sampled), its heights
taken at the origin. No-fly heights likewise.

The result records both forms: ``geographic`` holds the frame and DEM used and every geographic entry as
written, by field; the ENU fields hold the converted positions.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from planner.scenario.gis_import import ORIGIN_KEY, read_task_sources
from planner.scenario.schema import ScenarioError, TerrainSource, validated
from planner.scenario.terrain_setup import dem_and_frame
from terrain.errors import TerrainError
from terrain.points import DemPoints

#: (list in the scenario, geographic key, ENU key) of the positions of list items (a task's: a list of points)
ITEM_FIELDS = (("vehicles", "initial_position", "initial_position_m"), ("base_stations", "position", "position_m"),
               ("tasks", "waypoints", "waypoints_m"))
#: the geographic keys of a no-fly zone
NOFLY_KEYS = ("polygon", "alt_min_amsl_m", "alt_max_amsl_m")
LIMIT_KEYS = ("south_deg", "north_deg", "west_deg", "east_deg", "alt_min_amsl_m", "alt_max_amsl_m")
#: points per edge of a latitude-longitude box when its inscribed ENU rectangle is found
EDGE_SAMPLES = 64


class GeoPoint(BaseModel):
    """A position by latitude, longitude [deg, WGS 84] and one height [m]: above mean sea level or
    above the DEM's ground there."""

    model_config = ConfigDict(extra="forbid", frozen=True, use_attribute_docstrings=True)
    lat_deg: float = Field(ge=-90, le=90)
    """latitude, WGS 84"""
    lon_deg: float = Field(ge=-180, le=360)
    """longitude, WGS 84"""
    alt_amsl_m: float | None = None
    """height above mean sea level (the DEM's datum)"""
    alt_agl_m: float | None = None
    """height above the DEM's ground there"""

    @model_validator(mode="after")
    def _one_height(self):
        if (self.alt_amsl_m is None) == (self.alt_agl_m is None):
            raise ValueError("give exactly one height: alt_amsl_m (above mean sea level) or alt_agl_m (above the ground)")
        return self


class GeoVertex(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, use_attribute_docstrings=True)
    lat_deg: float = Field(ge=-90, le=90)
    """latitude, WGS 84"""
    lon_deg: float = Field(ge=-180, le=360)
    """longitude, WGS 84"""


class GeoLimits(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, use_attribute_docstrings=True)
    south_deg: float = Field(ge=-90, le=90)
    """the box's southern latitude"""
    north_deg: float = Field(ge=-90, le=90)
    """northern latitude"""
    west_deg: float = Field(ge=-180, le=360)
    """western longitude"""
    east_deg: float = Field(ge=-180, le=360)
    """eastern longitude"""
    alt_min_amsl_m: float
    """lowest height above mean sea level"""
    alt_max_amsl_m: float
    """highest height above mean sea level"""

    @model_validator(mode="after")
    def _ordered(self):
        if not self.south_deg < self.north_deg:
            raise ValueError(f"south_deg {self.south_deg} must be below north_deg {self.north_deg}")
        if not self.west_deg < self.east_deg:
            raise ValueError(f"west_deg {self.west_deg} must be below east_deg {self.east_deg}")
        if not self.alt_min_amsl_m < self.alt_max_amsl_m:
            raise ValueError(f"alt_min_amsl_m {self.alt_min_amsl_m} must be below alt_max_amsl_m {self.alt_max_amsl_m}")
        return self


def is_geographic(data: dict) -> bool:
    """Whether a scenario mapping gives any position in geographic form or reads tasks from files."""
    if not isinstance(data, dict):
        return False
    if "landing" in data or "tasks_from" in data:
        return True
    if isinstance(data.get("limits"), dict) and any(k in data["limits"] for k in LIMIT_KEYS):
        return True
    for name, keys in [(name, (geo_key,)) for name, geo_key, _ in ITEM_FIELDS] + [("no_fly_zones", NOFLY_KEYS)]:
        items = data.get(name)
        if isinstance(items, list) and any(isinstance(x, dict) and any(k in x for k in keys) for x in items):
            return True
    return False


class _Points:
    """Geographic points collected by field, converted together (one DEM read)."""

    def __init__(self, path):
        self.path = path
        self.entries: list[tuple[str, GeoPoint]] = []

    def add(self, field: str, raw) -> int:
        self.entries.append((field, validated(GeoPoint, raw, field, self.path)))
        return len(self.entries) - 1

    def convert(self, dem: DemPoints) -> np.ndarray:
        if not self.entries:
            return np.empty((0, 3))
        lat = np.array([g.lat_deg for _, g in self.entries])
        lon = np.array([g.lon_deg for _, g in self.entries])
        _check_covered(dem, lat, lon, [f for f, _ in self.entries], self.path)
        amsl = np.array([np.nan if g.alt_amsl_m is None else g.alt_amsl_m for _, g in self.entries])
        agl = np.array([np.nan if g.alt_agl_m is None else g.alt_agl_m for _, g in self.entries])
        try:
            height = dem.datum_height_m(lat, lon, alt_amsl_m=amsl, alt_agl_m=agl)
        except TerrainError as exc:  # e.g. nodata under a point given above the ground
            fields = [f for f, g in self.entries if g.alt_agl_m is not None]
            raise ScenarioError(f"the DEM cannot give the ground under {', '.join(fields)}: {exc}", path=self.path,
                                field=fields[0] if fields else None) from None
        return dem.to_enu(lat, lon, height)


def _check_covered(dem: DemPoints, lat, lon, fields, path) -> None:
    inside = dem.covers(lat, lon)
    if not inside.all():
        k = int(np.flatnonzero(~inside)[0])
        raise ScenarioError(f"lat {lat[k]:.6f}, lon {lon[k]:.6f} lies outside the DEM {dem.path}", path=path,
                            field=fields[k], value=(float(lat[k]), float(lon[k])))


def _terrain(data: dict, path, dem_directory) -> tuple[DemPoints, str]:
    source = validated(TerrainSource, data.get("terrain", {}), "terrain", path)
    directory = Path(dem_directory) if dem_directory is not None else Path(tempfile.gettempdir()) / "dtnplan-dems"
    directory.mkdir(parents=True, exist_ok=True)
    dem_path, frame = dem_and_frame(source, directory)
    try:
        return DemPoints(dem_path, frame), source.dem
    except TerrainError as exc:
        raise ScenarioError(f"positions are geographic, but the DEM cannot place them: {exc}", path=path,
                            field="terrain.dem") from None


def _inscribed_limits(dem: DemPoints, box: GeoLimits) -> dict:
    """The largest ENU rectangle inside a latitude-longitude box, with its heights at the origin."""
    t = np.linspace(0.0, 1.0, EDGE_SAMPLES)
    lat_edge = box.south_deg + t * (box.north_deg - box.south_deg)
    lon_edge = box.west_deg + t * (box.east_deg - box.west_deg)
    west_x = dem.plane_xy(lat_edge, np.full_like(t, box.west_deg))[:, 0]
    east_x = dem.plane_xy(lat_edge, np.full_like(t, box.east_deg))[:, 0]
    south_y = dem.plane_xy(np.full_like(t, box.south_deg), lon_edge)[:, 1]
    north_y = dem.plane_xy(np.full_like(t, box.north_deg), lon_edge)[:, 1]
    return {"x_min_m": float(west_x.max()), "x_max_m": float(east_x.min()), "y_min_m": float(south_y.max()),
            "y_max_m": float(north_y.min()), "z_min_m": _height_at_origin(dem, box.alt_min_amsl_m),
            "z_max_m": _height_at_origin(dem, box.alt_max_amsl_m)}


def _height_at_origin(dem: DemPoints, alt_amsl_m: float) -> float:
    lat0, lon0 = np.array([dem.frame.lat_deg]), np.array([dem.frame.lon_deg])
    return float(dem.to_enu(lat0, lon0, dem.datum_height_m(lat0, lon0, alt_amsl_m=[alt_amsl_m]))[0, 2])


def _either(item: dict, geo_key: str, enu_key: str, field: str, path) -> bool:
    """Whether ``item`` gives the geographic form; both forms at once is refused."""
    if geo_key in item and enu_key in item:
        raise ScenarioError(f"give {enu_key} (ENU) or {geo_key} (geographic), not both", path=path,
                            field=f"{field}.{geo_key}")
    return geo_key in item


def resolve_geographic(data: dict, path=None, dem_directory=None) -> dict:
    """The scenario mapping with every geographic position converted into its ENU field and the tasks of
    ``tasks_from`` appended (module docstring); a mapping without either comes back as it is. Errors
    are ScenarioErrors naming the file and the field."""
    if not is_geographic(data):
        return data
    out = {k: v for k, v in data.items() if k not in ("landing", "tasks_from")}
    dem, dem_name = _terrain(data, path, dem_directory)
    points = _Points(path)
    record: dict = {}
    slots = []  # (where to put the converted point): (container, key, index or None)

    def take(container, geo_key, enu_key, field, raw, many=False):
        record[field] = raw
        if many:
            if not isinstance(raw, list) or not raw:
                raise ScenarioError("must be a non-empty list of points", path=path, field=field, value=raw)
            container[enu_key] = [None] * len(raw)
            for j, r in enumerate(raw):
                slots.append((container[enu_key], j, points.add(f"{field}[{j}]", r)))
        else:
            slots.append((container, enu_key, points.add(field, raw)))
        container.pop(geo_key, None)

    for name, geo_key, enu_key in ITEM_FIELDS:
        items = out.get(name)
        if not isinstance(items, list):
            continue
        out[name] = items = [dict(x) if isinstance(x, dict) else x for x in items]
        for i, item in enumerate(items):
            if isinstance(item, dict) and _either(item, geo_key, enu_key, f"{name}[{i}]", path):
                take(item, geo_key, enu_key, f"{name}[{i}].{geo_key}", item[geo_key], many=name == "tasks")
    if "landing" in data:
        if "landing_m" in data:
            raise ScenarioError("give landing_m (ENU) or landing (geographic), not both", path=path, field="landing")
        take(out, "landing", "landing_m", "landing", data["landing"])
    if isinstance(out.get("limits"), dict) and any(k in out["limits"] for k in LIMIT_KEYS):
        limits = out["limits"]
        enu = [k for k in limits if k not in LIMIT_KEYS]
        if enu:
            raise ScenarioError(f"give the box in ENU (x_min_m ...) or geographic form (south_deg ...), not both: "
                                f"{', '.join(enu)}", path=path, field="limits")
        record["limits"] = dict(limits)
        out["limits"] = _inscribed_limits(dem, validated(GeoLimits, limits, "limits", path))
    zones = out.get("no_fly_zones")
    if isinstance(zones, list):
        out["no_fly_zones"] = zones = [dict(z) if isinstance(z, dict) else z for z in zones]
        for i, zone in enumerate(zones):
            if not isinstance(zone, dict):
                continue
            field = f"no_fly_zones[{i}]"
            if _either(zone, "polygon", "polygon_m", field, path):
                raw = zone.pop("polygon")
                record[f"{field}.polygon"] = raw
                if not isinstance(raw, list):
                    raise ScenarioError("must be a list of {lat_deg, lon_deg} vertices", path=path,
                                        field=f"{field}.polygon", value=raw)
                vertices = [validated(GeoVertex, r, f"{field}.polygon[{j}]", path) for j, r in enumerate(raw)]
                xy = dem.plane_xy([v.lat_deg for v in vertices], [v.lon_deg for v in vertices])
                zone["polygon_m"] = [[float(a), float(b)] for a, b in xy]
            for geo_key, enu_key in zip(NOFLY_KEYS[1:], ("z_min_m", "z_max_m")):
                if _either(zone, geo_key, enu_key, field, path):
                    record[f"{field}.{geo_key}"] = zone[geo_key]
                    zone[enu_key] = _height_at_origin(dem, float(zone.pop(geo_key)))
    enu = points.convert(dem)
    for container, key, k in slots:
        container[key] = [float(v) for v in enu[k]]
    if "tasks_from" in data:
        record["tasks_from"] = data["tasks_from"]
        own = [x.get("name") for key in ("vehicles", "base_stations", "tasks")
               for x in (out[key] if isinstance(out.get(key), list) else [])
               if isinstance(x, dict) and isinstance(x.get("name"), str)]  # a name not text: the schema names it
        out["tasks"] = list(out.get("tasks", [])) + read_task_sources(data["tasks_from"], dem, path, own)
    out["geographic"] = {"frame": dem.frame.as_dict(), "dem": dem_name, "vertical_datum": dem.datum,
                         "fields": record, "written_as": _written_as(out, record)}
    return out


def _written_as(out: dict, record: dict) -> dict:
    """ENU field -> how the user wrote it: the geographic field and its value, or the GIS file and
    feature with its lat/lon (the GIS entries' ORIGIN_KEY is popped here)."""
    written = {}
    for name, geo_key, enu_key in ITEM_FIELDS:
        items = out.get(name)
        for i, item in enumerate(items if isinstance(items, list) else []):  # not a list: the schema names it
            if not isinstance(item, dict):
                continue
            if ORIGIN_KEY in item:
                for j, text in enumerate(item.pop(ORIGIN_KEY)):
                    written[f"{name}[{i}].{enu_key}[{j}]"] = text
                continue
            raw = record.get(f"{name}[{i}].{geo_key}")
            if raw is None:
                continue
            if name == "tasks":
                for j, r in enumerate(raw):
                    written[f"{name}[{i}].{enu_key}[{j}]"] = f"{name}[{i}].{geo_key}[{j}] = {r}"
            else:
                written[f"{name}[{i}].{enu_key}"] = f"{name}[{i}].{geo_key} = {raw}"
    if "landing" in record:
        written["landing_m"] = f"landing = {record['landing']}"
    return written


def as_written(scenario, exc: ScenarioError) -> ScenarioError:
    """``exc`` with the field as the user wrote it (a geographic field, or a GIS file's feature, with its
    lat/lon) beside the ENU one, where the scenario was written in geographic form; else ``exc``."""
    geo = getattr(scenario, "geographic", None) or {}
    written = (geo.get("written_as") or {}).get(exc.field or "")
    if written is None:
        return exc
    return ScenarioError(f"{exc.message} [written as {written}]", path=exc.path, field=exc.field, value=exc.value)
