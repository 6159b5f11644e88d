"""Geographic scenarios and tasks from GIS files, over a real DEM (the USGS Jacksboro sample).

The conversion is checked against a second implementation (ECEF by PROJ's geocentric CRS, the ENU
rotation written out, the DEM read and interpolated by scipy), and a geographic scenario must plan
exactly as its ENU form does."""

import json
import math

import numpy as np
import pytest
import rasterio
from pyproj import Transformer
from scipy.interpolate import RegularGridInterpolator

import flows.cli as cli
from planner import ScenarioError, SolveOptions, load_scenario, plan_once
from planner.scenario.gis_import import line_waypoints
from planner.scenario.terrain_setup import scenario_dem, scenario_terrain
from terrain.geoid import geoid_undulation_m
from terrain.samples import jacksboro_dem_path

ORIGIN = (36.60, -84.25)
START = (36.6036040, -84.2388233)
LANDING = (36.6045052, -84.2388231)
LINE = [(36.6072091, -84.2455291), (36.6110000, -84.2440000), (36.6153193, -84.2449697)]  # (lat, lon)

SCENARIO = f"""
name = "geo-test"
horizon_s = 200.0
dt_s = 5.0
landing = {{lat_deg = {LANDING[0]}, lon_deg = {LANDING[1]}, alt_agl_m = 170.0}}

[terrain]
dem = "sample:jacksboro"
origin_lat_deg = {ORIGIN[0]}
origin_lon_deg = {ORIGIN[1]}

[limits]
south_deg = 36.6
north_deg = 36.6216
west_deg = -84.25
east_deg = -84.2232
alt_min_amsl_m = 300.0
alt_max_amsl_m = 950.0

[[vehicles]]
name = "uav1"
initial_position = {{lat_deg = {START[0]}, lon_deg = {START[1]}, alt_agl_m = 170.0}}

[[base_stations]]
name = "base"
position = {{lat_deg = 36.6063074, lon_deg = -84.2377052, alt_amsl_m = 420.0}}

[[tasks_from]]
file = "line.geojson"
standoff_agl_m = 160.0
spacing_m = 200.0

[tin]
max_triangles = "auto"
"""


def _geojson(coords, properties=None, kind="LineString"):
    return {"type": "Feature", "properties": properties or {}, "geometry": {"type": kind, "coordinates": coords}}


@pytest.fixture
def geo_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path / "artifacts"))
    line = _geojson([[lon, lat] for lat, lon in LINE], {"name": "west-line"})
    (tmp_path / "line.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": [line]}))
    (tmp_path / "geo.toml").write_text(SCENARIO)
    return tmp_path


class Reference:
    """ENU -> geodetic by a second route: the ENU rotation written out, ECEF <-> WGS 84 by PROJ's
    geocentric CRS (EPSG:4978 / 4979), and the DEM's ground by scipy's bilinear interpolation."""

    def __init__(self, frame, dem_path):
        self.frame = frame
        self.to_ecef = Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)
        lat0, lon0 = math.radians(frame.lat_deg), math.radians(frame.lon_deg)
        self.origin = np.array(self.to_ecef.transform(frame.lon_deg, frame.lat_deg, frame.h_m + frame.geoid_undulation_m))
        self.rot = np.array([[-math.sin(lon0), math.cos(lon0), 0.0],
                             [-math.sin(lat0) * math.cos(lon0), -math.sin(lat0) * math.sin(lon0), math.cos(lat0)],
                             [math.cos(lat0) * math.cos(lon0), math.cos(lat0) * math.sin(lon0), math.sin(lat0)]])
        with rasterio.open(dem_path) as src:
            values = src.read(1).astype(float)
            t = src.transform
        lons = t.c + t.a * (np.arange(values.shape[1]) + 0.5)
        lats = t.f + t.e * (np.arange(values.shape[0]) + 0.5)
        self.ground = RegularGridInterpolator((lats[::-1], lons), values[::-1], method="linear")

    def geodetic(self, enu):
        ecef = self.origin + np.asarray(enu) @ self.rot
        lon, lat, h = self.to_ecef.transform(ecef[:, 0], ecef[:, 1], ecef[:, 2], direction="INVERSE")
        return np.asarray(lat), np.asarray(lon), np.asarray(h) - self.frame.geoid_undulation_m


