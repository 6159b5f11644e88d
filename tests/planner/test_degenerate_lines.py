"""Degenerate lines (issue 30): the shapes a line comes in from a KML file or a hand-written scenario
that are not a clean polyline. Each is planned by the default strategy, counting work, and the plan
must pass the independent checker and visit every waypoint of every task in its order.

- adjacent spans sharing their end tower (span 1 ends where span 2 starts);
- waypoints closer together than one step's flight;
- a point repeated in one task;
- collinear points;
- a task whose only waypoint is a waypoint of another task;
- the same span twice, and a span and its reverse;
- a task starting at a vehicle's start, and a task whose only waypoint is the landing.
"""

from __future__ import annotations

import pytest

from planner import PlannerData, SolveOptions, build_model, plan_once
from planner.strategy.bound_guided import bound_guided_plans
from planner.strategy.budget import Budget
from planner.strategy.completion import complete_candidate

from .tiny import flat_grid, flat_tin, scenario

TWO = [dict(name="uav1", initial_position_m=[100.0, 100.0, 150.0]),
       dict(name="uav2", initial_position_m=[100.0, 200.0, 150.0])]

CASES = {
    "shared tower": dict(vehicles=TWO, tasks=[dict(name="A", waypoints_m=[[600, 100, 150], [1000, 100, 150]]),
                                              dict(name="B", waypoints_m=[[1000, 100, 150], [1400, 300, 150]])]),
    "closer than one step": dict(tasks=[dict(name="A", waypoints_m=[[1000, 100, 150], [1003, 101, 150],
                                                                    [1005, 100, 151]])]),
    "repeated point": dict(tasks=[dict(name="A", waypoints_m=[[1000, 100, 150], [1000, 100, 150],
                                                              [1200, 100, 150]])]),
    "collinear": dict(tasks=[dict(name="A", waypoints_m=[[800, 100, 150], [1000, 100, 150], [1200, 100, 150],
                                                         [1400, 100, 150]])]),
    "only waypoint is another's": dict(vehicles=TWO, tasks=[dict(name="A", waypoints_m=[[800, 100, 150],
                                                                                         [1000, 300, 150]]),
                                                            dict(name="B", waypoints_m=[[1000, 300, 150]])]),
    "the same span twice": dict(vehicles=TWO, tasks=[dict(name="A", waypoints_m=[[800, 100, 150], [1000, 300, 150]]),
                                                     dict(name="B", waypoints_m=[[800, 100, 150], [1000, 300, 150]])]),
    "a span and its reverse": dict(vehicles=TWO, tasks=[dict(name="A", waypoints_m=[[800, 100, 150],
                                                                                     [1000, 300, 150]]),
                                                        dict(name="B", waypoints_m=[[1000, 300, 150],
                                                                                    [800, 100, 150]])]),
    "starts at the vehicle's start": dict(tasks=[dict(name="A", waypoints_m=[[100, 100, 150], [600, 100, 150]])]),
    "only the landing": dict(tasks=[dict(name="A", waypoints_m=[[100, 100, 150]])]),
}


@pytest.fixture(scope="module")
def terrain():
    grid = flat_grid()
    return grid, flat_tin(grid)


@pytest.mark.parametrize("case", list(CASES))
def test_a_degenerate_line_gets_a_checked_plan_that_visits_every_waypoint_in_order(case, terrain):
    grid, tin = terrain
    sc = scenario(horizon_s=150.0, **CASES[case])
    result = plan_once(sc, tin, grid=grid, solve_options=SolveOptions(time_limit_s=10.0, mip_gap=0.05, progress=False,
                                                                      deterministic=True))
    assert result.plan is not None, result.solve.message
    assert result.checker_ok, result.violations
    visits = result.plan.visits
    for task in sc.tasks:
        mine = visits[visits.task == task.name].sort_values("waypoint")
        assert mine.waypoint.tolist() == list(range(len(task.waypoints_m))), (task.name, mine)
        assert mine.vehicle.nunique() == 1  # one vehicle serves a task (the paper's assignment)
        assert mine.step.is_monotonic_increasing, mine  # in the task's order


BASE = [dict(name="base", position_m=[100.0, 150.0, 50.0])]
#: the data sensed must reach the base: one vehicle serves both spans, so its sensing windows (44)-(45)
#: of the two tasks may not share a step at the tower they share
SENSED = dict(base_stations=BASE, communication=dict(t_delay_s=150.0, r_con_initial_m=3000.0))
COMMUNICATING = {
    "shared tower, one vehicle": dict(tasks=[dict(name="A", waypoints_m=[[600, 100, 150], [1000, 100, 150]]),
                                             dict(name="B", waypoints_m=[[1000, 100, 150], [1400, 300, 150]])]),
    "only waypoint is another's, one vehicle": dict(tasks=[dict(name="A", waypoints_m=[[800, 100, 150],
                                                                                        [1000, 300, 150]]),
                                                           dict(name="B", waypoints_m=[[1000, 300, 150]])]),
}


@pytest.mark.parametrize("case", list(COMMUNICATING))
def test_one_vehicle_senses_adjacent_spans_at_different_steps(case, terrain):
    grid, tin = terrain
    sc = scenario(horizon_s=150.0, **SENSED, **COMMUNICATING[case])
    result = plan_once(sc, tin, grid=grid, solve_options=SolveOptions(time_limit_s=20.0, mip_gap=0.05, progress=False,
                                                                      deterministic=True))
    assert result.plan is not None, result.solve.message
    assert result.checker_ok, result.violations
    visits = result.plan.visits
    ends = visits.groupby("task").step.agg(["min", "max"])
    assert ends.loc["A", "max"] < ends.loc["B", "min"] or ends.loc["B", "max"] < ends.loc["A", "min"], ends


@pytest.mark.parametrize("case", list(COMMUNICATING))
def test_the_bound_guided_start_of_adjacent_spans_completes(case, terrain):
    """Its route leaves a step between one task's last visit and the next task's first (45); before,
    at the shared tower both visits fell on one step, and HiGHS proved every start infeasible (the
    12 km jacksboro-line example had no plan)."""
    grid, tin = terrain
    data = PlannerData(scenario(horizon_s=150.0, **SENSED, **COMMUNICATING[case]), tin)
    candidate = next(c for c in bound_guided_plans(data, budget=Budget(10.0)) if c is not None)
    done = complete_candidate(build_model(data), candidate, 20.0)
    assert done.has_plan, done.message
