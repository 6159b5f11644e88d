"""The GeoPackage export (planner.reporting.exports.geopackage), read back as QGIS reads it: by GDAL/OGR
(pyogrio) for layers, CRS and attributes, and the GeoPackage's own SQLite tables for what OGR's
Python reader leaves out (the tracks' M values, the layer styles)."""

from __future__ import annotations

import json
import sqlite3
import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd
import pyogrio
import pyogrio.raw
import pytest
import shapely

from flows.commands.export import export_run
from planner.reporting.exports.geopackage import CRS_EPSG, MARGIN_AMBER_DB
from planner.reporting.exports.missions import flown_rows

from .test_exports import FRAME, GROUND_MSL_M, run_folder  # noqa: F401 - the run folder fixture

#: OGR's Python reader says it reads the tracks' M values as Z lines (they are checked from the blobs)
pytestmark = pytest.mark.filterwarnings("ignore:Measured \\(M\\) geometry types are not supported")

#: layer -> (GeoPackage geometry type name, has Z, has M)
EXPECTED = {"tasks": ("LINESTRING", 1, 0), "waypoints": ("POINT", 1, 0), "tracks": ("LINESTRING", 1, 1),
            "track_points": ("POINT", 1, 0), "base_stations": ("POINT", 1, 0), "no_fly_zones": ("POLYGON", 1, 0),
            "links": ("LINESTRING", 1, 0)}


@pytest.fixture(scope="module")
def gpkg(run_folder):  # noqa: F811
    sc, plan, links, d, _ = run_folder
    (path,) = [p for p in export_run(str(d), ["gpkg"], out=d / "gpkg") if p.suffix == ".gpkg"]
    return sc, plan, links, path


def features(path, layer) -> pd.DataFrame:
    """A layer's attributes as OGR reads them."""
    meta, _, _, values = pyogrio.raw.read(path, layer=layer, read_geometry=False)
    return pd.DataFrame(dict(zip(meta["fields"], values)))


def geometries(path, layer) -> list:
    """A layer's geometries from the GeoPackage's binary blobs (header, envelope, then ISO WKB)."""
    with sqlite3.connect(path) as db:
        blobs = [row[0] for row in db.execute(f'SELECT geom FROM "{layer}" ORDER BY fid')]
    out = []
    for blob in blobs:
        assert blob[:2] == b"GP"
        envelope = {0: 0, 1: 32, 2: 48, 3: 48, 4: 64}[(blob[3] >> 1) & 0b111]
        out.append(shapely.from_wkb(bytes(blob[8 + envelope:])))
    return out


def test_layers_geometry_types_and_crs_as_ogr_reads_them(gpkg):
    sc, plan, links, path = gpkg
    names = [str(n) for n, _ in pyogrio.list_layers(path)]
    assert names[:len(EXPECTED)] == list(EXPECTED) and "layer_styles" in names
    with sqlite3.connect(path) as db:
        columns = {t: (g, z, m) for t, g, z, m in db.execute(
            "SELECT table_name, geometry_type_name, z, m FROM gpkg_geometry_columns")}
        srs = {t: s for t, s in db.execute("SELECT table_name, srs_id FROM gpkg_geometry_columns")}
        kinds = dict(db.execute("SELECT table_name, data_type FROM gpkg_contents"))
    assert {t: columns[t] for t in EXPECTED} == EXPECTED
    assert set(srs.values()) == {CRS_EPSG} and kinds["layer_styles"] == "attributes"
    for layer in EXPECTED:
        assert pyogrio.read_info(path, layer=layer)["crs"] == f"EPSG:{CRS_EPSG}"
    meta = pyogrio.read_info(path, layer="tasks")["dataset_metadata"]
    assert meta["geoid_model"] == FRAME.geoid_model and float(meta["geoid_undulation_m"]) == pytest.approx(
        FRAME.geoid_undulation_m)


def test_feature_counts_equal_the_plans_tables(gpkg):
    sc, plan, links, path = gpkg
    count = {layer: pyogrio.read_info(path, layer=layer)["features"] for layer in EXPECTED}
    assert count["tasks"] == len(sc.tasks)
    assert count["waypoints"] == sum(len(t.waypoints_m) for t in sc.tasks)
    assert count["tracks"] == len(sc.vehicles) and count["track_points"] == len(plan.trajectory)
    assert count["base_stations"] == len(sc.base_stations) and count["no_fly_zones"] == len(sc.no_fly_zones)
    assert count["links"] == len(links)


