"""QGroundControl ``.plan`` and Mission Planner ``QGC WPL 110`` missions, one per UAV.

What the mission means, item by item:

- **Home** is the ground point under the vehicle's start (or a declared take-off site), at the DEM's
  ground height there: ArduPilot and PX4 set home where the vehicle arms, on the ground.
- **Altitudes**: MAVLink frame 0 (``MAV_FRAME_GLOBAL``, above mean sea level, the default) or frame 3
  (``MAV_FRAME_GLOBAL_RELATIVE_ALT``, above home); never frame 10 (the autopilot's terrain data is
  not our DEM).
- **Speed**: before each leg a ``DO_CHANGE_SPEED`` (178) with speed type 0, *airspeed*: a fixed-wing
  autopilot holds airspeed (ArduPlane takes a ground-speed change only as a minimum ground speed),
  and in still air the airspeed is the plan's 3-D speed along the leg, its length over dt. It is
  never above the vehicle's V_max: where the plan's speed polytope (2) allowed a leg a little faster
  (its corners reach V_max x the polytope factor), the leg is commanded at V_max and takes longer
  than dt (:func:`speed_report` counts them). With wind the ground speed, and so the timing, differs.
- **Start and end**: optionally a ``NAV_TAKEOFF`` (22) to the start's altitude and a waypoint at the
  start; every plan step a ``NAV_WAYPOINT`` (16, hold 0 s); at the landing waypoint the mission ends
  as chosen: ``none`` (the paper's hand-over to a pilot; ArduPlane switches to RTL when a mission
  ends), ``loiter`` (``NAV_LOITER_UNLIM``, 17), ``rtl`` (``NAV_RETURN_TO_LAUNCH``, 20) or ``land``
  (``DO_LAND_START``, 189, then ``NAV_LAND``, 21, to the ground under the landing waypoint).
- **Firmware**: ``ardupilot`` (QGC firmwareType 3) or ``px4`` (12). The items above mean the same on
  both (speed type 0 is airspeed on both; both start a mission landing at ``DO_LAND_START``); the
  firmware type tells QGroundControl which command set to offer when the plan is edited.

The run id is in the ground-station field.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from planner.errors import ExportError
from planner.reporting.exports.geo import MSL, RELATIVE, Home, to_geodetic

NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_RTL, NAV_LAND, NAV_TAKEOFF = 16, 17, 20, 21, 22
DO_CHANGE_SPEED, DO_LAND_START = 178, 189
FRAME_MSL, FRAME_RELATIVE = 0, 3
SPEED_AIRSPEED = 0
FIRMWARE_TYPES = {"ardupilot": 3, "px4": 12}
ENDINGS = ("none", "loiter", "rtl", "land")
#: minimum climb pitch of the take-off [deg] (NAV_TAKEOFF param 1, fixed wing)
TAKEOFF_PITCH_DEG = 15.0


@dataclass(frozen=True)
class MissionOptions:
    """altitude_frame : FRAME_MSL (0) or FRAME_RELATIVE (3)
    firmware : "ardupilot" or "px4"
    takeoff : start with NAV_TAKEOFF to the start's altitude, then a waypoint at the start
    end : "none" | "loiter" | "rtl" | "land" (module docstring)"""

    altitude_frame: int = FRAME_MSL
    firmware: str = "ardupilot"
    takeoff: bool = False
    end: str = "none"

    def __post_init__(self) -> None:
        if self.altitude_frame not in (FRAME_MSL, FRAME_RELATIVE):
            raise ExportError(f"altitude frame {self.altitude_frame!r}: use {FRAME_MSL} (MSL) or {FRAME_RELATIVE} (relative)")
        if self.firmware not in FIRMWARE_TYPES:
            raise ExportError(f"firmware {self.firmware!r}: use one of {sorted(FIRMWARE_TYPES)}")
        if self.end not in ENDINGS:
            raise ExportError(f"mission end {self.end!r}: use one of {ENDINGS}")


def landing_index(rows: pd.DataFrame) -> int | None:
    """The position, in one vehicle's step-ordered rows, of the step it lands at (None: it does not)."""
    landed = rows.landed.to_numpy(dtype=bool) if "landed" in rows else np.zeros(len(rows), bool)
    return int(np.argmax(landed)) if landed.any() else None


