"""``dtnplan export RUN --format ...``: a run's plan for the tools users fly and network with."""

from __future__ import annotations

import argparse
import datetime as dt
import json
from pathlib import Path

FORMATS = ("qgc", "wpl", "kml", "geojson", "ion", "hdtn")


def add_parser(sub) -> None:
    p = sub.add_parser("export", help="export a run's plan: QGC .plan, Mission Planner WPL, KML, GeoJSON, ION, HDTN")
    p.add_argument("run", help="run id (under artifacts/runs) or run folder")
    p.add_argument("--format", choices=FORMATS + ("all",), action="append", required=True)
    p.add_argument("--iteration", type=int, help="which iteration (default: the final one)")
    p.add_argument("--relative-alt", action="store_true", help="missions in MAVLink frame 3 (relative to home)")
    p.add_argument("--start", help="plan start time, ISO 8601 UTC (default: the run's creation time)")
    p.add_argument("--out", type=Path, help="output folder (default: <run>/exports)")
    p.set_defaults(handler=run)


def write_text(path: Path, text: str) -> Path:
    from terrain.atomic import atomic_path

    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return path


def export_run(run: str, formats, iteration=None, relative_alt=False, start=None, out=None) -> list[Path]:
    from flows.runs import load_manifest
    from planner.exports import contacts, missions, tracks
    from planner.reports import read_table
    from planner.scenario import Scenario
    from terrain import read_grid_geotiff

    directory, manifest = load_manifest(run)
    scenario = Scenario.model_validate_json((directory / "scenario.json").read_text())
    frame = read_grid_geotiff(directory / "terrain.tif").frame
    traj_all = read_table(directory, "trajectory")
    if traj_all.empty:
        raise ValueError(f"run {manifest['run_id']} has no plan to export")
    k = iteration or int(traj_all.iteration.max())
    if k not in set(traj_all.iteration):
        raise ValueError(f"run {manifest['run_id']} has no plan for iteration {k} (it has {sorted(set(traj_all.iteration))})")
    traj = traj_all[traj_all.iteration == k]
    t0 = dt.datetime.fromisoformat(start or manifest["created"]).astimezone(dt.timezone.utc)
    out = out or directory / "exports"
    run_id = manifest["run_id"]
    formats = FORMATS if "all" in formats else formats
    frame_code = missions.FRAME_RELATIVE if relative_alt else missions.FRAME_MSL
    written = []
    for vehicle, rows in traj.groupby("vehicle"):
        if "qgc" in formats:
            plan = missions.qgc_plan(frame, rows, scenario.dt_s, run_id, vehicle, frame_code)
            written.append(write_text(out / f"{vehicle}.plan", json.dumps(plan, indent=1)))
            written.append(write_text(out / f"{vehicle}.plan.meta.json",
                                      json.dumps(missions.qgc_sidecar(run_id, vehicle, frame_code, scenario.dt_s), indent=1)))
        if "wpl" in formats:
            written.append(write_text(out / f"{vehicle}.waypoints", missions.wpl_text(frame, rows, scenario.dt_s, frame_code)))
    if "kml" in formats:
        written.append(write_text(out / "plan.kml", tracks.kml_document(frame, scenario, traj, t0, run_id)))
    if "geojson" in formats:
        buffers = read_table(directory, "buffers")
        doc = tracks.geojson_document(frame, scenario, traj, buffers[buffers.iteration == k], t0, run_id)
        written.append(write_text(out / "plan.geojson", json.dumps(doc)))
    if {"ion", "hdtn"} & set(formats):
        if scenario.communication is None:
            raise ValueError(f"scenario {scenario.name!r} has no communication: no contact plan")
        links = read_table(directory, "links")
        links = links[links.iteration == k]
        numbers = contacts.node_numbers(scenario)
        written.append(write_text(out / "node_numbers.json", json.dumps(numbers, indent=1)))
        for used_only, suffix in ((False, ""), (True, "-used")):
            table = contacts.contact_table(scenario, traj, links, used_only=used_only)
            if "ion" in formats:
                written.append(write_text(out / f"contacts{suffix}.ionrc", contacts.ion_text(table, numbers,
                                                                                             t0.strftime("%Y/%m/%d-%H:%M:%S"))))
            if "hdtn" in formats:
                written.append(write_text(out / f"contacts{suffix}.hdtn.json", contacts.dumps_hdtn(contacts.hdtn_json(table, numbers))))
    return written


def run(args: argparse.Namespace) -> int:
    written = export_run(args.run, args.format, args.iteration, args.relative_alt, args.start, args.out)
    for path in written:
        print(path)
    return 0
