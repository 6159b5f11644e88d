"""A run's plan as one GeoPackage for QGIS or ArcGIS, written with GDAL (pyogrio).

Layers (every geometry in EPSG:4979, WGS 84 with ellipsoidal heights: Z = h = MSL + N, N from the
geoid model at the origin; each feature carries its height above the DEM's datum, ``height_msl_m``,
beside it, and points their ground and height above the ground):

- ``tasks`` (LineString Z, one feature per task: its waypoints in order; a one-waypoint task is a line
  of that point twice) and ``waypoints`` (Point Z: task, index, ground, height above it, the vehicle
  and step of the visit, and the entry as the user wrote it where it was geographic or from a GIS file);
- ``tracks`` (Measured 3D LineString, LineStringZM: one per vehicle from its start to its landing, M =
  seconds from the plan's start) and ``track_points`` (Point Z, one per trajectory row: step, time,
  speed, sensing, data stored, height above the ground);
- ``base_stations`` (Point Z) and ``no_fly_zones`` (Polygon Z at the zone's floor, with its floor and
  ceiling as attributes);
- ``links`` (LineString Z, one per row of the plan's link table: transmitter to receiver at that step)
  with distance, path loss, L_max, R_con, planned data rate, whether it carries data and ``violated``,
  and the margin ``loss_db - l_max_db``;
- ``coverage`` (MultiPolygon Z, where the run computed coverage maps: per base station and level, the
  area where a link to the base is within L_max);
- ``layer_styles``: QGIS's style table, holding a rule-based style for ``links`` (green within L_max
  by 3 dB or more, amber within 3 dB, red over L_max), which QGIS applies when the layer is opened.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np
import pandas as pd
import pyproj
import shapely

from planner.reporting.exports.geo import heights_statement, to_geodetic
from planner.reporting.exports.missions import flown_rows
from terrain.atomic import atomic_path

#: the GeoPackage's CRS: geographic 3-D WGS 84 (lon, lat, ellipsoidal height)
CRS_EPSG = 4979
#: the amber band of the links' style: within this many dB of L_max [dB]
MARGIN_AMBER_DB = 3.0
#: the layers in the order written
LAYERS = ("tasks", "waypoints", "tracks", "track_points", "base_stations", "no_fly_zones", "links", "coverage",
          "layer_styles")


@dataclass
class Layer:
    """One layer: its name, OGR geometry type, geometries (shapely, lon/lat/h) and attribute columns."""

    name: str
    geometry_type: str | None
    geometries: list = field(default_factory=list)
    columns: dict = field(default_factory=dict)

    def add(self, geometry, **values) -> None:
        if self.geometry_type is not None:
            self.geometries.append(geometry)
        for key, value in values.items():
            self.columns.setdefault(key, []).append(value)

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()), ()))


class _Geo:
    """ENU -> (lon, lat, ellipsoidal h) and the DEM's heights, for one run's frame and grid."""

    def __init__(self, frame, grid):
        self.frame, self.grid = frame, grid

    def lonlath(self, xyz_m) -> np.ndarray:
        p = to_geodetic(self.frame, xyz_m)
        return np.column_stack([p.lon_deg, p.lat_deg, p.ellipsoid_m])

    def msl_m(self, xyz_m) -> np.ndarray:
        return to_geodetic(self.frame, xyz_m).msl_m

    def ground_msl_m(self, xyz_m) -> np.ndarray:
        xyz = np.atleast_2d(np.asarray(xyz_m, dtype=float))
        return self.grid.height_at(xyz[:, 0], xyz[:, 1], "elevation")

    def point(self, xyz_m, **values) -> tuple:
        """The point's geometry and its heights: MSL, ground (MSL) and above the ground [m]."""
        xyz = np.asarray(xyz_m, dtype=float).reshape(1, 3)
        msl, ground = float(self.msl_m(xyz)[0]), float(self.ground_msl_m(xyz)[0])
        return shapely.Point(self.lonlath(xyz)[0]), {"height_msl_m": round(msl, 3), "ground_msl_m": round(ground, 3),
                                                     "above_ground_m": round(msl - ground, 3), **values}