def flown_rows(trajectory: pd.DataFrame) -> pd.DataFrame:
    """One vehicle's rows from the start to its landing step (inclusive), in step order."""
    rows = trajectory.sort_values("step")
    last = landing_index(rows)
    return rows if last is None else rows.iloc[: last + 1]


def leg_speeds(xyz_m: np.ndarray, dt_s: float, v_max_mps: float) -> tuple[np.ndarray, np.ndarray]:
    """The plan's 3-D speed of each leg [m/s] and the airspeed commanded for it (at most V_max)."""
    planned = np.linalg.norm(np.diff(xyz_m, axis=0), axis=1) / dt_s
    return planned, np.minimum(planned, v_max_mps)


def mission_items(frame, trajectory: pd.DataFrame, dt_s: float, v_max_mps: float, home: Home,
                  ground_msl_at, options: MissionOptions = MissionOptions()):
    """The items [(command, frame, params7)] of one vehicle's mission.

    ``ground_msl_at(x_m, y_m)`` gives the DEM's ground [m above MSL] at an ENU point (for the landing).
    """
    rows = flown_rows(trajectory)
    xyz = rows[["x_m", "y_m", "z_m"]].to_numpy()
    geo = to_geodetic(frame, xyz)
    relative = options.altitude_frame == FRAME_RELATIVE

    def alt(msl_m: float) -> float:
        return float(msl_m) - (home.msl_m if relative else 0.0)

    def position(command, k, params4=(0.0, 0.0, 0.0, None)):
        return (command, options.altitude_frame, [*params4, float(geo.lat_deg[k]), float(geo.lon_deg[k]),
                                                  alt(geo.msl_m[k])])

    items = []
    if options.takeoff:
        items.append((NAV_TAKEOFF, options.altitude_frame, [TAKEOFF_PITCH_DEG, 0.0, 0.0, None, float(geo.lat_deg[0]),
                                                            float(geo.lon_deg[0]), alt(geo.msl_m[0])]))
        items.append(position(NAV_WAYPOINT, 0))
    _, commanded = leg_speeds(xyz, dt_s, v_max_mps)
    for k in range(1, len(xyz)):
        items.append((DO_CHANGE_SPEED, 2, [float(SPEED_AIRSPEED), float(commanded[k - 1]), -1.0, 0.0, 0.0, 0.0, 0.0]))
        items.append(position(NAV_WAYPOINT, k))
    last = len(xyz) - 1
    if options.end == "loiter":
        items.append(position(NAV_LOITER_UNLIM, last, (0.0, 0.0, 0.0, None)))
    elif options.end == "rtl":
        items.append((NAV_RTL, 2, [0.0] * 7))
    elif options.end == "land":
        ground = float(ground_msl_at(xyz[last, 0], xyz[last, 1]))
        items.append((DO_LAND_START, 2, [0.0, 0.0, 0.0, 0.0, float(geo.lat_deg[last]), float(geo.lon_deg[last]), 0.0]))
        items.append((NAV_LAND, options.altitude_frame, [0.0, 0.0, 0.0, None, float(geo.lat_deg[last]),
                                                         float(geo.lon_deg[last]), alt(ground)]))
    return items


def speed_report(trajectory: pd.DataFrame, dt_s: float, v_max_mps: float) -> dict:
    """How the commanded airspeeds reproduce the plan's timing (still air)."""
    xyz = flown_rows(trajectory)[["x_m", "y_m", "z_m"]].to_numpy()
    planned, commanded = leg_speeds(xyz, dt_s, v_max_mps)
    capped = planned > v_max_mps + 1e-9
    legs = planned * dt_s
    slower_s = float(np.sum(np.where(capped, legs / np.maximum(commanded, 1e-9) - dt_s, 0.0)))
    return {"speed_type": "airspeed (DO_CHANGE_SPEED param 1 = 0); in still air the plan's 3-D leg speed",
            "v_max_mps": v_max_mps, "legs": int(len(planned)), "legs_capped_at_v_max": int(capped.sum()),
            "max_planned_speed_mps": float(planned.max()) if len(planned) else 0.0,
            "mission_longer_by_s": slower_s}


