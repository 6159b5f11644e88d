"""``dtnplan export RUN --format ...``: a run's plan for the tools users fly and network with."""

from __future__ import annotations

import argparse
import datetime as dt
import json
from pathlib import Path

from ..errors import CommandError

FORMATS = ("qgc", "wpl", "kml", "geojson", "gpkg", "ion", "hdtn")
#: the contact plans: a scenario without a communication section has none ("all" leaves them out)
CONTACT_FORMATS = ("ion", "hdtn")


def add_parser(sub) -> None:
    from planner.reporting.exports.missions import ENDINGS, FIRMWARE_TYPES

    p = sub.add_parser("export", help="export a run's plan: QGC .plan, Mission Planner WPL, KML, GeoJSON, "
                                            "GeoPackage (QGIS), ION, HDTN")
    p.add_argument("run", help="run id (under artifacts/runs), run folder, or latest (the newest run)")
    p.add_argument("--format", choices=FORMATS + ("all",), action="append", required=True)
    p.add_argument("--iteration", type=int, help="which iteration (default: the final one)")
    p.add_argument("--relative-alt", action="store_true",
                   help="missions in MAVLink frame 3 (altitudes above home: the ground under the start)")
    p.add_argument("--home", nargs=2, type=float, metavar=("LAT", "LON"),
                   help="declared take-off site (home, at the DEM's ground there); default: the ground under each start")
    p.add_argument("--firmware", choices=sorted(FIRMWARE_TYPES), default="ardupilot",
                   help="autopilot the missions are for (default ardupilot)")
    p.add_argument("--takeoff", action="store_true", help="missions start with NAV_TAKEOFF to the start's altitude")
    p.add_argument("--end", choices=ENDINGS, default="none",
                   help="what a mission does at the landing waypoint (default none: a pilot takes over)")
    p.add_argument("--hdtn-time", choices=("relative", "unix"), default="relative",
                   help="HDTN contact times from the plan's load (default) or Unix times (HDTN's --use-unix-timestamp)")
    p.add_argument("--start", help="plan start time, ISO 8601 UTC, whole seconds (default: the run's creation "
                                   "time, rounded down to the second)")
    p.add_argument("--out", type=Path, help="output folder (default: <run>/exports)")
    p.set_defaults(handler=run)


def plan_start(start: str | None, created: str) -> dt.datetime:
    """The plan's start time, UTC, on a whole second (ION's ``@`` reference has no fractions)."""
    text = start or created
    try:
        t0 = dt.datetime.fromisoformat(text)
    except ValueError as exc:
        raise CommandError(f"--start {text!r} is not an ISO 8601 time (e.g. 2026-06-01T08:00:00Z)") from exc
    if t0.tzinfo is None:
        raise CommandError(f"--start {text!r} has no time zone: give it in UTC (e.g. {text}Z)")
    if start is not None and t0.microsecond:
        raise CommandError(f"--start {text!r} has fractions of a second: ION's contact plan reference takes whole "
                         "seconds, so every export starts on one")
    return t0.astimezone(dt.timezone.utc).replace(microsecond=0)


def write_text(path: Path, text: str) -> Path:
    from terrain.atomic import atomic_path

    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return path


