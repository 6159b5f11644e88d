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