def qgc_plan(frame, trajectory, dt_s, v_max_mps, home: Home, ground_msl_at, run_id: str, vehicle: str,
             options: MissionOptions = MissionOptions()) -> dict:
    items = mission_items(frame, trajectory, dt_s, v_max_mps, home, ground_msl_at, options)
    speeds = [p[1] for c, _, p in items if c == DO_CHANGE_SPEED]
    out = []
    for n, (command, frm, params) in enumerate(items, start=1):
        item = {"type": "SimpleItem", "doJumpId": n, "autoContinue": True, "command": command, "frame": frm,
                "params": params}
        if frm in (FRAME_MSL, FRAME_RELATIVE):
            item.update({"Altitude": params[6], "AltitudeMode": 2 if frm == FRAME_MSL else 1, "AMSLAltAboveTerrain": None})
        out.append(item)
    return {
        "fileType": "Plan", "version": 1, "groundStation": f"dtnplan run {run_id} ({vehicle})",
        "mission": {"version": 2, "firmwareType": FIRMWARE_TYPES[options.firmware], "vehicleType": 1,
                    "cruiseSpeed": float(np.median(speeds)) if speeds else 0.0,
                    "hoverSpeed": float(np.median(speeds)) if speeds else 0.0,
                    "globalPlanAltitudeMode": 2 if options.altitude_frame == FRAME_MSL else 1,
                    "plannedHomePosition": [home.lat_deg, home.lon_deg, home.msl_m], "items": out},
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
    }


def qgc_sidecar(run_id, vehicle, options: MissionOptions, dt_s, home: Home, speeds: dict, frame) -> dict:
    return {"run_id": run_id, "vehicle": vehicle, "dt_s": dt_s, "firmware": options.firmware,
            "altitude_reference": MSL if options.altitude_frame == FRAME_MSL else RELATIVE,
            "home": {"lat_deg": home.lat_deg, "lon_deg": home.lon_deg, "ground_msl_m": home.msl_m,
                     "what": "the ground point under the start (or the declared take-off site), DEM ground height"},
            "geoid": {"undulation_m": frame.geoid_undulation_m, "model": frame.geoid_model},
            "takeoff": options.takeoff, "end": options.end, "speeds": speeds,
            "items": "[TAKEOFF + start waypoint] + per plan step DO_CHANGE_SPEED (airspeed) + NAV_WAYPOINT + [end]"}


def wpl_text(frame, trajectory, dt_s, v_max_mps, home: Home, ground_msl_at,
             options: MissionOptions = MissionOptions()) -> str:
    items = mission_items(frame, trajectory, dt_s, v_max_mps, home, ground_msl_at, options)
    lines = ["QGC WPL 110", "\t".join(map(str, [0, 1, FRAME_MSL, NAV_WAYPOINT, 0, 0, 0, 0,
                                                 f"{home.lat_deg:.10f}", f"{home.lon_deg:.10f}", f"{home.msl_m:.4f}", 1]))]
    for n, (command, frm, params) in enumerate(items, start=1):
        p = [0.0 if v is None else v for v in params]
        lines.append("\t".join(map(str, [n, 0, frm, command, p[0], f"{p[1]:.6f}", p[2], p[3],
                                          f"{p[4]:.10f}", f"{p[5]:.10f}", f"{p[6]:.4f}", 1])))
    return "\n".join(lines) + "\n"


def parse_mission_waypoints(items):
    """(lat, lon, alt, speed, frame) of each NAV_WAYPOINT with the speed set before it."""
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
        raise ExportError("not a QGroundControl plan (fileType is not 'Plan')")
    m = plan["mission"]
    items = [(i["command"], i["frame"], i["params"]) for i in m["items"]]
    return tuple(m["plannedHomePosition"]), parse_mission_waypoints(items)


def read_wpl(text: str):
    lines = text.strip().splitlines()
    if not lines or lines[0].strip() != "QGC WPL 110":
        raise ExportError("not a QGC WPL 110 file")
    rows = [ln.split("\t") for ln in lines[1:]]
    home = (float(rows[0][8]), float(rows[0][9]), float(rows[0][10]))
    items = [(int(r[3]), int(r[2]), [float(v) for v in r[4:11]]) for r in rows[1:]]
    return home, parse_mission_waypoints(items)
