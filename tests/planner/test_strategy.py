"""The solve strategy and the formulation options, on tiny scenarios and on the paper's Scenario 0."""

import numpy as np
import pytest

from planner import FormulationOptions, PlannerData, SolveOptions, StrategyOptions, load_scenario, plan_once
from planner.bounds.mission import mission_lower_bound
from planner.model.directions import unit_directions
from planner.strategy.construct import constructed_plans
from planner.strategy.phases import solve_with_strategy
from terrain import BUILTIN_BOX, BUILTIN_FRAME, build_tin, builtin_dem_path, load_terrain

from .tiny import relay_scenario, scenario

QUIET = SolveOptions(time_limit_s=60.0, mip_gap=0.05, progress=False)


def test_constructed_relay_plan_completes_into_a_checked_plan(grid, tin):
    sc = relay_scenario(0.0).model_copy(update={"horizon_s": 80.0})
    data = PlannerData(sc, tin)
    candidates = constructed_plans(data)
    assert candidates, "a relay plan exists: the second UAV loiters between the task and the base"
    result = solve_with_strategy(data, QUIET)
    assert result.start_s is not None and result.candidates_tried >= 1
    assert result.solve.has_plan and result.solve.first_plan_s <= result.start_s + 1e-9


@pytest.mark.parametrize("strategy", [StrategyOptions(), StrategyOptions.plain(), StrategyOptions(candidates=1),
                                      StrategyOptions(bound_guided_start=False),
                                      StrategyOptions(bound_guided_start=False, compress_constructed=False),
                                      StrategyOptions(assignment_probes=False),
                                      StrategyOptions(fix_proven_eta=True)],
                         ids=["default", "plain", "one-candidate", "constructed", "uncompressed", "no-probes",
                              "fixed-eta"])
def test_every_strategy_gives_a_checked_plan(grid, tin, strategy):
    sc = relay_scenario(0.0).model_copy(update={"horizon_s": 80.0})
    result = plan_once(sc, tin, grid=grid, solve_options=QUIET, strategy=strategy)
    assert result.solve.has_plan and result.checker_ok, result.violations


@pytest.mark.parametrize("formulation", [FormulationOptions(), FormulationOptions(reachable_bounds=False),
                                         FormulationOptions(mission_bound_cut=False),
                                         FormulationOptions(fix_unreachable_visits=False),
                                         FormulationOptions(inscribed_speed=True),
                                         FormulationOptions(travel_time_cuts=True)],
                         ids=["default", "box-bounds", "no-bound-cut", "no-fixing", "inscribed-speed",
                              "travel-time-cuts"])
def test_every_formulation_option_gives_a_checked_plan(grid, tin, formulation):
    result = plan_once(scenario(), tin, grid=grid, solve_options=QUIET, formulation=formulation)
    assert result.solve.has_plan and result.checker_ok, result.violations
    if formulation.inscribed_speed:
        traj = result.plan.trajectory.dropna(subset=["vx_mps"])
        assert traj.speed_mps.max() <= 28.0 + 1e-6  # the true speed, not only the polytope
    else:
        xi = unit_directions(8)
        vel = result.plan.trajectory.dropna(subset=["vx_mps"])[["vx_mps", "vy_mps", "vz_mps"]].to_numpy()
        assert np.max(vel @ xi.T) <= 28.0 + 1e-6


@pytest.mark.e2e
def test_paper_scenario_0_gives_a_checked_plan_within_its_time_limit(tmp_path):
    sc = load_scenario("paper-s0")
    grid = load_terrain(builtin_dem_path(tmp_path), BUILTIN_FRAME, BUILTIN_BOX, sc.tin.cell_m)
    tin = build_tin(grid, sc.tin.max_error_m, sc.tin.max_triangles)
    result = plan_once(sc, tin, grid=grid, solve_options=SolveOptions(time_limit_s=15.0, progress=False))
    assert result.solve.has_plan and result.checker_ok, result.violations
    assert result.solve.first_plan_s < 15.0
    # the bound-guided start reaches the mission bound: eta is proven optimal (25 steps)
    assert result.plan.mission_steps == mission_lower_bound(PlannerData(sc, tin)).eta_steps