def test_positions_convert_exactly_by_an_independent_route(geo_dir):
    s = load_scenario(geo_dir / "geo.toml", dem_directory=geo_dir / "dems")
    frame = s.geographic["frame"]
    assert frame["geoid_undulation_m"] == pytest.approx(geoid_undulation_m(*ORIGIN), abs=1e-9)
    from terrain import EnuFrame
    ref = Reference(EnuFrame(frame["lat_deg"], frame["lon_deg"], frame["h_m"], frame["geoid_undulation_m"]),
                    jacksboro_dem_path(geo_dir / "dems"))
    points = np.array([s.vehicles[0].initial_position_m, s.landing_m, s.base_stations[0].position_m])
    lat, lon, h = ref.geodetic(points)
    np.testing.assert_allclose(lat, [START[0], LANDING[0], 36.6063074], atol=1e-9)
    np.testing.assert_allclose(lon, [START[1], LANDING[1], -84.2377052], atol=1e-9)
    ground = ref.ground(np.column_stack([lat, lon]))
    np.testing.assert_allclose(h[:2] - ground[:2], [170.0, 170.0], atol=0.01)  # above the ground there
    assert h[2] == pytest.approx(420.0, abs=0.01)                              # above mean sea level
    # the waypoints along the line: its ends, evenly spaced at most spacing_m, standoff above the ground
    wps = np.array(s.tasks[0].waypoints_m)
    lat, lon, h = ref.geodetic(wps)
    np.testing.assert_allclose([lat[0], lon[0], lat[-1], lon[-1]], [*LINE[0], *LINE[-1]], atol=1e-9)
    np.testing.assert_allclose(h - ref.ground(np.column_stack([lat, lon])), 160.0, atol=0.01)
    # the box: inside the latitude-longitude box, heights at the origin
    lim = s.limits
    corners = np.array([[lim.x_min_m, lim.y_min_m, 0.0], [lim.x_max_m, lim.y_max_m, 0.0],
                        [lim.x_min_m, lim.y_max_m, 0.0], [lim.x_max_m, lim.y_min_m, 0.0]])
    lat, lon, _ = ref.geodetic(corners)
    assert (lat >= 36.6 - 1e-9).all() and (lat <= 36.6216 + 1e-9).all()
    assert (lon >= -84.25 - 1e-9).all() and (lon <= -84.2232 + 1e-9).all()
    assert lim.x_max_m - lim.x_min_m > 2390 and lim.y_max_m - lim.y_min_m > 2390
    assert ref.geodetic(np.array([[0.0, 0.0, lim.z_min_m]]))[2][0] == pytest.approx(300.0, abs=1e-6)
    # both forms are recorded
    assert s.geographic["fields"]["vehicles[0].initial_position"]["alt_agl_m"] == 170.0
    assert s.geographic["fields"]["tasks_from"][0]["file"] == "line.geojson"


def test_a_geographic_scenario_plans_as_its_enu_form(geo_dir, capsys):
    assert cli.main(["scenario", "convert", str(geo_dir / "geo.toml"), "-o", str(geo_dir / "enu.toml")]) == 0
    enu_text = (geo_dir / "enu.toml").read_text()
    assert "\nlat_deg" not in enu_text and " lat_deg" not in enu_text and "tasks_from" not in enu_text
    plans = []
    for name in ("geo.toml", "enu.toml"):
        s = load_scenario(geo_dir / name, dem_directory=geo_dir / "dems")
        grid, tin = scenario_terrain(s, *scenario_dem(s, geo_dir / "dems"))
        result = plan_once(s, tin, grid=grid, solve_options=SolveOptions(time_limit_s=30, mip_gap=0.01))
        assert result.plan is not None and result.checker_ok
        plans.append(result.plan.trajectory.sort_values(["vehicle", "step"])[["x_m", "y_m", "z_m"]].to_numpy())
    assert plans[0].shape == plans[1].shape
    assert np.abs(plans[0] - plans[1]).max() <= 0.01


