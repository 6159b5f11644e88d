"""Exports: round trips of every format (positions to 1 mm, times to 1 ms), vertical references,
speeds, mission starts and ends, and contact plans that carry what the plan sends. Checked with the
real parsers users run: pymavlink's MAVWPLoader (WPL), fastkml with the OGC KML 2.2 and gx XSDs (KML),
GDAL through pyogrio (KML, GeoJSON), geojson-pydantic (RFC 7946)."""

import datetime as dt
import json

import numpy as np
import pytest

from flows.commands.export import export_run
from planner import SolveOptions, plan_once
from planner.loop.tightening import link_report
from planner.model.solution import vehicle_positions
from planner.reporting.exports import contacts, missions, tracks
from planner.reporting.exports.geo import to_enu, to_geodetic
from planner.reporting.tables import trajectory_with_ground, write_table
from propagation import RadioConfig, analyse_links
from terrain import EnuFrame, TerrainGrid, build_tin, write_grid_geotiff
from terrain.geoid import geoid_undulation_m
from terrain.ingest import frame_with_geoid
from tests.planner.tiny import relay_scenario

FRAME = frame_with_geoid(EnuFrame(63.43, 10.40, 12.0), "mean sea level")  # N from EGM2008, as the ingest sets it
START = "2026-06-01T08:00:00.780+00:00"  # the run's creation time, with milliseconds
PLAN_START = dt.datetime(2026, 6, 1, 8, 0, 0, tzinfo=dt.timezone.utc)  # on the whole second
GROUND_MSL_M = 32.0  # the fixture's flat ground: ENU z 20 m over the origin's 12 m


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    """A run folder as the pipeline writes it (same writers), for a tiny relay plan."""
    xs, ys = np.arange(0.0, 2001.0, 50.0), np.arange(0.0, 1001.0, 50.0)
    z = np.full((len(ys), len(xs)), 20.0)
    grid = TerrainGrid(x_m=xs, y_m=ys, z_m=z, elevation_m=z + 12.0, frame=FRAME)
    tin = build_tin(grid, 1.0, 8)
    sc = relay_scenario(0.0).model_copy(update={"horizon_s": 80.0})
    result = plan_once(sc, tin, grid=grid, solve_options=SolveOptions(time_limit_s=30, mip_gap=0.05, progress=False))
    assert result.checker_ok
    plan = result.plan
    d = tmp_path_factory.mktemp("run") / "tiny-run"
    d.mkdir()
    (d / "scenario.json").write_text(sc.model_dump_json())
    write_grid_geotiff(grid, d / "terrain.tif")
    positions = vehicle_positions(plan.trajectory)
    positions["base"] = np.array(sc.base_stations[0].position_m)
    steps = np.arange(sc.n_steps + 1)
    analysis = analyse_links(positions, grid, RadioConfig(), t_s=steps * sc.dt_s, steps=steps)
    links = link_report(sc, plan, analysis[analysis.step >= 1], result.built.data.r_con_m)
    write_table([trajectory_with_ground(plan.trajectory, grid).assign(iteration=1)], "trajectory", d)
    write_table([plan.buffers.assign(iteration=1)], "buffers", d)
    write_table([plan.visits.assign(iteration=1)], "visits", d)
    write_table([links.assign(iteration=1)], "links", d)
    (d / "manifest.json").write_text(json.dumps({"run_id": "tiny-run", "created": START, "stages": {}, "iterations": []}))
    files = export_run(str(d), ["all"])
    return sc, plan, links, d, files