def test_travel_time_cuts_keep_the_hand_computed_optimum(grid, tin):
    # the cuts are valid: the 14-step optimum of the hand-computed case survives them
    result = plan_once(scenario(), tin, grid=grid, solve_options=SolveOptions(time_limit_s=60.0, progress=False),
                       formulation=FormulationOptions(travel_time_cuts=True))
    assert result.checker_ok and result.plan.mission_steps == 14
    assert result.built.model.find_component("cuts__from_start") is not None


def test_mission_probe_proves_the_mission_time(grid, tin):
    # the hand-computed 14-step mission: the probe with a 13-step horizon is infeasible, which proves
    # eta optimal; the rest of the solve then only has the acceleration cost to settle
    data = PlannerData(scenario(), tin)
    result = solve_with_strategy(data, SolveOptions(time_limit_s=60.0, progress=False),
                                 StrategyOptions(mission_probes=True, probe_time_limit_s=20.0))
    assert result.mission_proven
    assert result.probes[-1][:2] == (13, "infeasible")
    assert round(result.built.model.tasks__eta.value) == 14
    assert result.solve.gap is not None and result.solve.gap <= 0.01


def test_delay_tolerance_lets_the_construction_ferry(grid, tin):
    # with t_delay 0 the far task needs the second UAV as a relay; with t_delay 30 s the serving UAV
    # can store the data and carry them into range, which the construction now finds, no slower
    relayed = constructed_plans(PlannerData(relay_scenario(0.0).model_copy(update={"horizon_s": 80.0}), tin))
    ferried = constructed_plans(PlannerData(relay_scenario(30.0).model_copy(update={"horizon_s": 80.0}), tin))
    assert relayed and ferried
    assert ferried[0].mission_steps <= relayed[0].mission_steps
    sc = relay_scenario(30.0, vehicles=1)
    single = constructed_plans(PlannerData(sc, tin))
    assert single, "one UAV alone can serve the far task by ferrying"
    result = plan_once(sc, tin, grid=grid, solve_options=QUIET)
    assert result.checker_ok and result.plan.buffers.stored_mbit.max() > 0


def test_relay_check_rejects_a_plan_whose_relay_is_out_of_place(tin):
    from planner.strategy.relays import relay_deliverable

    data = PlannerData(relay_scenario(0.0).model_copy(update={"horizon_s": 80.0}), tin)
    best = constructed_plans(data)[0]
    windows = [(p, s, s) for p in data.vehicles for s in range(1, data.n + 1)
               if np.min(np.abs(best.positions[p, s, 0] - 1000.0)) < 11.0]  # steps at the far task
    assert windows and relay_deliverable(data, best.positions, windows)
    moved = best.positions.copy()
    relay = 1 - windows[0][0]
    moved[relay, :, 0] = 1900.0  # the relay flown away: the far task has no link home
    assert not relay_deliverable(data, moved, windows)


def test_without_a_plan_the_first_constructed_plan_comes_at_once():
    from planner.strategy.budget import Budget
    from planner.strategy.candidate import Candidate
    from planner.strategy.phases import _constructed, _Goal

    found = []

    def search():  # records how far the search had got when each plan was taken
        for k, steps in enumerate([30, 25, 27, 26]):
            found.append(k)
            yield Candidate(np.zeros((1, 2, 3)), [steps], steps, ((0,),))

    goal = _Goal(Budget(60.0))
    offered = _constructed(search(), 3, goal)
    assert next(offered).mission_steps == 30 and found == [0]  # taken before the search went on
    assert [c.mission_steps for c in offered] == [25, 27]       # then the next two, shortest first
    goal.until_s = 10.0                                          # with a plan: the best of the first three
    assert [c.mission_steps for c in _constructed(search(), 3, goal)] == [25, 27, 30]


