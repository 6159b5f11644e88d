"""The turns' lower bound on J (planner.bounds.turns): checked by hand on a straight out-and-back
flight, against HiGHS's proven optimum of the model without it, and as the strategy's reported bound."""

from __future__ import annotations

import math

import pytest

from planner import FormulationOptions, PlannerData, SolveOptions, build_model
from planner.bounds.turns import TurnSearch, acceleration_lower_bound, objective_lower_bound
from planner.strategy.phases import StrategyOptions, solve_with_strategy

from .tiny import scenario

WITHOUT_CUT = FormulationOptions(turn_bound_cut=False)


def _out_and_back_by_hand(sc, deadline, n_steps):
    """Start (100, 100) -> waypoint (1000, 100) -> land at the start, all at one altitude: only the x
    axis moves. Mean velocities per leg, each cube (half-side d) widening the leg's mean by d / (tau
    dt) at either end: J_acc >= w_x [(|a_out| + |a_back| - slack of both legs) + (|a_back| - its
    slack)], least over the legs' steps (each leg at least its distance less the cubes at V_max); the
    stop is not charged for a landing at step N (the model has no velocity at N)."""
    d, dt, v = sc.waypoint_tolerance_m, sc.dt_s, sc.vehicles[0].v_max_mps
    w_x = sc.vehicles[0].acceleration_weights[0]
    best = math.inf
    for out in range(1, deadline + 1):
        for back in range(1, deadline - out + 1):
            if (900.0 - d) / (out * dt) > v + 1e-9 or (900.0 - 2 * d) / (back * dt) > v + 1e-9:
                continue
            a_out, r_out = 900.0 / (out * dt), d / (out * dt)
            a_back, r_back = 900.0 / (back * dt), 2 * d / (back * dt)
            stop = max(a_back - r_back, 0.0) if out + back < n_steps else 0.0
            best = min(best, w_x * (max(a_out + a_back - r_out - r_back, 0.0) + stop))
    return best


def test_out_and_back_matches_the_hand_computation(tin):
    sc = scenario(horizon_s=80.0)
    data = PlannerData(sc, tin)
    search = TurnSearch(data, 0)
    assert data.n == 16
    for deadline in (14, 15, 16):
        assert search.bound(1, deadline) == pytest.approx(_out_and_back_by_hand(sc, deadline, data.n), abs=1e-9)
    assert search.bound(1, 16) < search.bound(1, 15)  # landing at N: no stop to pay
    assert search.bound(1, 13) == math.inf  # each 900 m leg less its cubes needs 7 steps at 28 m/s
    assert search.exact


@pytest.mark.parametrize("case", ["out-and-back", "landing-at-the-horizon", "L-turn"])
def test_bound_is_below_highs_proven_optimum(tin, case):
    """HiGHS proves the optimum of the model without the cut; the bound lies below it and close. With
    the horizon at the least mission (14 steps) the vehicle lands at step N, where the model has no
    velocity left to stop: the bound must not charge the stop there."""
    if case == "out-and-back":
        sc = scenario(horizon_s=80.0)
    elif case == "landing-at-the-horizon":
        sc = scenario(horizon_s=70.0)
    else:
        sc = scenario(horizon_s=100.0, tasks=[dict(name="A", waypoints_m=[[1000.0, 100.0, 150.0], [1000.0, 600.0, 150.0]])])
    data = PlannerData(sc, tin, options=WITHOUT_CUT)
    bound = objective_lower_bound(data)
    result = build_model(data).session().solve(SolveOptions(time_limit_s=60.0, mip_gap=1e-6, threads=1, seed=0))
    assert result.status == "optimal"
    assert bound.exact
    assert bound.objective <= result.objective + 1e-6
    optimum_acc = result.objective - sc.gamma_finish * bound.eta_steps
    assert bound.acceleration >= 0.95 * optimum_acc > 0.0  # tight on flat terrain: no climbs, no links