def test_enu_geodetic_round_trip_and_known_point():
    rng = np.random.default_rng(2)
    xyz = rng.uniform([-3000, -3000, 0], [3000, 3000, 600], (200, 3))
    geo = to_geodetic(FRAME, xyz)
    assert np.max(np.abs(to_enu(FRAME, geo.lat_deg, geo.lon_deg, geo.msl_m) - xyz)) < 1e-3
    origin = to_geodetic(FRAME, [[0.0, 0.0, 0.0]])
    assert origin.lat_deg[0] == pytest.approx(63.43, abs=1e-12) and origin.lon_deg[0] == pytest.approx(10.40, abs=1e-12)
    n_m = geoid_undulation_m(63.43, 10.40)
    assert FRAME.geoid_undulation_m == pytest.approx(n_m, abs=0.1) and FRAME.geoid_model.startswith("EGM2008")
    assert origin.msl_m[0] == pytest.approx(12.0, abs=1e-6) and origin.ellipsoid_m[0] == pytest.approx(12.0 + n_m, abs=0.1)


def plan_positions(plan, vehicle):
    rows = plan.trajectory[plan.trajectory.vehicle == vehicle].sort_values("step")
    last = int(np.argmax(rows.landed.to_numpy())) if rows.landed.any() else len(rows) - 1
    return rows[["x_m", "y_m", "z_m"]].to_numpy()[: last + 1], rows.t_s.to_numpy()[: last + 1]


@pytest.mark.parametrize("fmt", ["plan", "waypoints"])
def test_missions_round_trip(run_folder, fmt):
    sc, plan, _, d, _ = run_folder
    for v in sc.vehicles:
        text = (d / "exports" / f"{v.name}.{fmt}").read_text()
        home, wps = missions.read_qgc(text) if fmt == "plan" else missions.read_wpl(text)
        xyz, t = plan_positions(plan, v.name)
        lat, lon, alt = (np.array([w[k] for w in wps]) for k in range(3))
        assert np.max(np.abs(to_enu(FRAME, lat, lon, alt) - xyz[1:])) < 1e-3
        # home: the ground point under the start, where the autopilot arms
        assert np.max(np.abs(to_enu(FRAME, [home[0]], [home[1]], [home[2]])[0][:2] - xyz[0][:2])) < 1e-3
        assert home[2] == pytest.approx(GROUND_MSL_M, abs=1e-3)
        speeds = np.array([w[3] for w in wps])
        assert np.all(speeds <= v.v_max_mps + 1e-9)  # never above V_max
        legs = np.linalg.norm(np.diff(xyz, axis=0), axis=1)  # airspeed in still air: the 3-D leg
        capped = legs / sc.dt_s > v.v_max_mps
        assert np.allclose(legs[~capped] / speeds[~capped], sc.dt_s, atol=1e-5)  # each leg takes its step
        meta = json.loads((d / "exports" / "export.json").read_text())["missions"][v.name]["speeds"]
        assert meta["legs_capped_at_v_max"] == int(capped.sum()) and meta["speed_type"].startswith("airspeed")
        assert {w[4] for w in wps} == {0}  # frame 0: above mean sea level


def vehicle_rows(plan, vehicle):
    return plan.trajectory[plan.trajectory.vehicle == vehicle].sort_values("step")


def test_qgc_fields_and_relative_altitude_above_the_homes_ground(run_folder):
    sc, plan, _, d, _ = run_folder
    doc = json.loads((d / "exports" / "uav1.plan").read_text())
    assert doc["fileType"] == "Plan" and doc["version"] == 1 and "tiny-run" in doc["groundStation"]
    m = doc["mission"]
    for key in ("version", "firmwareType", "vehicleType", "cruiseSpeed", "hoverSpeed", "plannedHomePosition", "items"):
        assert key in m
    assert m["firmwareType"] == 3 and m["plannedHomePosition"][2] == pytest.approx(GROUND_MSL_M, abs=1e-3)
    assert all(len(i["params"]) == 7 for i in m["items"]) and all(i["frame"] != 10 for i in m["items"])
    assert {i["params"][0] for i in m["items"] if i["command"] == missions.DO_CHANGE_SPEED} == {0.0}  # airspeed
    rel_dir = d / "exports-relative"
    export_run(str(d), ["qgc", "wpl"], relative_alt=True, out=rel_dir)
    rel = json.loads((rel_dir / "uav1.plan").read_text())["mission"]
    abs_alt = [i["params"][6] for i in m["items"] if i["command"] == missions.NAV_WAYPOINT]
    rel_alt = [i["params"][6] for i in rel["items"] if i["command"] == missions.NAV_WAYPOINT]
    assert np.allclose(np.array(abs_alt) - np.array(rel_alt), GROUND_MSL_M)  # relative to the home's ground
    assert min(rel_alt) >= sc.terrain_clearance_m - 1.0  # every waypoint above the ground it flies over (flat)
    assert {i["frame"] for i in rel["items"] if i["command"] == missions.NAV_WAYPOINT} == {missions.FRAME_RELATIVE}