def _tasks(geo: _Geo, scenario, visits: pd.DataFrame) -> tuple[Layer, Layer]:
    tasks, points = Layer("tasks", "LineString Z"), Layer("waypoints", "Point Z")
    written = (scenario.geographic or {}).get("written_as") or {}
    for t, task in enumerate(scenario.tasks):
        xyz = np.asarray(task.waypoints_m, dtype=float)
        line = xyz if len(xyz) > 1 else np.vstack([xyz, xyz])
        tasks.add(shapely.LineString(geo.lonlath(line)), task=task.name, n_waypoints=len(xyz),
                  length_m=round(float(np.linalg.norm(np.diff(xyz[:, :2], axis=0), axis=1).sum()), 3))
        for w, p in enumerate(xyz):
            seen = visits[(visits.task == task.name) & (visits.waypoint == w)] if len(visits) else visits
            geometry, heights = geo.point(p, task=task.name, waypoint=w)
            points.add(geometry, **heights, visited_by=str(seen.vehicle.iloc[0]) if len(seen) else None,
                       visit_step=int(seen.step.iloc[0]) if len(seen) else None,
                       written_as=written.get(f"tasks[{t}].waypoints_m[{w}]"))
    return tasks, points


def _tracks(geo: _Geo, trajectory: pd.DataFrame, buffers: pd.DataFrame, t0: dt.datetime) -> tuple[Layer, Layer]:
    lines, points = Layer("tracks", "Measured 3D LineString"), Layer("track_points", "Point Z")
    stored = {(r.node, int(r.step)): float(r.stored_mbit) for r in buffers.itertuples()} if len(buffers) else {}
    for vehicle, rows in trajectory.sort_values("step").groupby("vehicle", sort=True):
        flown = flown_rows(rows)
        xyzm = np.column_stack([geo.lonlath(flown[["x_m", "y_m", "z_m"]].to_numpy()), flown.t_s.to_numpy()])
        line = shapely.from_wkt("LINESTRING ZM (" + ", ".join(" ".join(repr(float(v)) for v in p) for p in xyzm) + ")")
        lines.add(line, vehicle=vehicle, start_utc=t0.isoformat().replace("+00:00", "Z"),
                  duration_s=float(flown.t_s.iloc[-1] - flown.t_s.iloc[0]), n_steps=len(flown) - 1,
                  max_speed_mps=round(float(flown.speed_mps.max()), 3))
        xyz = rows[["x_m", "y_m", "z_m"]].to_numpy()
        lonlath, msl, ground = geo.lonlath(xyz), geo.msl_m(xyz), geo.ground_msl_m(xyz)
        for i, r in enumerate(rows.itertuples()):
            points.add(shapely.Point(lonlath[i]), vehicle=vehicle, step=int(r.step), t_s=float(r.t_s),
                       time_utc=(t0 + dt.timedelta(seconds=float(r.t_s))).isoformat().replace("+00:00", "Z"),
                       speed_mps=round(float(r.speed_mps), 3), sensing=bool(r.sensing),
                       task=None if pd.isna(r.task) else str(r.task), landed=bool(r.landed),
                       stored_mbit=stored.get((vehicle, int(r.step)), 0.0), height_msl_m=round(float(msl[i]), 3),
                       ground_msl_m=round(float(ground[i]), 3), above_ground_m=round(float(msl[i] - ground[i]), 3))
    return lines, points


def _bases_and_zones(geo: _Geo, scenario) -> tuple[Layer, Layer]:
    bases, zones = Layer("base_stations", "Point Z"), Layer("no_fly_zones", "Polygon Z")
    for b in scenario.base_stations:
        geometry, heights = geo.point(b.position_m, name=b.name)
        bases.add(geometry, **heights)
    lim = scenario.limits
    for z in scenario.no_fly_zones:
        floor = max(z.z_min_m, lim.z_min_m)
        ring = np.array([[x, y, floor] for x, y in z.polygon_m])
        zones.add(shapely.Polygon(geo.lonlath(ring)), name=z.name,
                  floor_msl_m=round(float(geo.msl_m([[*z.polygon_m[0], floor]])[0]), 3),
                  ceiling_msl_m=round(float(geo.msl_m([[*z.polygon_m[0], min(z.z_max_m, lim.z_max_m)]])[0]), 3))
    return bases, zones


