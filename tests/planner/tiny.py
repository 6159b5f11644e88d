"""Tiny planning problems on flat terrain that solve in seconds."""

from __future__ import annotations

import numpy as np

from planner import build_model, extract_plan, parse_scenario, verify_plan
from planner.strategy.completion import complete_candidate
from terrain import EnuFrame, TerrainGrid, build_tin

GROUND_M = 20.0


def flat_grid(width_m=2000.0, height_m=1000.0, cell_m=50.0):
    xs = np.arange(0.0, width_m + cell_m / 2, cell_m)
    ys = np.arange(0.0, height_m + cell_m / 2, cell_m)
    z = np.full((len(ys), len(xs)), GROUND_M)
    return TerrainGrid(x_m=xs, y_m=ys, z_m=z, elevation_m=z, frame=EnuFrame(60.0, 10.0))


def flat_tin(grid):
    return build_tin(grid, max_error_m=1.0, max_triangles=8)


RIDGE_X_M, RIDGE_HALF_M, RIDGE_RISE_M = 550.0, 150.0, 200.0


def ridge_grid(width_m=2000.0, height_m=1000.0, cell_m=25.0):
    """A tent-shaped ridge along y: GROUND_M, rising by RIDGE_RISE_M to x = RIDGE_X_M over
    RIDGE_HALF_M either side (a TIN of 16 triangles holds it exactly)."""
    xs = np.arange(0.0, width_m + cell_m / 2, cell_m)
    ys = np.arange(0.0, height_m + cell_m / 2, cell_m)
    x = np.broadcast_to(xs, (len(ys), len(xs)))
    z = GROUND_M + RIDGE_RISE_M * np.maximum(0.0, 1.0 - np.abs(x - RIDGE_X_M) / RIDGE_HALF_M)
    return TerrainGrid(x_m=xs, y_m=ys, z_m=z, elevation_m=z, frame=EnuFrame(60.0, 10.0))


def ridge_height_m(x_m):
    return GROUND_M + RIDGE_RISE_M * np.maximum(0.0, 1.0 - np.abs(np.asarray(x_m) - RIDGE_X_M) / RIDGE_HALF_M)


def scenario(**overrides):
    base = dict(
        name="tiny", landing_m=[100.0, 100.0, 150.0],
        limits=dict(x_min_m=0, x_max_m=2000, y_min_m=0, y_max_m=1000, z_min_m=0, z_max_m=500),
        horizon_s=100.0, dt_s=5.0, terrain_clearance_m=100.0,
        vehicles=[dict(name="uav1", initial_position_m=[100.0, 100.0, 150.0])],
        tasks=[dict(name="A", waypoints_m=[[1000.0, 100.0, 150.0]])],
        solver=dict(time_limit_s=60.0),
    )
    base.update(overrides)
    return parse_scenario(base)


def relay_scenario(t_delay_s=0.0, vehicles=2):
    """A task 900 m from the base (beyond R_con = 750 m): served with a relay (t_delay 0) or ferried."""
    uavs = [dict(name="uav1", initial_position_m=[150.0, 500.0, 150.0]),
            dict(name="uav2", initial_position_m=[150.0, 500.0, 250.0])][:vehicles]
    return scenario(
        landing_m=[150.0, 500.0, 200.0], horizon_s=120.0, vehicles=uavs,
        base_stations=[dict(name="base", position_m=[100.0, 500.0, 50.0])],
        tasks=[dict(name="A", waypoints_m=[[1000.0, 500.0, 200.0]])],
        # the paper's polytope: the geometry of these cases is R_con = 750 m exactly
        communication=dict(t_delay_s=t_delay_s, r_con_initial_m=750.0, paper_polytope=True),
    )


def completed(data, candidate, grid):
    """HiGHS completes the candidate with its positions fixed; the independent checker judges it."""
    built = build_model(data)
    done = complete_candidate(built, candidate, 30.0)
    assert done.has_plan, done.message
    plan = extract_plan(built)
    violations = verify_plan(data.scenario, plan, tin=data.tin, grid=grid, r_con_m=data.r_con_m)
    assert violations.empty, violations
    return done, plan