def test_pymavlink_loads_the_waypoint_files(run_folder):
    from pymavlink import mavwp

    sc, plan, _, d, _ = run_folder
    for v in sc.vehicles:
        loader = mavwp.MAVWPLoader()
        n = loader.load(str(d / "exports" / f"{v.name}.waypoints"))
        xyz, _ = plan_positions(plan, v.name)
        assert n == 1 + 2 * (len(xyz) - 1)  # home, then speed + waypoint per leg
        home = loader.wp(0)
        assert home.z == pytest.approx(GROUND_MSL_M, abs=1e-3)
        wps = [loader.wp(i) for i in range(1, n) if loader.wp(i).command == missions.NAV_WAYPOINT]
        back = to_enu(FRAME, [w.x for w in wps], [w.y for w in wps], [w.z for w in wps])
        assert np.max(np.abs(back - xyz[1:])) < 1e-3
        speeds = [loader.wp(i) for i in range(1, n) if loader.wp(i).command == missions.DO_CHANGE_SPEED]
        assert all(s.param1 == 0 and 0 < s.param2 <= v.v_max_mps + 1e-6 for s in speeds)


def test_takeoff_and_landing_items(run_folder):
    from pymavlink import mavwp

    sc, plan, _, d, _ = run_folder
    out = d / "exports-land"
    export_run(str(d), ["qgc", "wpl"], out=out, takeoff=True, end="land", firmware="px4")
    m = json.loads((out / "uav1.plan").read_text())["mission"]
    commands = [i["command"] for i in m["items"]]
    assert m["firmwareType"] == 12
    assert commands[:2] == [missions.NAV_TAKEOFF, missions.NAV_WAYPOINT]
    assert commands[-2:] == [missions.DO_LAND_START, missions.NAV_LAND]
    xyz, _ = plan_positions(plan, "uav1")
    take, land = m["items"][0], m["items"][-1]
    assert take["params"][6] == pytest.approx(to_geodetic(FRAME, [xyz[0]]).msl_m[0], abs=1e-3)
    assert land["params"][6] == pytest.approx(GROUND_MSL_M, abs=1e-3)  # down to the ground under the landing
    above = to_geodetic(FRAME, [xyz[-1]])  # straight below the landing waypoint
    assert (land["params"][4], land["params"][5]) == pytest.approx((above.lat_deg[0], above.lon_deg[0]), abs=1e-9)
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(out / "uav1.waypoints")) == 1 + len(m["items"])
    assert loader.wp(loader.count() - 1).command == missions.NAV_LAND
    for end, last in (("loiter", missions.NAV_LOITER_UNLIM), ("rtl", missions.NAV_RTL)):
        export_run(str(d), ["qgc"], out=d / f"exports-{end}", end=end)
        items = json.loads((d / f"exports-{end}" / "uav1.plan").read_text())["mission"]["items"]
        assert items[-1]["command"] == last
    with pytest.raises(ValueError, match="mission end"):
        missions.MissionOptions(end="crash")


