"""The mission-time bound, the trajectory LP and the plans built on them (tiny scenarios)."""

import numpy as np
import pytest

from planner import PlannerData, build_model
from planner.bounds.mission import gauge_distance_m, landing_spread, landing_steps, mission_lower_bound
from planner.model.directions import unit_directions
from planner.strategy.bound_guided import bound_guided_plans
from planner.strategy.candidate import Candidate
from planner.strategy.completion import complete_candidate
from planner.strategy.compress import compress
from planner.strategy.timing import centre_m, reference_track, timed_route, timed_visits
from planner.strategy.trajectory import plan_trajectories

from .tiny import completed, relay_scenario, scenario

XI = unit_directions(8)


def along(data, timed):
    """A reference through the timed route's points (vehicle 0), shaped (1, N + 1, 3)."""
    return reference_track(data, 0, [(step, centre_m(data, point)) for point, step in timed])[None]


@pytest.mark.parametrize("delta, expected", [((700.0, 0.0, 0.0), 700.0), ((300.0, 300.0, 0.0), 300.0 * np.sqrt(2)),
                                             ((0.0, 0.0, -50.0), 50.0)])
def test_gauge_distance_between_points_is_the_polytope_norm(delta, expected):
    d = np.asarray(delta)
    assert gauge_distance_m(XI, d, d) == pytest.approx(expected, rel=1e-9)
    assert gauge_distance_m(XI, d, d) == pytest.approx(np.max(XI @ d), rel=1e-9)


def test_gauge_distance_between_boxes_uses_their_nearest_points():
    # cubes of half-side 10 m 700 m apart on x: the nearest points are 680 m apart; overlapping: 0
    assert gauge_distance_m(XI, np.array([680.0, -20.0, -20.0]), np.array([720.0, 20.0, 20.0])) == pytest.approx(680.0)
    assert gauge_distance_m(XI, np.array([-5.0, -5.0, -5.0]), np.array([5.0, 5.0, 5.0])) == 0.0


def test_landing_spread_and_steps():
    assert landing_spread([10, 10], 1) == 11
    assert landing_spread([10, 3], 2) == 10
    assert sorted(landing_steps([10, 10], 11, 1)) == [10, 11]
    assert landing_steps([10, 10], 10, 1) is None  # one must land a step later
    assert landing_steps([10, 4], 12, 1) == [12, 11]


def test_mission_bound_equals_the_hand_computed_optimum(tin):
    # 900 m out and back, the cubes 10 m: 890 m per leg at 140 m per step = 7 steps each, 14 in all:
    # the MILP's proven optimum of this case (test_plans), so the bound is tight here
    data = PlannerData(scenario(), tin)
    bound = mission_lower_bound(data)
    assert bound.eta_steps == 14 and bound.route_steps == (14,)
    assert build_model(data).model.tasks__eta.lb == 14  # the cut is in the model


def test_mission_bound_is_below_a_checked_relay_plan_within_a_step(grid, tin):
    data = PlannerData(relay_scenario(0.0).model_copy(update={"horizon_s": 80.0}), tin)
    bound = mission_lower_bound(data)
    plans = list(bound_guided_plans(data))
    assert plans, "the second UAV relays while the first serves the far task"
    done, plan = completed(data, plans[0], grid)
    assert plan.mission_steps >= bound.eta_steps
    assert plan.mission_steps <= bound.eta_steps + 1


def test_bound_guided_plan_attains_the_bound_and_its_cost_is_the_lp_cost(grid, tin):
    data = PlannerData(scenario(), tin)
    candidate = next(bound_guided_plans(data))
    assert candidate.mission_steps == 14
    done, plan = completed(data, candidate, grid)
    assert plan.mission_steps == 14
    # J = gamma eta + J_acc: the completion keeps the LP's positions, so J_acc is the LP's
    timed = timed_route(data, 0, (0,), 14)
    lp = plan_trajectories(data, [timed_visits(data, timed)], along(data, timed))
    assert lp is not None
    assert done.objective == pytest.approx(100.0 * 14 + lp.acceleration_cost, abs=1e-4)