def _two_uavs_near_the_base(a_m, b_m):
    """Two UAVs starting and landing beside a base station at (100, 500, 50), tasks A and B of one
    waypoint each, t_delay 0, R_con 750 m."""
    return scenario(landing_m=[150.0, 500.0, 200.0], horizon_s=120.0,
                    vehicles=[dict(name="uav1", initial_position_m=[150.0, 500.0, 150.0]),
                              dict(name="uav2", initial_position_m=[150.0, 500.0, 250.0])],
                    base_stations=[dict(name="base", position_m=[100.0, 500.0, 50.0])],
                    tasks=[dict(name="A", waypoints_m=[a_m]), dict(name="B", waypoints_m=[b_m])],
                    communication=dict(t_delay_s=0.0, r_con_initial_m=750.0, paper_polytope=True))


def test_constructed_plans_hold_a_tightened_r_con(grid, tin):
    # task A lies 650 m from the base: in direct range under the initial R_con (750 m). With every
    # UAV-base radius tightened to 500 m (as the R_con loop may leave it), the step simulation must
    # relay it; it used to plan the direct link with the initial radius, and every plan was rejected
    # (task B, 450 m from the base the other way, keeps the other UAV out of a chance relay)
    from planner import verify_plan

    from .tiny import completed

    sc = _two_uavs_near_the_base([750.0, 500.0, 200.0], [100.0, 950.0, 200.0])
    assert constructed_plans(PlannerData(sc, tin)), "direct links under the initial R_con"
    r_con = np.full((3, 3, sc.n_steps + 1), 750.0)
    r_con[:2, 2] = r_con[2, :2] = 500.0
    data = PlannerData(sc, tin, r_con_m=r_con)
    candidates = constructed_plans(data)
    assert candidates, "a relay within 500 m of the base serves the task"
    done, plan = completed(data, candidates[0], grid)  # HiGHS completes it, the checker holds R_con = 500 m
    assert verify_plan(sc, plan, tin=tin, grid=grid, r_con_m=r_con).empty


def test_the_step_simulation_holds_the_least_r_con_of_each_pair(tin):
    # the simulation's relay decisions use each pair's least radius over the horizon: a task 650 m
    # from the base needs no relay under 750 m, one under 500 m, and the relay point it then picks
    # lies within 500 m less the simulation's margin of the base
    from planner.strategy.construct import _Mover, needs_relay, relay_point, simulation_range_m
    from planner.strategy.geometry import polytope_range
    from planner.strategy.margins import SIMULATION_RANGE_MARGIN_M

    sc = _two_uavs_near_the_base([1000.0, 500.0, 200.0], [750.0, 500.0, 200.0])
    initial = PlannerData(sc, tin)
    assert not needs_relay(initial, 1, 0) and needs_relay(initial, 0, 0)
    r_con = np.full((3, 3, sc.n_steps + 1), 750.0)
    r_con[:2, 2, 7] = r_con[2, :2, 7] = 500.0  # tightened at one step: the simulation holds it at all
    data = PlannerData(sc, tin, r_con_m=r_con)
    assert simulation_range_m(data, 1, 2) == 500.0 - SIMULATION_RANGE_MARGIN_M
    assert simulation_range_m(data, 0, 1) == 750.0 - SIMULATION_RANGE_MARGIN_M
    assert needs_relay(data, 1, 0)
    for task in (0, 1):
        point = relay_point(data, task, _Mover(data, 1), server=0)
        assert point is not None
        base = np.array(sc.base_stations[0].position_m)
        assert polytope_range((point - base)[None], data.con_directions)[0] <= 500.0 - SIMULATION_RANGE_MARGIN_M + 1e-9
        for w in sc.tasks[task].waypoints_m:
            # within the server's range of the relay: the pair's 750 m less the margin, as asserted above
            reach_m = simulation_range_m(data, 0, 1)
            assert polytope_range((point - np.array(w))[None], data.con_directions)[0] <= reach_m + 1e-9