def test_tracks_are_3d_lines_with_the_time_as_m(gpkg):
    sc, plan, links, path = gpkg
    lines = geometries(path, "tracks")
    names = features(path, "tracks").vehicle.tolist()
    for vehicle, line in zip(names, lines):
        assert shapely.has_z(line) and shapely.has_m(line)
        flown = flown_rows(plan.trajectory[plan.trajectory.vehicle == vehicle])
        coords = shapely.get_coordinates(line, include_z=True, include_m=True)
        assert coords[:, 3] == pytest.approx(flown.t_s.to_numpy())  # M: seconds from the plan's start
        assert len(coords) == len(flown)


def test_heights_are_ellipsoidal_in_z_with_msl_and_above_ground_beside(gpkg):
    sc, plan, links, path = gpkg
    points = features(path, "track_points")
    z = np.array([g.z for g in geometries(path, "track_points")])
    assert z - points.height_msl_m.to_numpy() == pytest.approx(FRAME.geoid_undulation_m, abs=1e-3)
    assert points.ground_msl_m.to_numpy() == pytest.approx(GROUND_MSL_M, abs=1e-6)  # the fixture's flat ground
    assert points.above_ground_m.to_numpy() == pytest.approx(points.height_msl_m.to_numpy() - GROUND_MSL_M, abs=2e-3)
    merged = plan.trajectory.merge(points, on=["vehicle", "step"], suffixes=("", "_gpkg"))
    assert len(merged) == len(plan.trajectory)
    assert merged.speed_mps_gpkg.to_numpy() == pytest.approx(merged.speed_mps.to_numpy(), abs=1e-3, nan_ok=True)
    # over a 2 km box the ENU height and the height above the datum differ by the earth's curvature only
    assert merged.above_ground_m.to_numpy() == pytest.approx((merged.z_m - 20.0).to_numpy(), abs=0.5)


def test_links_carry_the_tables_loss_lmax_and_violation(gpkg):
    sc, plan, links, path = gpkg
    got = features(path, "links")
    merged = links.merge(got, on=["step", "tx", "rx"], suffixes=("", "_gpkg"))
    assert len(merged) == len(links)
    assert merged.loss_db_gpkg.to_numpy() == pytest.approx(merged.loss_db.to_numpy(), abs=1e-3)
    assert (merged.violated_gpkg.astype(bool) == merged.violated.astype(bool)).all()
    assert merged.margin_db.to_numpy() == pytest.approx((merged.loss_db - merged.l_max_db).to_numpy(), abs=2e-3)
    lengths = [shapely.length(g) for g in geometries(path, "links")]
    assert all(length >= 0 for length in lengths)


def test_the_links_style_colours_by_loss_against_lmax(gpkg):
    sc, plan, links, path = gpkg
    with sqlite3.connect(path) as db:
        (table, qml, default), = db.execute("SELECT f_table_name, styleQML, useAsDefault FROM layer_styles")
        kinds = {name: kind for _, name, kind, *_ in db.execute("PRAGMA table_info(layer_styles)")}
    assert kinds["id"] == "INTEGER" and kinds["update_time"] == "DATETIME"  # as QGIS creates the table
    assert table == "links" and default
    root = ET.fromstring(qml.split("\n", 1)[1])
    filters = [r.get("filter") for r in root.iter("rule")]
    assert filters[0] == '"loss_db" > "l_max_db"'
    assert all('"loss_db"' in f and '"l_max_db"' in f for f in filters)
    assert any(f"- {MARGIN_AMBER_DB:g}" in f for f in filters) and len(filters) == 3
    export = json.loads((path.parent / "export.json").read_text())
    assert export["geoid"]["undulation_m"] == pytest.approx(FRAME.geoid_undulation_m)


def test_every_export_states_the_same_datum_the_same_way(gpkg, run_folder):  # noqa: F811
    sc, plan, links, path = gpkg
    *_, d, files = run_folder
    stated = json.loads((path.parent / "export.json").read_text())["heights"]
    assert stated == json.loads((d / "exports" / "export.json").read_text())["heights"]
    from terrain import read_grid_geotiff

    assert stated["vertical_datum"] == read_grid_geotiff(d / "terrain.tif").source.vertical_datum  # the run's grid
    assert json.loads((d / "exports" / "plan.geojson").read_text())["properties"]["heights"] == stated
    meta = pyogrio.read_info(path, layer="tasks")["dataset_metadata"]
    assert meta["vertical_datum"] == stated["vertical_datum"] and meta["height_msl_m"] == stated["msl_heights"]
    assert meta["z"] == stated["ellipsoidal_heights"]