def test_trajectory_lp_is_infeasible_when_the_timing_is_too_short(tin):
    data = PlannerData(scenario(), tin)
    timed = timed_route(data, 0, (0,), 14)
    too_short = [(point, step - 1 if point == 0 else step) for point, step in timed]  # 6 steps out: 840 m < 890 m
    assert plan_trajectories(data, [timed_visits(data, too_short)], along(data, too_short)) is None
    assert plan_trajectories(data, [timed_visits(data, timed)], along(data, timed)) is not None


def test_compress_shortens_a_slow_plan_to_the_bound(grid, tin):
    data = PlannerData(scenario(), tin)
    timed = timed_route(data, 0, (0,), 17)  # three steps too slow
    slow = plan_trajectories(data, [timed_visits(data, timed)], along(data, timed))
    candidate = Candidate(slow.positions_m, [17], 17, ((0,),))
    shorter = compress(data, candidate)
    assert shorter is not None and shorter.mission_steps == 14
    done, plan = completed(data, shorter, grid)
    assert plan.mission_steps == 14


def test_repair_moves_a_relay_plan_into_a_tighter_radius(grid, tin):
    from planner.strategy.repair import repair
    from planner.strategy.timing import candidate_timing

    sc = relay_scenario(0.0).model_copy(update={"horizon_s": 80.0})
    loose = PlannerData(sc, tin)
    plan = next(bound_guided_plans(loose))
    _, links = candidate_timing(loose, plan)
    used = {lk.step for lk in links if loose.is_vehicle(lk.b)}  # the relay steps
    assert used
    r_con = loose.r_con_m.copy()
    for i in used:  # shrink the server-relay radius below what the plan uses at the relay steps
        for a, b in [(lk.a, lk.b) for lk in links if lk.step == i and loose.is_vehicle(lk.b)]:
            chi = plan.positions[a, i] - plan.positions[b, i]
            need = float(np.max(np.abs(XI @ chi)))
            r_con[a, b, i] = r_con[b, a, i] = need - 30.0
    tight = PlannerData(sc, tin, r_con_m=r_con)
    assert not complete_candidate(build_model(tight), plan, 20.0).has_plan  # the old positions fail
    moved = repair(tight, plan)
    assert moved is not None and moved.mission_steps == plan.mission_steps
    completed(tight, moved, grid)


def test_repair_relays_a_direct_link_that_no_longer_fits(grid, tin):
    from planner.strategy.repair import repair
    from planner.strategy.timing import candidate_timing

    base = relay_scenario(0.0)
    sc = scenario(landing_m=base.landing_m, horizon_s=80.0, vehicles=[v.model_dump() for v in base.vehicles],
                  base_stations=[b.model_dump() for b in base.base_stations],
                  tasks=[dict(name="A", waypoints_m=[[700.0, 500.0, 200.0]])],  # in range: a direct link
                  communication=dict(t_delay_s=0.0, r_con_initial_m=750.0))
    loose = PlannerData(sc, tin)
    plan = next(bound_guided_plans(loose))
    _, links = candidate_timing(loose, plan)
    assert links and all(not loose.is_vehicle(lk.b) for lk in links)
    r_con = loose.r_con_m.copy()
    for lk in links:  # the base out of the server's reach, and the other UAV too far away as it is
        r_con[lk.a, lk.b, lk.step] = r_con[lk.b, lk.a, lk.step] = 450.0
        r_con[0, 1, lk.step] = r_con[1, 0, lk.step] = 400.0
    tight = PlannerData(sc, tin, r_con_m=r_con)
    assert not complete_candidate(build_model(tight), plan, 20.0).has_plan
    moved = repair(tight, plan)
    assert moved is not None
    done, fixed = completed(tight, moved, grid)
    assert fixed.mission_steps == plan.mission_steps


def test_a_horizon_shorter_than_the_mission_bound_is_bad_input(tin):
    from planner import FormulationOptions, ScenarioError

    sc = scenario(horizon_s=65.0)  # 13 steps; the task needs 14 (70 s)
    with pytest.raises(ScenarioError, match=r"horizon 65 s \(13 steps\) is too short.*14 steps \(70 s\)") as err:
        build_model(PlannerData(sc, tin))
    assert err.value.field == "horizon_s" and err.value.value == 65.0
    # without the cut the model is built, and the solver has to find out
    assert build_model(PlannerData(sc, tin, options=FormulationOptions(mission_bound_cut=False))).model is not None