def test_line_waypoints_are_evenly_spaced_and_keep_the_ends():
    xy = np.array([[0.0, 0.0], [300.0, 0.0], [300.0, 250.0]])
    pts = line_waypoints(xy, 100.0)
    steps = np.hypot(*np.diff(pts, axis=0).T)
    assert len(pts) == 7 and np.allclose(pts[0], xy[0]) and np.allclose(pts[-1], xy[-1])
    assert steps.max() <= 100.0 + 1e-9 and np.allclose(steps[:3], 550.0 / 6)  # along the line, not the chord


KML = """<?xml version="1.0" encoding="UTF-8"?>
<kml xmlns="http://www.opengis.net/kml/2.2"><Document>
<Placemark><name>power-line</name><LineString><coordinates>{coords}</coordinates></LineString></Placemark>
</Document></kml>
"""


def _load_with_tasks(tmp_path, tasks_from: str):
    text = SCENARIO.replace('[[tasks_from]]\nfile = "line.geojson"\nstandoff_agl_m = 160.0\nspacing_m = 200.0\n', tasks_from)
    (tmp_path / "s.toml").write_text(text)
    return load_scenario(tmp_path / "s.toml", dem_directory=tmp_path / "dems")


def test_tasks_from_a_kml_line(tmp_path):
    coords = " ".join(f"{lon},{lat},0" for lat, lon in LINE)
    (tmp_path / "line.kml").write_text(KML.format(coords=coords))
    s = _load_with_tasks(tmp_path, '[[tasks_from]]\nfile = "line.kml"\nstandoff_agl_m = 150.0\nspacing_m = 120.0\n')
    (task,) = s.tasks
    assert task.name == "power-line"
    wps = np.array(task.waypoints_m)
    steps = np.hypot(*np.diff(wps[:, :2], axis=0).T)
    length = sum(math.dist(a, b) for a, b in zip(wps[:-1, :2], wps[1:, :2]))
    assert len(wps) == math.ceil(length / 120.0 - 1e-6) + 1 or len(wps) == math.ceil(length / 120.0) + 1
    assert steps.max() <= 120.0 + 0.5  # metres at ground level, measured at the flight height
    grid, _ = scenario_terrain(s, *scenario_dem(s, tmp_path / "dems"))
    agl = wps[:, 2] - grid.height_at(wps[:, 0], wps[:, 1])
    np.testing.assert_allclose(agl, 150.0, atol=1.0)  # against the ingested 10 m grid (its interpolation)