def test_kml_validates_against_the_ogc_and_gx_schemas_and_reads_in_gdal(run_folder):
    import pyogrio
    from fastkml.validator import validate

    sc, plan, _, d, _ = run_folder
    path = d / "exports" / "plan.kml"
    assert validate(file_to_validate=path)
    text = path.read_text()
    found = tracks.read_kml_tracks(text)
    assert set(found) == {"uav1", "uav2"}
    for v, (whens, coords) in found.items():
        xyz, t = plan_positions(plan, v)
        assert len(whens) == len(coords) == len(xyz)  # the track ends at the landing
        back = to_enu(FRAME, coords[:, 1], coords[:, 0], coords[:, 2])
        assert np.max(np.abs(back - xyz)) < 1e-3
        seconds = [(dt.datetime.fromisoformat(w.replace("Z", "+00:00")) - PLAN_START).total_seconds() for w in whens]
        assert np.max(np.abs(np.array(seconds) - t)) < 1e-3
    assert "altitudeMode>absolute" in text
    # GDAL's plain KML driver: no gx:Track, but each vehicle's route as a LineString
    layer = pyogrio.list_layers(path)[0][0]
    meta, _, geometry, fields = pyogrio.raw.read(path, layer=layer)
    names = list(fields[meta["fields"].tolist().index("Name")])
    for v in ("uav1", "uav2"):
        wkb = geometry[names.index(f"{v} route")]
        kind = int.from_bytes(wkb[1:5], "little")
        assert kind in (1002, 0x80000002)  # LineString Z
        count = int.from_bytes(wkb[5:9], "little")
        coords = np.frombuffer(wkb[9:9 + 24 * count], dtype="<f8").reshape(count, 3)
        xyz, _ = plan_positions(plan, v)
        assert np.max(np.abs(to_enu(FRAME, coords[:, 1], coords[:, 0], coords[:, 2]) - xyz)) < 1e-3


def test_geojson_heights_are_msl_plus_the_geoid_models_undulation(run_folder):
    import pyogrio
    from geojson_pydantic import FeatureCollection

    sc, plan, _, d, _ = run_folder
    path = d / "exports" / "plan.geojson"
    doc = json.loads(path.read_text())
    FeatureCollection.model_validate(doc)  # RFC 7946 structure
    lines = [f for f in doc["features"] if f["geometry"]["type"] == "LineString"]
    points = [f for f in doc["features"] if f["geometry"]["type"] == "Point"]
    n_m = geoid_undulation_m(63.43, 10.40)
    assert doc["properties"]["geoid_undulation_m"] == pytest.approx(n_m, abs=0.1)
    assert doc["properties"]["geoid_model"].startswith("EGM2008")
    assert len(lines) == 2 and len(points) == sum(len(plan_positions(plan, v.name)[0]) for v in sc.vehicles)
    for f in lines:
        c = np.array(f["geometry"]["coordinates"])
        xyz, _ = plan_positions(plan, f["properties"]["vehicle"])
        assert c.shape == (len(xyz), 3) and len(f["properties"]["times"]) == len(c)
        msl = to_geodetic(FRAME, xyz).msl_m
        assert np.max(np.abs(c[:, 2] - (msl + n_m))) < 0.1  # ellipsoidal: MSL + N of the model
        back = to_enu(FRAME, c[:, 1], c[:, 0], c[:, 2] - FRAME.geoid_undulation_m)
        assert np.max(np.abs(back - xyz)) < 1e-3
    assert {"t", "sensing", "stored_mbit", "step"} <= set(points[0]["properties"])
    assert doc["properties"]["height_reference"].startswith("WGS 84 ellipsoid")
    meta, _, geometry, _ = pyogrio.raw.read(path)
    assert len(geometry) == len(doc["features"])


