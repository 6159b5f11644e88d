"""Exports: round trips of every format (positions to 1 mm, times to 1 ms), vertical references,
and contact plans that carry what the plan sends."""

import datetime as dt
import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from flows.commands.export import export_run
from planner import SolveOptions, plan_once
from planner.exports import contacts, missions, tracks
from planner.exports.geo import to_enu, to_geodetic
from planner.rcon import link_report
from planner.solution import vehicle_positions
from planner.reports import trajectory_with_ground, write_table
from propagation import RadioConfig, analyse_links
from terrain import EnuFrame, TerrainGrid, build_tin, write_grid_geotiff
from tests.planner.tiny import relay_scenario

FRAME = EnuFrame(63.43, 10.40, 12.0, geoid_undulation_m=39.5)
START = "2026-06-01T08:00:00+00:00"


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
    assert origin.msl_m[0] == pytest.approx(12.0, abs=1e-6) and origin.ellipsoid_m[0] == pytest.approx(51.5, abs=1e-6)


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
        assert np.max(np.abs(to_enu(FRAME, [home[0]], [home[1]], [home[2]])[0] - xyz[0])) < 1e-3
        legs = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
        times = np.cumsum(legs / np.array([w[3] for w in wps]))  # flying each leg at its commanded speed
        assert np.max(np.abs(times - (t[1:] - t[0]))) < 1e-3
        assert {w[4] for w in wps} == {0}  # frame 0: above mean sea level


def test_qgc_fields_and_relative_altitude(run_folder):
    sc, plan, _, d, _ = run_folder
    doc = json.loads((d / "exports" / "uav1.plan").read_text())
    assert doc["fileType"] == "Plan" and doc["version"] == 1 and "tiny-run" in doc["groundStation"]
    m = doc["mission"]
    for key in ("version", "firmwareType", "vehicleType", "cruiseSpeed", "hoverSpeed", "plannedHomePosition", "items"):
        assert key in m
    assert all(len(i["params"]) == 7 for i in m["items"]) and all(i["frame"] != 10 for i in m["items"])
    rel = missions.qgc_plan(FRAME, plan.trajectory[plan.trajectory.vehicle == "uav1"], sc.dt_s, "x", "uav1",
                            missions.FRAME_RELATIVE)
    abs_alt = [i["params"][6] for i in m["items"] if i["command"] == 16]
    rel_alt = [i["params"][6] for i in rel["mission"]["items"] if i["command"] == 16]
    assert np.allclose(np.array(abs_alt) - np.array(rel_alt), m["plannedHomePosition"][2])


def test_kml_is_well_formed_with_matching_when_and_coords(run_folder):
    sc, plan, _, d, _ = run_folder
    text = (d / "exports" / "plan.kml").read_text()
    ET.fromstring(text)
    found = tracks.read_kml_tracks(text)
    assert set(found) == {"uav1", "uav2"}
    t0 = dt.datetime.fromisoformat(START)
    for v, (whens, coords) in found.items():
        assert len(whens) == len(coords) == sc.n_steps + 1
        rows = plan.trajectory[plan.trajectory.vehicle == v].sort_values("step")
        back = to_enu(FRAME, coords[:, 1], coords[:, 0], coords[:, 2])
        assert np.max(np.abs(back - rows[["x_m", "y_m", "z_m"]].to_numpy())) < 1e-3
        seconds = [(dt.datetime.fromisoformat(w.replace("Z", "+00:00")) - t0).total_seconds() for w in whens]
        assert np.max(np.abs(np.array(seconds) - rows.t_s.to_numpy())) < 1e-3
    assert "altitudeMode>absolute" in text


def test_geojson_heights_are_ellipsoidal(run_folder):
    sc, plan, _, d, _ = run_folder
    doc = json.loads((d / "exports" / "plan.geojson").read_text())
    lines = [f for f in doc["features"] if f["geometry"]["type"] == "LineString"]
    points = [f for f in doc["features"] if f["geometry"]["type"] == "Point"]
    assert len(lines) == 2 and len(points) == 2 * (sc.n_steps + 1)
    for f in lines:
        c = np.array(f["geometry"]["coordinates"])
        assert c.shape[1] == 3 and len(f["properties"]["times"]) == len(c)
        rows = plan.trajectory[plan.trajectory.vehicle == f["properties"]["vehicle"]].sort_values("step")
        back = to_enu(FRAME, c[:, 1], c[:, 0], c[:, 2] - FRAME.geoid_undulation_m)
        assert np.max(np.abs(back - rows[["x_m", "y_m", "z_m"]].to_numpy())) < 1e-3
    assert {"t", "sensing", "stored_mbit", "step"} <= set(points[0]["properties"])
    assert doc["properties"]["height_reference"].startswith("WGS 84 ellipsoid")


def test_contact_plans_do_not_overlap_and_carry_the_plan(run_folder):
    sc, plan, links, d, _ = run_folder
    numbers = json.loads((d / "exports" / "node_numbers.json").read_text())
    ion = contacts.read_ion((d / "exports" / "contacts.ionrc").read_text())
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
