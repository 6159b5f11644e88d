"""QGroundControl ``.plan`` and Mission Planner ``QGC WPL 110`` missions, one per UAV.

Every plan step becomes a MAV_CMD_NAV_WAYPOINT (16), preceded by a DO_CHANGE_SPEED (178) with the
leg's ground speed, so flying the mission reproduces the plan's timing as closely as the format
allows (hold 0 s). The mission ends at the landing waypoint (landing is a pilot's job, as in the
paper). Altitudes: frame 0 (above mean sea level, the default) or frame 3 (relative to home); never
frame 10 (the autopilot's terrain data is not our DEM). The run id is in the ground-station field.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd

from .geo import MSL, RELATIVE, to_geodetic

NAV_WAYPOINT, DO_CHANGE_SPEED = 16, 178
FRAME_MSL, FRAME_RELATIVE = 0, 3


def mission_items(frame, trajectory: pd.DataFrame, dt_s: float, altitude_frame: int = FRAME_MSL):
    """Home (lat, lon, alt AMSL) and the items [(command, frame, params7)] of one vehicle."""
    rows = trajectory.sort_values("step")
    landed = rows.landed.to_numpy(dtype=bool) if "landed" in rows else np.zeros(len(rows), bool)
    last = int(np.argmax(landed)) if landed.any() else len(rows) - 1
    xyz = rows[["x_m", "y_m", "z_m"]].to_numpy()[: last + 1]
    geo = to_geodetic(frame, xyz)
    home = (float(geo.lat_deg[0]), float(geo.lon_deg[0]), float(geo.msl_m[0]))
    items = []
    for k in range(1, len(xyz)):
        speed = float(np.linalg.norm(xyz[k] - xyz[k - 1]) / dt_s)
        items.append((DO_CHANGE_SPEED, 2, [1.0, speed, -1.0, 0.0, 0.0, 0.0, 0.0]))
        alt = float(geo.msl_m[k]) - (home[2] if altitude_frame == FRAME_RELATIVE else 0.0)
        items.append((NAV_WAYPOINT, altitude_frame, [0.0, 0.0, 0.0, None, float(geo.lat_deg[k]),
                                                     float(geo.lon_deg[k]), alt]))
    return home, items


def qgc_plan(frame, trajectory, dt_s, run_id: str, vehicle: str, altitude_frame: int = FRAME_MSL) -> dict:
    home, items = mission_items(frame, trajectory, dt_s, altitude_frame)
    speeds = [p[1] for c, _, p in items if c == DO_CHANGE_SPEED]
    out = []
    for n, (command, frm, params) in enumerate(items, start=1):
        item = {"type": "SimpleItem", "doJumpId": n, "autoContinue": True, "command": command, "frame": frm,
                "params": params}
        if command == NAV_WAYPOINT:
            item.update({"Altitude": params[6], "AltitudeMode": 2 if frm == FRAME_MSL else 1, "AMSLAltAboveTerrain": None})
        out.append(item)
    return {
        "fileType": "Plan", "version": 1, "groundStation": f"dtnplan run {run_id} ({vehicle})",
        "mission": {"version": 2, "firmwareType": 3, "vehicleType": 1,
                    "cruiseSpeed": float(np.median(speeds)) if speeds else 0.0,
                    "hoverSpeed": float(np.median(speeds)) if speeds else 0.0,
                    "globalPlanAltitudeMode": 2 if altitude_frame == FRAME_MSL else 1,
                    "plannedHomePosition": list(home), "items": out},
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
    }


def qgc_sidecar(run_id, vehicle, altitude_frame, dt_s) -> dict:
    return {"run_id": run_id, "vehicle": vehicle, "dt_s": dt_s,
            "altitude_reference": MSL if altitude_frame == FRAME_MSL else RELATIVE,
            "plannedHomePosition_altitude": MSL, "items": "DO_CHANGE_SPEED (leg speed) + NAV_WAYPOINT per plan step"}


def wpl_text(frame, trajectory, dt_s, altitude_frame: int = FRAME_MSL) -> str:
    home, items = mission_items(frame, trajectory, dt_s, altitude_frame)
    lines = ["QGC WPL 110", "\t".join(map(str, [0, 1, FRAME_MSL, NAV_WAYPOINT, 0, 0, 0, 0,
                                                 f"{home[0]:.10f}", f"{home[1]:.10f}", f"{home[2]:.4f}", 1]))]
    for n, (command, frm, params) in enumerate(items, start=1):
        p = [0.0 if v is None else v for v in params]
        lines.append("\t".join(map(str, [n, 0, frm, command, p[0], f"{p[1]:.6f}", p[2], p[3],
                                          f"{p[4]:.10f}", f"{p[5]:.10f}", f"{p[6]:.4f}", 1])))
    return "\n".join(lines) + "\n"


def parse_mission_waypoints(items, dt_speeds=True):
    """(lat, lon, alt, speed) of each NAV_WAYPOINT with the speed set before it."""
    out, speed = [], math.nan
    for command, frm, params in items:
        if command == DO_CHANGE_SPEED:
            speed = params[1]
        elif command == NAV_WAYPOINT:
            out.append((params[4], params[5], params[6], speed, frm))
    return out


def read_qgc(text: str):
    plan = json.loads(text)
    if plan.get("fileType") != "Plan":
        raise ValueError("not a QGroundControl plan (fileType is not 'Plan')")
    m = plan["mission"]
    items = [(i["command"], i["frame"], i["params"]) for i in m["items"]]
    return tuple(m["plannedHomePosition"]), parse_mission_waypoints(items)


def read_wpl(text: str):
    lines = text.strip().splitlines()
    if not lines or lines[0].strip() != "QGC WPL 110":
        raise ValueError("not a QGC WPL 110 file")
    rows = [ln.split("\t") for ln in lines[1:]]
    home = (float(rows[0][8]), float(rows[0][9]), float(rows[0][10]))
    items = [(int(r[3]), int(r[2]), [float(v) for v in r[4:11]]) for r in rows[1:]]
    return home, parse_mission_waypoints(items)