def test_tasks_from_geojson_points_grouped_and_a_csv(tmp_path):
    features = [_geojson([lon, lat], {"task": "A", "name": "A"}, "Point") for lat, lon in LINE[:2]]
    features.append(_geojson([LINE[2][1], LINE[2][0]], {"task": "B", "name": "tower-7"}, "Point"))
    (tmp_path / "points.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    (tmp_path / "towers.csv").write_text("name,lat,lon\n" + "".join(f"t{k},{lat},{lon}\n" for k, (lat, lon) in enumerate(LINE)))
    s = _load_with_tasks(tmp_path, '[[tasks_from]]\nfile = "points.geojson"\nstandoff_agl_m = 150.0\n\n'
                                   '[[tasks_from]]\nfile = "towers.csv"\nstandoff_agl_m = 150.0\n')
    names = [t.name for t in s.tasks]
    assert names == ["A", "tower-7", "t0", "t1", "t2"]
    assert [len(t.waypoints_m) for t in s.tasks] == [2, 1, 1, 1, 1]
    np.testing.assert_allclose(s.tasks[0].waypoints_m[1], s.tasks[3].waypoints_m[0], atol=1e-6)  # one place, one point


@pytest.mark.parametrize("edit, field", [
    (lambda t: t.replace("alt_agl_m = 170.0}\n\n[[base", "alt_agl_m = 170.0, alt_amsl_m = 500.0}\n\n[[base"),
     "vehicles[0].initial_position"),
    (lambda t: t.replace('name = "uav1"\n', 'name = "uav1"\ninitial_position_m = [1.0, 2.0, 3.0]\n'),
     "vehicles[0].initial_position"),
    (lambda t: t.replace(f"lat_deg = {START[0]}", "lat_deg = 37.9"), "vehicles[0].initial_position"),
    (lambda t: t.replace('file = "line.geojson"', 'file = "missing.kml"'), "tasks_from[0].file"),
    (lambda t: t.replace("standoff_agl_m = 160.0\n", ""), "tasks_from[0].standoff_agl_m"),
    (lambda t: t.replace("west_deg = -84.25", "west_deg = -84.2"), "limits"),
])
def test_bad_geographic_input_names_the_field(geo_dir, edit, field):
    path = geo_dir / "bad.toml"
    path.write_text(edit(SCENARIO))
    with pytest.raises(ScenarioError) as err:
        load_scenario(path, dem_directory=geo_dir / "dems")
    assert err.value.field.startswith(field), err.value
    assert str(path) in str(err.value) or "missing.kml" in str(err.value)


def test_another_origin_for_a_geographic_scenario_is_refused(geo_dir):
    s = load_scenario(geo_dir / "geo.toml", dem_directory=geo_dir / "dems")
    with pytest.raises(ScenarioError, match="geographic form") as err:
        scenario_dem(s, geo_dir / "dems", origin=(36.61, -84.24, 0.0))
    assert err.value.field == "terrain"


def test_a_no_fly_zone_in_geographic_form(geo_dir):
    zone = """
[[no_fly_zones]]
name = "substation"
polygon = [{lat_deg = 36.6080, lon_deg = -84.2420}, {lat_deg = 36.6080, lon_deg = -84.2400},
           {lat_deg = 36.6095, lon_deg = -84.2400}]
alt_max_amsl_m = 700.0
"""
    (geo_dir / "zone.toml").write_text(SCENARIO + zone)
    s = load_scenario(geo_dir / "zone.toml", dem_directory=geo_dir / "dems")
    (z,) = s.no_fly_zones
    from terrain import EnuFrame
    f = s.geographic["frame"]
    frame = EnuFrame(f["lat_deg"], f["lon_deg"], f["h_m"], f["geoid_undulation_m"])
    x, y, _ = frame.geodetic_to_enu([36.6080, 36.6080, 36.6095], [-84.2420, -84.2400, -84.2400], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(np.array(z.polygon_m), np.column_stack([x, y]), atol=1e-6)
    ring = np.array(z.polygon_m)
    area2 = np.sum(ring[:, 0] * np.roll(ring[:, 1], -1) - np.roll(ring[:, 0], -1) * ring[:, 1])
    assert area2 > 0  # still counter-clockwise
    assert z.z_max_m == pytest.approx(700.0, abs=1e-6) and z.z_min_m == -1e4  # at the origin, whose h is 0


def test_points_with_an_empty_task_field_are_tasks_of_their_own_and_names_do_not_clash(tmp_path):
    features = [_geojson([lon, lat], {"task": None, "name": "uav1" if k == 0 else None}, "Point")
                for k, (lat, lon) in enumerate(LINE)]
    (tmp_path / "points.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    s = _load_with_tasks(tmp_path, '[[tasks_from]]\nfile = "points.geojson"\nstandoff_agl_m = 150.0\n')
    assert [t.name for t in s.tasks] == ["uav1-2", "points-2", "points-3"]  # "uav1" is a vehicle's name


def test_a_gis_file_that_cannot_be_read_names_the_scenario_and_the_entry(tmp_path):
    (tmp_path / "broken.kml").write_text("<kml><not closed")
    with pytest.raises(ScenarioError) as err:
        _load_with_tasks(tmp_path, '[[tasks_from]]\nfile = "broken.kml"\nstandoff_agl_m = 150.0\n')
    assert err.value.path == str(tmp_path / "s.toml") and err.value.field == "tasks_from[0].file"
    assert "broken.kml cannot be read as a GIS file" in str(err.value)


GIS_ENTRY = '[[tasks_from]]\nfile = "{file}"\nstandoff_agl_m = 150.0\n{extra}'


def _gis_error(tmp_path, file: str, extra: str = "") -> ScenarioError:
    with pytest.raises(ScenarioError) as err:
        _load_with_tasks(tmp_path, GIS_ENTRY.format(file=file, extra=extra))
    assert err.value.path == str(tmp_path / "s.toml"), err.value
    assert err.value.field.startswith("tasks_from[0]"), err.value
    return err.value


def test_a_csv_row_with_a_bad_latitude_is_refused_not_dropped(tmp_path):
    (tmp_path / "towers.csv").write_text("name,lat,lon\n"
                                         f"t0,{LINE[0][0]},{LINE[0][1]}\nt1,36.6N,{LINE[1][1]}\n")
    err = _gis_error(tmp_path, "towers.csv")
    assert "row 2 (line 3) ('t1')" in str(err) and "'36.6N'" in str(err)


def test_a_feature_without_a_geometry_is_refused_naming_it(tmp_path):
    features = [_geojson([LINE[0][1], LINE[0][0]], {"name": "mast"}, "Point"),
                {"type": "Feature", "properties": {"name": "lost"}, "geometry": None}]
    (tmp_path / "points.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    err = _gis_error(tmp_path, "points.geojson")
    assert "feature 1 ('lost')" in str(err) and "no geometry" in str(err)


def test_a_kml_line_of_one_point_is_refused_not_a_traceback(tmp_path):
    (tmp_path / "line.kml").write_text(KML.format(coords=f"{LINE[0][1]},{LINE[0][0]},0"))
    err = _gis_error(tmp_path, "line.kml")
    assert "feature 0 ('power-line')" in str(err) and "at least two points" in str(err)


def test_a_folder_and_a_csv_without_coordinates_are_named_for_what_they_are(tmp_path):
    (tmp_path / "towers").mkdir()
    assert "is a folder" in str(_gis_error(tmp_path, "towers"))
    (tmp_path / "towers.csv").write_text("name,north,east\nt0,36.6,-84.2\n")
    err = _gis_error(tmp_path, "towers.csv")
    assert "needs a longitude column (lon, longitude, lon_deg, x)" in str(err) and "name, north, east" in str(err)


def test_a_spacing_far_too_small_names_spacing_m_at_once(tmp_path):
    coords = " ".join(f"{lon},{lat},0" for lat, lon in LINE)
    (tmp_path / "line.kml").write_text(KML.format(coords=coords))
    err = _gis_error(tmp_path, "line.kml", "spacing_m = 0.05\n")
    assert err.field == "tasks_from[0].spacing_m" and "raise spacing_m to at least" in str(err)


@pytest.mark.parametrize("edit, field, written", [
    (("standoff_agl_m = 160.0", "standoff_agl_m = 60.0"), "tasks[0].waypoints_m[0]",
     "tasks_from[0]: feature 0 ('west-line') of line.geojson, waypoint 0 along it (lat 36.607209, lon -84.245529, "
     "60 m above the ground)"),
    (("alt_agl_m = 170.0}}\n\n[terrain]".replace("}}", "}"), "alt_agl_m = 30.0}\n\n[terrain]"), "landing_m",
     "landing = {'lat_deg': 36.6045052, 'lon_deg': -84.2388231, 'alt_agl_m': 30.0}"),
], ids=["gis-feature", "geographic-field"])
def test_an_error_after_the_conversion_names_the_position_as_written(geo_dir, capsys, edit, field, written):
    """A waypoint of a GIS line, or the landing written in lat/lon, too low to clear the terrain: the
    error names the ENU field and, beside it, the feature or field the user wrote, with its lat/lon."""
    text = SCENARIO.replace(*edit)
    assert text != SCENARIO
    (geo_dir / "low.toml").write_text(text)
    assert cli.main(["scenario", "check", str(geo_dir / "low.toml")]) == 2
    err = capsys.readouterr().err
    assert f"{field}:" in err and f"[written as {written}]" in err and "Traceback" not in err
