"""A landing site with barely any room above the terrain: the strategy still builds a start.

The landing cube (+-10 m) sits on a ridge's flank. At its centre the TIN + d_TIN lies 13 m above the
cube's top; at its lowest corner 1.2 m below it, so the MILP has plans, but the trajectory LP's own
margins (0.5 m inside the cube, 1 m above the terrain) leave no room there, and a reference track
through the cube's centre asks for the centre's climb. Generated small-018 failed so at every timing.
"""

import numpy as np
import pytest

from planner import PlannerData, SolveOptions, plan_once
from planner.strategy.timing import centre_m, reference_m, timed_reference, timed_route, timed_visits
from planner.strategy.trajectory import plan_trajectories
from terrain import build_tin

from .tiny import ridge_grid, ridge_height_m, scenario

LANDING_M = [420.0, 500.0, 124.5]  # TIN 46.7 m at the centre, 33.3 m at x = 410


@pytest.fixture(scope="module")
def ridge():
    grid = ridge_grid()
    return grid, build_tin(grid, max_error_m=1.0, max_triangles=16)


def flank_scenario():
    return scenario(landing_m=LANDING_M, vehicles=[dict(name="uav1", initial_position_m=[150.0, 500.0, 150.0])],
                    tasks=[dict(name="A", waypoints_m=[[150.0, 200.0, 150.0]])], horizon_s=60.0)


def test_the_reference_passes_where_the_cube_clears_the_terrain_best(ridge):
    _, tin = ridge
    data = PlannerData(flank_scenario(), tin)
    ref = reference_m(data, "land")
    assert ref[0] == pytest.approx(410.5) and ref[2] == LANDING_M[2]  # the cube's low side, within the LP's margin
    assert float(ridge_height_m(ref[0])) + 100.0 < LANDING_M[2] + 10.0 < float(ridge_height_m(LANDING_M[0])) + 100.0
    w = data.waypoints[0].index  # a waypoint with room keeps its centre
    assert np.array_equal(reference_m(data, w), centre_m(data, w))


def test_the_trajectory_lp_finds_the_sliver_and_the_plan_is_checked(ridge):
    grid, tin = ridge
    data = PlannerData(flank_scenario(), tin)
    timed = timed_route(data, 0, (0,), 10)
    plan = plan_trajectories(data, [timed_visits(data, timed)], np.stack([timed_reference(data, 0, timed)]))
    assert plan is not None
    land = plan.positions_m[0, -1]
    assert land[2] >= float(tin.height_at(np.array([land[0]]), np.array([land[1]]))[0]) + 100.0
    result = plan_once(flank_scenario(), tin, grid=grid, solve_options=SolveOptions(time_limit_s=30.0, progress=False))
    assert result.solve.has_plan and result.checker_ok