def export_run(run: str, formats, iteration=None, relative_alt=False, start=None, out=None, *, home=None,
               firmware="ardupilot", takeoff=False, end="none", hdtn_time="relative") -> list[Path]:
    from flows.runs import load_manifest
    from planner.reporting.exports import contacts, missions, tracks
    from planner.reporting.exports.geo import ground_msl_m, heights_statement, home_point
    from planner.reporting.tables import read_table
    from planner.scenario.schema import Scenario, ScenarioError
    from terrain import read_grid_geotiff
    from terrain.ingest import frame_with_geoid

    directory, manifest = load_manifest(run)
    scenario = Scenario.model_validate_json((directory / "scenario.json").read_text())
    grid = read_grid_geotiff(directory / "terrain.tif")
    frame = frame_with_geoid(grid.frame, grid.source.vertical_datum)  # runs from before the geoid model: N now
    traj_all = read_table(directory, "trajectory")
    if traj_all.empty:
        raise CommandError(f"run {manifest['run_id']} has no plan to export")
    k = iteration or int(traj_all.iteration.max())
    if k not in set(traj_all.iteration):
        raise CommandError(f"run {manifest['run_id']} has no plan for iteration {k} (it has {sorted(set(traj_all.iteration))})")
    traj = traj_all[traj_all.iteration == k]
    t0 = plan_start(start, manifest["created"])
    out = out or directory / "exports"
    run_id = manifest["run_id"]
    requested, formats = formats, (FORMATS if "all" in formats else formats)
    options = missions.MissionOptions(missions.FRAME_RELATIVE if relative_alt else missions.FRAME_MSL,
                                      firmware, takeoff, end)
    v_max = {v.name: v.v_max_mps for v in scenario.vehicles}

    def ground_at(x_m, y_m):
        return ground_msl_m(frame, grid, x_m, y_m)

    written = []
    meta = {"run_id": run_id, "iteration": k, "plan_start_utc": t0.isoformat().replace("+00:00", "Z"),
            "geoid": {"undulation_m": frame.geoid_undulation_m, "model": frame.geoid_model},
            "heights": heights_statement(grid.source.vertical_datum, frame),
            "hdtn_time": hdtn_time, "missions": {}}
    for vehicle, rows in traj.groupby("vehicle"):
        start_xyz = rows.sort_values("step")[["x_m", "y_m", "z_m"]].to_numpy()[0]
        where = home_point(frame, grid, start_xyz, home)
        if {"qgc", "wpl"} & set(formats):
            speeds = missions.speed_report(rows, scenario.dt_s, v_max[vehicle])
            meta["missions"][vehicle] = missions.qgc_sidecar(run_id, vehicle, options, scenario.dt_s, where, speeds, frame)
        if "qgc" in formats:
            plan = missions.qgc_plan(frame, rows, scenario.dt_s, v_max[vehicle], where, ground_at, run_id, vehicle, options)
            written.append(write_text(out / f"{vehicle}.plan", json.dumps(plan, indent=1)))
            written.append(write_text(out / f"{vehicle}.plan.meta.json", json.dumps(meta["missions"][vehicle], indent=1)))
        if "wpl" in formats:
            written.append(write_text(out / f"{vehicle}.waypoints",
                                      missions.wpl_text(frame, rows, scenario.dt_s, v_max[vehicle], where, ground_at, options)))
    if "kml" in formats:
        written.append(write_text(out / "plan.kml", tracks.kml_document(frame, scenario, traj, t0, run_id)))
    if "geojson" in formats:
        buffers = read_table(directory, "buffers")
        doc = tracks.geojson_document(frame, scenario, traj, buffers[buffers.iteration == k], t0, run_id)
        doc["properties"]["heights"] = meta["heights"]
        written.append(write_text(out / "plan.geojson", json.dumps(doc)))
    if "gpkg" in formats:
        written.append(_geopackage(directory, manifest, scenario, frame, grid, traj, k, t0, out / "plan.gpkg"))
    if "all" in requested and scenario.communication is None:
        formats = tuple(f for f in formats if f not in CONTACT_FORMATS)  # no radios: no contact plan to export
    if {"ion", "hdtn"} & set(formats):
        if scenario.communication is None:
            raise ScenarioError(f"scenario {scenario.name!r} has no communication: no contact plan", field="communication")
        links = read_table(directory, "links")
        links = links[links.iteration == k]
        numbers = contacts.node_numbers(scenario)
        written.append(write_text(out / "node_numbers.json", json.dumps(numbers, indent=1)))
        epoch = t0.timestamp() if hdtn_time == "unix" else 0.0
        for used_only, suffix in ((False, ""), (True, "-used")):
            table = contacts.contact_table(scenario, traj, links, used_only=used_only)
            if "ion" in formats:
                written.append(write_text(out / f"contacts{suffix}.ionrc", contacts.ion_text(table, numbers,
                                                                                             t0.strftime("%Y/%m/%d-%H:%M:%S"))))
            if "hdtn" in formats:
                written.append(write_text(out / f"contacts{suffix}.hdtn.json",
                                          contacts.dumps_hdtn(contacts.hdtn_json(table, numbers, epoch))))
    written.append(write_text(out / "export.json", json.dumps(meta, indent=1)))
    return written


def _geopackage(directory, manifest, scenario, frame, grid, traj, k, t0, path: Path) -> Path:
    """plan.gpkg: the plan, its links and the bases' coverage as GeoPackage layers (planner.reporting.exports.geopackage)."""
    from planner.reporting.exports import geopackage
    from planner.reporting.tables import read_table
    from propagation.coverage import CoverageMap

    def of_iteration(name):
        table = read_table(directory, name)
        return table[table.iteration == k] if "iteration" in table else table
    links = of_iteration("links") if scenario.communication is not None else None
    maps = manifest.get("stages", {}).get("coverage-maps", {}).get("output", {})
    coverage = {base: CoverageMap.load(ref["path"]) for base, ref in maps.items() if Path(ref["path"]).is_file()}
    layers = geopackage.plan_layers(frame, grid, scenario, traj, of_iteration("visits"), of_iteration("buffers"), links,
                                    t0, coverage=coverage)
    return geopackage.write_geopackage(path, layers, geopackage.geopackage_metadata(
        manifest["run_id"], scenario.name, k, frame, grid.source.vertical_datum))


def run(args: argparse.Namespace) -> int:
    written = export_run(args.run, args.format, args.iteration, args.relative_alt, args.start, args.out,
                         home=args.home, firmware=args.firmware, takeoff=args.takeoff, end=args.end,
                         hdtn_time=args.hdtn_time)
    for path in written:
        print(path)
    return 0
