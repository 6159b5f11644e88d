"""Bad input caught before a solve: starts, waypoints and the landing site that no plan can clear the
terrain at (24). Each error names the field, the position, the TIN's height there and the clearance.
"""

from __future__ import annotations

import numpy as np

from planner.model.data import PlannerData
from planner.scenario.schema import ScenarioError

_SAMPLES = 41  # points along each side of a square, besides the TIN vertices inside it


def lowest_tin_m(tin, x_m: float, y_m: float, half_m: float) -> float:
    """The lowest height of the TIN over the square of half-side ``half_m`` around (x, y) [m]: the
    TIN is piecewise linear, so its minimum lies on a vertex inside the square or on its boundary
    (sampled densely)."""
    side = np.linspace(-half_m, half_m, _SAMPLES)
    ring_x = np.concatenate([side, side, np.full(_SAMPLES, -half_m), np.full(_SAMPLES, half_m)]) + x_m
    ring_y = np.concatenate([np.full(_SAMPLES, -half_m), np.full(_SAMPLES, half_m), side, side]) + y_m
    lo = np.array([tin.vertices_m[:, 0].min(), tin.vertices_m[:, 1].min()])
    hi = np.array([tin.vertices_m[:, 0].max(), tin.vertices_m[:, 1].max()])
    ring_x, ring_y = np.clip(ring_x, lo[0], hi[0]), np.clip(ring_y, lo[1], hi[1])
    heights = [tin.height_at(ring_x, ring_y)]
    v = tin.vertices_m
    inside = (np.abs(v[:, 0] - x_m) <= half_m) & (np.abs(v[:, 1] - y_m) <= half_m)
    if inside.any():
        heights.append(v[inside, 2])
    return float(np.min(np.concatenate(heights)))


def check_clearance(data: PlannerData, room_m: float = 0.0) -> None:
    """ScenarioError where no plan can keep d_TIN above the TIN (24): a waypoint or landing cube whose
    top lies below the lowest TIN point under it plus the clearance, or a start from which one step at
    V_max cannot climb to it (the terrain rows hold from step 1). With ``room_m``: each must clear it
    by that much more (planner.scenario.tin_budget's AUTO_ROOM_M)."""
    s = data.scenario
    tin = data.tin
    clearance = s.terrain_clearance_m
    tol = s.waypoint_tolerance_m
    lift = f"; the conservative TIN lies up to {tin.max_lift_m:.0f} m above the DEM's ground" if tin.max_lift_m > 1 else ""
    if tin.max_lift_m <= 1:
        hint = "raise it"
    elif s.tin.max_triangles == "auto":  # never advise what the file already has
        hint = (f"raise it (tin.max_triangles \"auto\" went to {tin.n_triangles} triangles, error "
                f"{tin.max_error_m:.1f} m; a smaller tin.max_error_m or cell_m lets it go further)")
    else:
        hint = ("raise it, or build the TIN with more triangles (tin.max_triangles, or \"auto\") so that it lies "
                "closer to the ground")

    def fail(field, position, need_m, what):
        raise ScenarioError(f"{what} {tuple(position)} is below the {need_m:.1f} m that clearing the terrain needs "
                            f"(TIN height {need_m - clearance - room_m:.1f} m + terrain_clearance_m {clearance:g} m"
                            f"{f' + room {room_m:g} m' if room_m else ''}){lift}: "
                            f"{hint}", field=field, value=tuple(position))

    for t, task in enumerate(s.tasks):
        for j, w in enumerate(task.waypoints_m):
            need = lowest_tin_m(tin, w[0], w[1], tol) + clearance + room_m
            if w[2] + tol < need:
                fail(f"tasks[{t}].waypoints_m[{j}]", w, need, f"waypoint {j} of task {task.name!r}")
    land = s.landing_m
    need = lowest_tin_m(tin, land[0], land[1], tol) + clearance + room_m
    if land[2] + tol < need:
        fail("landing_m", land, need, "the landing waypoint")
    for p, vehicle in enumerate(s.vehicles):
        start = vehicle.initial_position_m
        climb = data.v_max(p) * s.dt_s  # the speed polytope (2) has the vertical direction: v_z <= V_max
        reach = climb * data.speed_factor
        need = lowest_tin_m(tin, start[0], start[1], reach) + clearance + room_m
        if start[2] + climb < need:
            fail(f"vehicles[{p}].initial_position_m", start, need,
                 f"the start of {vehicle.name!r}, even after one step's climb of {climb:.0f} m,")


#: how far below the ingested grid's ground a point may lie before it counts as below the ground [m]: the
#: grid interpolates between its nodes, a point placed on the DEM's own surface may differ by this much
GROUND_TOLERANCE_M = 1.0


def check_ground(scenario, grid) -> None:
    """ScenarioError where a start, a base station or the landing waypoint lies below the DEM's ground
    under it (the terrain grid: the TIN lies above the ground, so the TIN checks cannot see this)."""
    points = [(f"vehicles[{p}].initial_position_m", f"the start of {v.name!r}", v.initial_position_m)
              for p, v in enumerate(scenario.vehicles)]
    points += [(f"base_stations[{b}].position_m", f"base station {base.name!r}", base.position_m)
               for b, base in enumerate(scenario.base_stations)]
    points.append(("landing_m", "the landing waypoint", scenario.landing_m))
    xy = np.array([[p[0], p[1]] for _, _, p in points])
    inside = ((xy[:, 0] >= grid.x_m[0]) & (xy[:, 0] <= grid.x_m[-1]) & (xy[:, 1] >= grid.y_m[0]) & (xy[:, 1] <= grid.y_m[-1]))
    ground = np.full(len(points), -np.inf)
    ground[inside] = grid.height_at(xy[inside, 0], xy[inside, 1])
    for (field, what, position), g in zip(points, ground):
        if position[2] < g - GROUND_TOLERANCE_M:
            raise ScenarioError(f"{what} {tuple(position)} lies below the ground: the DEM is {g:.1f} m high there "
                                f"(ENU z), and a vehicle must also clear it by terrain_clearance_m "
                                f"{scenario.terrain_clearance_m:g} m from step 1", field=field, value=tuple(position))
