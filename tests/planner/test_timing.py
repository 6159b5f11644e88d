"""planner.strategy.timing.spread: extra steps go to the legs nearest their speed limit, and a leg of
no steps (adjacent spans' shared tower: two waypoints in one place) is no division by zero."""

from planner.strategy.timing import spread


def test_extra_steps_go_to_the_fullest_legs():
    # needs 3 of 4 and 1 of 4 steps: the first leg is fuller, it gets the first extra step
    assert spread([4, 4], [3.0, 1.0], 1, [True, True]) == [5, 4]
    assert spread([4, 4], [3.0, 1.0], 2, [False, True]) == [4, 6]
    assert spread([4], [1.0], 1, [False]) is None


def test_a_leg_of_no_steps_between_two_waypoints_in_one_place():
    # a shared tower: the leg between the two spans' waypoints needs no step and has none
    out = spread([3, 0, 5], [2.0, 0.0, 4.9], 2, [True, True, True])
    assert out is not None and sum(out) == 10 and out[1] == 0  # the extra steps go to the legs that need them
    # a leg of no steps that needs some (a jump the timing has not yet spread) is the fullest
    assert spread([3, 0], [2.0, 0.5], 1, [True, True]) == [3, 1]


def test_legs_that_cannot_all_be_flown_at_once_are_raised(tin):
    # Each leg's least steps are between whole waypoint cubes (+-9.5 m inside the LP's margin), each
    # at its own best corner. At 139.86 m a step (28 m/s x 5 s, the LP's speed margin off), A's near
    # face (x = 379.5) is 2 steps from the start at x = 100 and B's near face (x = 670.5) 2 steps
    # from A's far face (x = 398.5): 2 + 2 steps between the boxes, but a vehicle at A after 2 steps
    # is at x <= 379.72 and 4 steps in at x <= 659.4, short of B. The chain needs 2 + 3.
    import numpy as np

    from planner import PlannerData
    from planner.strategy.timing import _chain_feasible, safe_legs, timed_reference, timed_route, timed_visits, vehicle_route
    from planner.strategy.trajectory import plan_trajectories

    from .tiny import scenario

    sc = scenario(tasks=[dict(name="AB", waypoints_m=[[389.0, 100.0, 150.0], [680.0, 100.0, 150.0]])],
                  landing_m=[1100.0, 100.0, 150.0])
    data = PlannerData(sc, tin)
    legs = safe_legs(data, 0)
    a, b = data.task_waypoints(0)[0].index, data.task_waypoints(0)[1].index
    assert (legs.steps("start", a), legs.steps(a, b)) == (2, 2)
    assert not _chain_feasible(legs, [a, b], [2, 2]) and _chain_feasible(legs, [a, b], [2, 3])
    total, route = vehicle_route(data, 0, (0,))
    assert [k for _, k in route][:2] == [2, 3]
    assert total == sum(k for _, k in route) == 2 + 3 + legs.steps(b, "land")
    # the trajectory LP flies the raised timing (and would not fly the boxes' least one)
    timed = timed_route(data, 0, (0,), total)
    plan = plan_trajectories(data, [timed_visits(data, timed)], np.stack([timed_reference(data, 0, timed)]))
    assert plan is not None
    early = timed_route(data, 0, (0,), total - 1, route=[(a, 2), (b, 2), route[2]])
    assert plan_trajectories(data, [timed_visits(data, early)], np.stack([timed_reference(data, 0, early)])) is None