def test_contact_plans_do_not_overlap_and_carry_the_plan(run_folder):
    sc, plan, links, d, _ = run_folder
    numbers = json.loads((d / "exports" / "node_numbers.json").read_text())
    text = (d / "exports" / "contacts.ionrc").read_text()
    ion = contacts.read_ion(text)
    hdtn = json.loads((d / "exports" / "contacts.hdtn.json").read_text())["contacts"]
    assert len(ion) == len(hdtn) > 0
    for a, b in zip(ion, hdtn):
        assert b["rateBitsPerSec"] == 8 * a["rate_bytes"]
        assert (a["from"], a["to"], a["start"], a["stop"]) == (b["source"], b["dest"], b["startTime"], b["endTime"])
    by_pair = {}
    for c in ion:
        by_pair.setdefault((c["from"], c["to"]), []).append((c["start"], c["stop"]))
    for spans in by_pair.values():
        spans.sort()
        assert all(s2 >= e1 for (_, e1), (s2, _) in zip(spans, spans[1:])), "contacts of one pair must not overlap"
    used = contacts.read_ion((d / "exports" / "contacts-used.ionrc").read_text())
    for (step, tx, rx), rate in plan.flows.groupby(["step", "tx", "rx"]).rate_mbps.sum().items():
        t = step * sc.dt_s
        cover = [c for c in used if c["from"] == numbers[tx] and c["to"] == numbers[rx] and c["start"] <= t < c["stop"]]
        assert cover, f"flow {tx}->{rx} at step {step} has no contact"
        sent = plan.flows[(plan.flows.tx == tx) & (plan.flows.rx == rx) & (plan.flows.step * sc.dt_s >= cover[0]["start"])
                          & (plan.flows.step * sc.dt_s < cover[0]["stop"])].rate_mbps.sum() * sc.dt_s * 1e6 / 8
        assert cover[0]["rate_bytes"] * (cover[0]["stop"] - cover[0]["start"]) >= sent


def test_ion_ranges_once_per_pair_and_contacts_inside_the_flight(run_folder):
    sc, plan, links, d, _ = run_folder
    numbers = json.loads((d / "exports" / "node_numbers.json").read_text())
    text = (d / "exports" / "contacts.ionrc").read_text()
    assert text.splitlines()[1] == f"@ {PLAN_START:%Y/%m/%d-%H:%M:%S}"  # the plan starts on that whole second
    ranges = contacts.read_ion(text, "range")
    assert ranges and all(r["from"] < r["to"] for r in ranges)  # lower node first: covers both directions
    by_pair = {}
    for r in ranges:
        by_pair.setdefault((r["from"], r["to"]), []).append((r["start"], r["stop"]))
    for spans in by_pair.values():  # ionadmin refuses overlapping ranges of one pair
        spans.sort()
        assert all(s2 > e1 for (_, e1), (s2, _) in zip(spans, spans[1:]))
    for c in contacts.read_ion(text):
        pair = tuple(sorted((c["from"], c["to"])))
        assert any(s <= c["start"] and c["stop"] <= e for s, e in by_pair[pair]), "every contact has its range"
    names = {n: name for name, n in numbers.items()}
    landing_s = contacts.airborne_until_s(sc, plan.trajectory)
    for c in contacts.read_ion(text):
        ends = [landing_s.get(names[c["from"]], sc.horizon_s), landing_s.get(names[c["to"]], sc.horizon_s)]
        assert 0 <= c["start"] < c["stop"] <= min(ends) <= sc.horizon_s


def test_hdtn_unix_times_and_whole_second_start(run_folder):
    sc, plan, links, d, _ = run_folder
    out = d / "exports-unix"
    export_run(str(d), ["hdtn"], out=out, hdtn_time="unix")
    unix = json.loads((out / "contacts.hdtn.json").read_text())["contacts"]
    relative = json.loads((d / "exports" / "contacts.hdtn.json").read_text())["contacts"]
    assert [c["startTime"] - r["startTime"] for c, r in zip(unix, relative)] == [int(PLAN_START.timestamp())] * len(unix)
    with pytest.raises(ValueError, match="whole"):
        export_run(str(d), ["hdtn"], out=out, start="2026-06-01T08:00:00.5+00:00")


def test_exported_files_get_the_permissions_of_a_plain_write(run_folder):
    import os

    *_, files = run_folder
    mask = os.umask(0)
    os.umask(mask)
    assert {f.stat().st_mode & 0o777 for f in files} == {0o666 & ~mask}