def test_two_vehicles_take_the_cheaper_landing_order(tin):
    """Landings one step apart: the vehicle whose route is cheaper to hurry lands first."""
    sc = scenario(horizon_s=100.0, t_separation_s=5.0,
                  vehicles=[dict(name="uav1", initial_position_m=[100.0, 100.0, 150.0]),
                            dict(name="uav2", initial_position_m=[100.0, 300.0, 150.0])],
                  tasks=[dict(name="A", waypoints_m=[[1000.0, 100.0, 150.0]])])
    data = PlannerData(sc, tin)
    eta = 15
    both = acceleration_lower_bound(data, eta)[0]
    searches = [TurnSearch(data, p) for p in data.vehicles]
    # one vehicle serves A, the other only lands; either lands first
    options = [searches[a].bound(1, la) + searches[1 - a].bound(0, lb)
               for a in (0, 1) for la, lb in ((eta, eta - 1), (eta - 1, eta))]
    assert both == pytest.approx(min(options))
    assert acceleration_lower_bound(data, 12)[0] == math.inf


def floor_eta(data) -> int:
    return objective_lower_bound(data).eta_steps


def test_strategy_reports_at_least_the_turns_bound(tin):
    """The cut is in the model, with the J_acc bound of the least mission, and the reported bound is no
    lower than the turns' bound on J (and no higher than the plan found)."""
    sc = scenario(horizon_s=100.0, tasks=[dict(name="A", waypoints_m=[[1000.0, 100.0, 150.0], [1000.0, 600.0, 150.0]])])
    data = PlannerData(sc, tin)
    floor = objective_lower_bound(data).objective
    strategy = solve_with_strategy(data, SolveOptions(time_limit_s=30.0, mip_gap=0.01, threads=1, seed=0),
                                   StrategyOptions())
    m = strategy.built.model
    assert m.acceleration__turn_bound.active
    assert strategy.solve.has_plan
    assert m.acceleration__turn_bound_value == pytest.approx(acceleration_lower_bound(data, floor_eta(data))[0])
    assert strategy.solve.bound >= floor - 1e-6
    assert floor - 1e-6 <= strategy.solve.bound <= strategy.solve.objective + 1e-6


def test_a_waypoint_at_the_landing_site_turns_the_itinerary_bounds_off(tin):
    """A landed vehicle still 'visits' a waypoint whose cube holds its parked position: with task B's
    two waypoints at the landing site the model lands at step 14 and visits B's second waypoint at a
    later step, while every itinerary of the bounds visits before landing (15 steps). The model then
    gets neither bound, and the proven optimum stands."""
    from planner.bounds.mission import bounds_hold, mission_lower_bound

    sc = scenario(horizon_s=80.0, tasks=[dict(name="A", waypoints_m=[[1000.0, 100.0, 150.0]]),
                                         dict(name="B", waypoints_m=[[100.0, 100.0, 150.0], [105.0, 100.0, 150.0]])])
    data = PlannerData(sc, tin)
    assert not bounds_hold(data)
    built = build_model(data)
    assert built.model.tasks__eta.lb == 1 and not hasattr(built.model, "acceleration__turn_bound")
    result = built.session().solve(SolveOptions(time_limit_s=60.0, mip_gap=1e-6, threads=1, seed=0))
    assert result.status == "optimal"
    eta = int(round(built.model.tasks__eta.value))
    assert eta == 14 < mission_lower_bound(data).eta_steps  # the itineraries' 15 would cut the optimum off
    assert bounds_hold(PlannerData(scenario(horizon_s=80.0), tin))


def test_the_cut_is_raised_with_eta_bound(tin):
    """Once probes raise eta's bound, the same cut for the new E joins the model (and HiGHS's copy)."""
    from planner.model.constraints.acceleration import raise_turn_bound

    sc = scenario(horizon_s=100.0, tasks=[dict(name="A", waypoints_m=[[1000.0, 100.0, 150.0], [1000.0, 600.0, 150.0]])])
    data = PlannerData(sc, tin)
    built = build_model(data)
    m = built.model
    assert raise_turn_bound(m, data) is None  # eta's bound has not risen
    E = int(m.tasks__eta.lb) + 1
    m.tasks__eta.setlb(E)
    raised = raise_turn_bound(m, data)
    assert raised is not None and raise_turn_bound(m, data) is None
    expected = acceleration_lower_bound(data, E)[0]
    assert 0.0 < expected < m.acceleration__turn_bound_value  # a longer mission turns less
    built.session().add(raised)
    result = built.session().solve(SolveOptions(time_limit_s=30.0, mip_gap=1e-4, threads=1, seed=0), sync=[m.tasks__eta])
    assert result.has_plan and result.objective >= sc.gamma_finish * E + expected - 1e-6