def _links(geo: _Geo, scenario, trajectory: pd.DataFrame, links: pd.DataFrame) -> Layer:
    layer = Layer("links", "LineString Z")
    if links is None or links.empty:
        return layer
    where = {(r.vehicle, int(r.step)): (r.x_m, r.y_m, r.z_m) for r in trajectory.itertuples()}
    fixed = {b.name: tuple(b.position_m) for b in scenario.base_stations}

    def at(node, step):
        return fixed[node] if node in fixed else where[node, step]
    ends = np.array([[*at(r.tx, int(r.step)), *at(r.rx, int(r.step))] for r in links.itertuples()], dtype=float)
    a, b = geo.lonlath(ends[:, :3]), geo.lonlath(ends[:, 3:])
    for i, r in enumerate(links.itertuples()):
        layer.add(shapely.LineString([a[i], b[i]]), step=int(r.step), t_s=float(r.t_s), tx=str(r.tx), rx=str(r.rx),
                  distance_m=round(float(r.distance_m), 3), loss_db=round(float(r.loss_db), 3),
                  itm_db=None if pd.isna(r.itm_db) else round(float(r.itm_db), 3), fspl_db=round(float(r.fspl_db), 3),
                  l_max_db=float(r.l_max_db), margin_db=round(float(r.loss_db - r.l_max_db), 3),
                  r_con_m=None if pd.isna(r.r_con_m) else float(r.r_con_m),
                  rate_mbps=round(float(r.planned_rate_mbps), 6), carries_data=bool(r.carries_data),
                  violated=bool(r.violated))
    return layer


def _coverage(geo: _Geo, coverage: dict, l_max_db: float) -> Layer:
    from planner.reporting.coverage import covered_polygons

    layer = Layer("coverage", "MultiPolygon Z")
    for base, cov in (coverage or {}).items():
        for k, z in enumerate(cov.z_m):
            polygons = covered_polygons(cov, l_max_db, k)  # ENU metres: the areas are these
            if not polygons:
                continue

            def ring(coords):
                return geo.lonlath(np.array([[x, y, float(z)] for x, y in coords]))
            parts = [shapely.Polygon(ring(p.exterior.coords), [ring(h.coords) for h in p.interiors]) for p in polygons]
            centre = [[float(cov.x_m.mean()), float(cov.y_m.mean()), float(z)]]
            layer.add(shapely.MultiPolygon(parts), base=base, level=k, height_msl_m=round(float(geo.msl_m(centre)[0]), 3),
                      l_max_db=l_max_db, cell_m=float(cov.cell_m),
                      area_m2=round(float(sum(p.area for p in polygons)), 1))
    return layer


def links_style_qml() -> str:
    """QGIS's rule-based style for the ``links`` layer: colour by the loss against L_max."""
    rules = [("over L_max", '"loss_db" > "l_max_db"', "227,26,28,255", "0.8"),
             (f"within {MARGIN_AMBER_DB:g} dB of L_max", f'"loss_db" > "l_max_db" - {MARGIN_AMBER_DB:g} AND "loss_db" <= "l_max_db"',
              "255,153,0,255", "0.6"),
             (f"within L_max by {MARGIN_AMBER_DB:g} dB or more", f'"loss_db" <= "l_max_db" - {MARGIN_AMBER_DB:g}',
              "51,160,44,255", "0.4")]
    xml_rules, symbols = [], []
    for i, (label, expr, colour, width) in enumerate(rules):
        xml_rules.append(f'<rule key="r{i}" symbol="{i}" label="{escape(label)}" filter="{escape(expr, {chr(34): "&quot;"})}"/>')
        symbols.append(
            f'<symbol type="line" name="{i}" alpha="1" clip_to_extent="1" force_rhr="0">'
            f'<layer class="SimpleLine" enabled="1" locked="0" pass="0"><Option type="Map">'
            f'<Option type="QString" name="line_color" value="{colour}"/>'
            f'<Option type="QString" name="line_width" value="{width}"/>'
            f'<Option type="QString" name="line_width_unit" value="MM"/>'
            f'<Option type="QString" name="line_style" value="solid"/>'
            f'<Option type="QString" name="customdash" value="2;2"/>'
            f'<Option type="QString" name="use_custom_dash" value="0"/></Option>'
            f'<data_defined_properties><Option type="Map"><Option type="QString" name="name" value=""/>'
            f'<Option name="properties" type="Map"><Option name="customDash" type="Map">'
            f'<Option type="bool" name="active" value="false"/></Option></Option></Option></data_defined_properties>'
            f'</layer></symbol>')
    return ('<!DOCTYPE qgis PUBLIC \'http://mrcc.com/qgis.dtd\' \'SYSTEM\'>\n'
            '<qgis version="3.28.0" styleCategories="Symbology">'
            '<renderer-v2 type="RuleRenderer" symbollevels="0" enableorderby="0" forceraster="0">'
            f'<rules key="root">{"".join(xml_rules)}</rules><symbols>{"".join(symbols)}</symbols></renderer-v2>'
            '</qgis>')


