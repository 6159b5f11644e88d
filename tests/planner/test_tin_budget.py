"""The TIN budget a scenario needs (planner.scenario.tin_budget): "auto" picks the smallest budget every start,
waypoint and landing clears; a budget too small is refused naming one that would do."""

import pytest

from planner import ScenarioError, load_scenario
from planner.model.data import PlannerData
from planner.scenario.clearance import check_clearance
from planner.scenario.terrain_setup import scenario_dem, scenario_terrain
from planner.scenario.tin_budget import TIN_BUDGETS

from .tiny import scenario


def with_budget(sc, budget):
    return sc.model_copy(update={"tin": sc.tin.model_copy(update={"max_triangles": budget})})


@pytest.fixture(scope="module")
def four_uav(tmp_path_factory):
    """four-uav over version 2 of the built-in terrain: its starts and waypoints do not clear the
    32-triangle TIN there."""
    sc = load_scenario("four-uav")
    return sc, scenario_dem(sc, tmp_path_factory.mktemp("builtin"), dem="builtin:v2")


def test_a_budget_too_small_is_refused_naming_one_that_clears(four_uav):
    sc, dem = four_uav
    with pytest.raises(ScenarioError, match=r"set tin\.max_triangles = (\d+), or \"auto\"") as err:
        scenario_terrain(with_budget(sc, 32), *dem)
    assert err.value.field and "TIN height" in str(err.value)
    budget = int(err.value.message.split("set tin.max_triangles = ")[1].split(",")[0])
    assert budget in TIN_BUDGETS and budget > 32
    _, tin = scenario_terrain(with_budget(sc, budget), *dem)  # the budget named does clear
    check_clearance(PlannerData(sc, tin))


def test_auto_takes_the_smallest_budget_that_clears(four_uav):
    sc, dem = four_uav
    _, tin = scenario_terrain(with_budget(sc, "auto"), *dem)
    check_clearance(PlannerData(sc, tin))
    smaller = [b for b in TIN_BUDGETS if b < tin.n_triangles]
    for b in smaller:  # every smaller budget of the ladder fails (refused, naming a budget)
        with pytest.raises(ScenarioError):
            scenario_terrain(with_budget(sc, b), *dem)
    paper_s1 = load_scenario("paper-s1")
    _, paper = scenario_terrain(with_budget(paper_s1, "auto"), *scenario_dem(paper_s1, dem[0].parent))
    assert paper.n_triangles <= TIN_BUDGETS[0]  # the paper's tables clear the built-in terrain's 32-triangle TIN


@pytest.mark.parametrize("value", [1, "many"])
def test_the_budget_is_at_least_two_or_auto(value):
    with pytest.raises(ScenarioError, match=r"tin\.max_triangles"):
        scenario(tin={"max_triangles": value})


def test_auto_leaves_room_for_the_constructed_plans_margins(four_uav):
    # a waypoint lowered until it clears auto's TIN by less than AUTO_ROOM_M (the trajectory LP's cube
    # and terrain margins: no constructed plan could visit it) makes auto take a larger budget of the
    # ladder, one it clears with that room; the 0-room TIN is kept only where no budget gives room
    from planner.scenario.clearance import lowest_tin_m
    from planner.scenario.tin_budget import AUTO_ROOM_M

    sc, dem = four_uav
    sc = with_budget(sc, "auto")
    _, tin = scenario_terrain(sc, *dem)
    tol, clearance = sc.waypoint_tolerance_m, sc.terrain_clearance_m

    def room_m(scenario, tin, t, j):
        w = scenario.tasks[t].waypoints_m[j]
        return w[2] + tol - lowest_tin_m(tin, w[0], w[1], tol) - clearance

    t, j = min(((t, j) for t, task in enumerate(sc.tasks) for j in range(len(task.waypoints_m))),
               key=lambda tj: room_m(sc, tin, *tj))
    tasks = [task.model_copy(deep=True) for task in sc.tasks]
    w = list(tasks[t].waypoints_m[j])
    w[2] -= room_m(sc, tin, t, j) - 0.25 * AUTO_ROOM_M  # 0.25 AUTO_ROOM_M above what clearing needs
    tasks[t].waypoints_m[j] = tuple(w) if isinstance(tasks[t].waypoints_m[j], tuple) else w
    low = sc.model_copy(update={"tasks": tasks})
    check_clearance(PlannerData(low, tin))  # it still clears the old TIN
    assert room_m(low, tin, t, j) == pytest.approx(0.25 * AUTO_ROOM_M)
    _, roomy = scenario_terrain(low, *dem)
    assert roomy.n_triangles > tin.n_triangles
    assert room_m(low, roomy, t, j) >= AUTO_ROOM_M
    check_clearance(PlannerData(low, roomy), AUTO_ROOM_M)
