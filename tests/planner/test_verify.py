"""The checker catches a plan perturbed to break each constraint group (one test per group)."""

import copy

import numpy as np
import pytest

from planner import SolveOptions, plan_once, verify_plan
from planner.scenario.schema import NoFlyZone

from .tiny import flat_grid, flat_tin, relay_scenario


@pytest.fixture(scope="module")
def solved():
    grid = flat_grid()
    tin = flat_tin(grid)
    sc = relay_scenario(t_delay_s=30.0, vehicles=1).model_copy(update={"horizon_s": 100.0})
    result = plan_once(sc, tin, grid=grid, solve_options=SolveOptions(time_limit_s=60.0, progress=False))
    assert result.checker_ok
    return sc, result, tin, grid


@pytest.fixture(scope="module")
def pair():
    from .tiny import scenario

    grid = flat_grid()
    tin = flat_tin(grid)
    sc = scenario(vehicles=[dict(name="uav1", initial_position_m=[100.0, 100.0, 150.0]),
                            dict(name="uav2", initial_position_m=[100.0, 300.0, 250.0])],
                  tasks=[dict(name="A", waypoints_m=[[700.0, 100.0, 150.0]])])
    result = plan_once(sc, tin, grid=grid, solve_options=SolveOptions(time_limit_s=60.0, progress=False))
    assert result.checker_ok
    return sc, result, tin, grid


def groups(sc, plan, tin, grid, r_con):
    return set(verify_plan(sc, plan, tin=tin, grid=grid, r_con_m=r_con).group)


def perturbed(result):
    return copy.deepcopy(result.plan)


def at(plan, vehicle, step):
    t = plan.trajectory
    return t.index[(t.vehicle == vehicle) & (t.step == step)][0]


def r_con(result):
    return result.built.data.r_con_m


def test_unperturbed_plans_pass(solved, pair):
    for sc, result, tin, grid in (solved, pair):
        assert groups(sc, result.plan, tin, grid, r_con(result) if sc.communication else None) == set()


def test_vehicle_speed(solved):
    sc, result, tin, grid = solved
    plan = perturbed(result)
    plan.trajectory.loc[at(plan, "uav1", 3), "x_m"] += 300.0
    assert "vehicle" in groups(sc, plan, tin, grid, r_con(result))


def test_box(solved):
    sc, result, tin, grid = solved
    plan = perturbed(result)
    plan.trajectory.loc[at(plan, "uav1", 4), "z_m"] = 600.0
    assert "box" in groups(sc, plan, tin, grid, r_con(result))


def test_collision(pair):
    sc, result, tin, grid = pair
    plan = perturbed(result)
    t = plan.trajectory
    airborne = sorted(set(t[(t.vehicle == "uav1") & ~t.landed].step) & set(t[(t.vehicle == "uav2") & ~t.landed].step) - {0})
    step = airborne[len(airborne) // 2]
    a, b = at(plan, "uav1", step), at(plan, "uav2", step)
    for col in ("x_m", "y_m", "z_m"):
        plan.trajectory.loc[b, col] = plan.trajectory.loc[a, col] + 1.0
    assert "collision" in groups(sc, plan, tin, grid, None)


def test_terrain_over_tin_and_dem(solved):
    sc, result, tin, grid = solved
    plan = perturbed(result)
    plan.trajectory.loc[at(plan, "uav1", 5), "z_m"] = 100.0  # ground 20 m + d_TIN 100 m = 120 m
    report = verify_plan(sc, plan, tin=tin, grid=grid, r_con_m=r_con(result))
    assert {"clearance_tin", "clearance_dem"} <= set(report[report.group == "terrain"].check)


def test_tasks_visit_and_landing(pair):
    sc, result, tin, grid = pair
    plan = perturbed(result)
    plan.visits = plan.visits.iloc[0:0]
    assert "tasks" in groups(sc, plan, tin, grid, None)
    plan = perturbed(result)
    t = plan.trajectory
    first = t[t.landed].step.min()
    t.loc[t.step >= first, "landed"] = True  # both "land" at once: separation (40) and cube (25)
    assert "tasks" in groups(sc, plan, tin, grid, None)


def test_sensing(solved):
    sc, result, tin, grid = solved
    plan = perturbed(result)
    idx = at(plan, "uav1", 2)
    plan.trajectory.loc[idx, "sensing"] = not plan.trajectory.loc[idx, "sensing"]
    assert "sensing" in groups(sc, plan, tin, grid, r_con(result))


def test_dataflow_conservation_and_buffer(solved):
    sc, result, tin, grid = solved
    plan = perturbed(result)
    plan.flows.loc[plan.flows.index[0], "rate_mbps"] *= 0.5  # half the message never arrives
    assert "dataflow" in groups(sc, plan, tin, grid, r_con(result))
    small = sc.model_copy(update={"vehicles": [sc.vehicles[0].model_copy(update={"buffer_mbit": 1.0})]})
    report = verify_plan(small, result.plan, tin=tin, grid=grid, r_con_m=r_con(result))
    assert "buffer" in set(report.check)


def test_connectivity(solved):
    sc, result, tin, grid = solved
    tiny_range = np.full_like(r_con(result), 10.0)
    assert "connectivity" in groups(sc, result.plan, tin, grid, tiny_range)


def test_nofly(solved):
    sc, result, tin, grid = solved
    row = result.plan.trajectory.iloc[6]
    x, y = row.x_m, row.y_m
    zone = NoFlyZone(name="z", polygon_m=[(x - 30, y - 30), (x + 30, y - 30), (x + 30, y + 30), (x - 30, y + 30)])
    with_zone = sc.model_copy(update={"no_fly_zones": [zone]})
    assert "nofly" in groups(with_zone, result.plan, tin, grid, r_con(result))