def _styles() -> Layer:
    """QGIS's ``layer_styles`` table (the columns QGIS creates: the key ``id``, ``update_time`` a date and
    time), holding the links' style as default."""
    layer = Layer("layer_styles", None)
    layer.add(None, f_table_catalog="", f_table_schema="", f_table_name="links", f_geometry_column="geom",
              styleName="loss against L_max", styleQML=links_style_qml(), styleSLD="", useAsDefault=True,
              description="links coloured by path loss against L_max (dtnplan)", owner="dtnplan", ui="",
              update_time=np.datetime64(dt.datetime.now(dt.timezone.utc).replace(tzinfo=None), "ms"))
    return layer


def plan_layers(frame, grid, scenario, trajectory: pd.DataFrame, visits: pd.DataFrame, buffers: pd.DataFrame,
                links: pd.DataFrame | None, t0: dt.datetime, coverage: dict | None = None) -> list[Layer]:
    """Every layer of the GeoPackage of one iteration's plan (see the module's docstring)."""
    geo = _Geo(frame, grid)
    tasks, waypoints = _tasks(geo, scenario, visits)
    tracks, points = _tracks(geo, trajectory, buffers, t0)
    bases, zones = _bases_and_zones(geo, scenario)
    l_max = None if scenario.communication is None else scenario.communication.l_max_db
    layers = [tasks, waypoints, tracks, points, bases, zones, _links(geo, scenario, trajectory, links)]
    if coverage and l_max is not None:
        layers.append(_coverage(geo, coverage, l_max))
    return layers + [_styles()]


def _column(values: list) -> tuple[np.ndarray, np.ndarray | None]:
    """A layer's column as an array OGR takes, and its null mask (None: no nulls)."""
    mask = np.array([v is None for v in values])
    present = [v for v in values if v is not None]
    if present and all(isinstance(v, np.datetime64) for v in present):
        arr = np.array(values, dtype="datetime64[ms]")
    elif present and all(isinstance(v, bool) for v in present):
        arr = np.array([bool(v) if v is not None else False for v in values])
    elif present and all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in present):
        arr = np.array([int(v) if v is not None else 0 for v in values], dtype=np.int64)
    elif present and all(isinstance(v, (int, float, np.floating)) and not isinstance(v, bool) for v in present):
        arr = np.array([float(v) if v is not None else np.nan for v in values], dtype=float)
    else:
        arr = np.array(["" if v is None else str(v) for v in values], dtype=object)
    return arr, (mask if mask.any() else None)


def write_geopackage(path: Path, layers: list[Layer], metadata: dict) -> Path:
    """The layers into one GeoPackage at ``path`` (written whole to a temporary file, then renamed)."""
    from pyogrio import raw

    crs = pyproj.CRS.from_epsg(CRS_EPSG).to_wkt()
    with atomic_path(Path(path), suffix=".gpkg") as tmp:
        first = True
        for layer in layers:
            names = list(layer.columns)
            columns = [_column(layer.columns[n]) for n in names]
            geometry = None
            if layer.geometry_type is not None:
                dims = 4 if layer.geometry_type.startswith("Measured 3D") else 3
                geometry = shapely.to_wkb(np.array(layer.geometries, dtype=object), output_dimension=dims,
                                          flavor="iso") if layer.geometries else np.array([], dtype=object)
            raw.write(str(tmp), geometry, [c[0] for c in columns], names, field_mask=[c[1] for c in columns],
                      layer=layer.name, driver="GPKG", geometry_type=layer.geometry_type,
                      crs=crs if layer.geometry_type is not None else None, append=not first,
                      layer_options={"FID": "id"} if layer.name == "layer_styles" else None,
                      dataset_metadata={k: str(v) for k, v in metadata.get("dataset", {}).items()} if first else None)
            first = False
    return Path(path)


def geopackage_metadata(run_id: str, scenario_name: str, iteration: int, frame, vertical_datum: str) -> dict:
    """What the GeoPackage says of itself (dataset metadata) and of its heights (geo.heights_statement)."""
    heights = heights_statement(vertical_datum, frame)
    return {"dataset": {"run_id": run_id, "scenario": scenario_name, "iteration": iteration,
                        "crs": f"EPSG:{CRS_EPSG} (WGS 84, 3-D: lon, lat, ellipsoidal height)",
                        "z": heights["ellipsoidal_heights"], "height_msl_m": heights["msl_heights"],
                        "vertical_datum": vertical_datum, "geoid_model": frame.geoid_model,
                        "geoid_undulation_m": frame.geoid_undulation_m, "tracks_m": "seconds from the plan's start"}}