def test_a_waypoint_on_a_plateau_edge_gets_a_narrower_trust_square():
    # ground 20 m, a cliff at x = 1040-1060 m up to a plateau of 120 m; the task's waypoint stands on the
    # plateau 40 m from the cliff's top. Over the 60 m square the cliff triangle's plane, extrapolated onto
    # the plateau, asks for z >= 420 m where the waypoint's cube allows 240 m: infeasible; 20 m is not
    from planner.strategy.margins import TRUST_SQUARE_M
    from planner.strategy.trajectory import _solve_once
    from terrain import EnuFrame, TerrainGrid, build_tin

    xs, ys = np.arange(0.0, 2001.0, 20.0), np.arange(0.0, 1001.0, 20.0)
    z = np.tile(np.interp(xs, [0.0, 1040.0, 1060.0, 2000.0], [20.0, 20.0, 120.0, 120.0]), (len(ys), 1))
    grid = TerrainGrid(x_m=xs, y_m=ys, z_m=z, elevation_m=z, frame=EnuFrame(60.0, 10.0))
    tin = build_tin(grid, max_error_m=1.0, max_triangles=16)
    data = PlannerData(scenario(tasks=[dict(name="A", waypoints_m=[[1100.0, 500.0, 230.0]])],
                                landing_m=[100.0, 500.0, 150.0],
                                vehicles=[dict(name="uav1", initial_position_m=[100.0, 500.0, 150.0])]), tin)
    timed = timed_route(data, 0, (0,), 18)
    routes, reference = [timed_visits(data, timed)], along(data, timed)
    assert _solve_once(data, routes, reference, [], TRUST_SQUARE_M) is None
    lp = plan_trajectories(data, routes, reference)
    assert lp is not None
    positions = lp.positions_m[0]
    clearance = positions[1:, 2] - tin.height_at(positions[1:, 0], positions[1:, 1])
    assert clearance.min() >= 100.0 - 1e-6  # d_TIN over the TIN at every step
    done, plan = completed(data, Candidate(lp.positions_m, [18], 18, ((0,),)), grid)
    assert plan.mission_steps == 18


def test_pair_relays_keep_their_share_of_the_whole_search_when_its_first_part_is_short():
    from planner.model import clock as clocks
    from planner.strategy.bound_guided import pair_relays_allowance
    from planner.strategy.budget import Budget
    with clocks.deterministic_clock():
        first_part = Budget(6.0)  # the search's first 6 s of the 15 s its caller means to give it
        # 0.3 of the first part alone is 1.8 s: spent by searches at missions with no pair relays,
        # the mission that has them would get nothing; of the whole search's 15 s, 4.5 s
        assert pair_relays_allowance(first_part, 0.0, 0.3, 3.0, 1.8) == pytest.approx(0.0, abs=1e-9)
        assert pair_relays_allowance(first_part, 15.0, 0.3, 3.0, 1.8) == pytest.approx(2.7, abs=1e-6)
        assert pair_relays_allowance(first_part, 15.0, 0.3, 3.0, 0.0) == pytest.approx(3.0)  # the cap per search
        assert pair_relays_allowance(first_part, 15.0, 0.3, 3.0, 4.5) <= 0.0  # the whole share spent
        clocks.clock().charge(5.0)
        assert pair_relays_allowance(first_part, 15.0, 0.3, 3.0, 0.0) <= 1.0  # never past the budget's end


def test_landing_orders_give_the_bounds_order_first_then_every_other_the_routes_allow():
    from planner.strategy.bound_guided import landing_orders
    # the relay (vehicle 1, least route 20 steps) may take the later landing slot from the server (25)
    assert landing_orders([25, 20], [26, 25]) == [[26, 25], [25, 26]]
    # the server's least route is 26 steps: it cannot land at 25, so the bound's order is the only one
    assert landing_orders([26, 20], [26, 25]) == [[26, 25]]
    orders = landing_orders([10, 10, 10], [12, 11, 13])
    assert orders[0] == [12, 11, 13] and len(orders) == 6 and all(sorted(o) == [11, 12, 13] for o in orders)
