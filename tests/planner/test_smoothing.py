"""Smoothing a plan that feasibility left wherever it fell (planner.strategy.polish: re-timing by the
turns' bound, the visit-step descent; planner.strategy.smoothing.smoothed): real HiGHS probe plans,
completed by HiGHS and judged by the independent checker."""

from __future__ import annotations

import pyomo.environ as pyo
import pytest

from planner import PlannerData, SolveOptions, build_model, extract_plan, verify_plan
from planner.bounds.turns import TurnSearch, objective_lower_bound
from planner.strategy.budget import Budget
from planner.strategy.candidate import candidate_from_values
from planner.strategy.completion import complete_candidate
from planner.strategy.options import StrategyOptions
from planner.strategy.polish import descended, least_turn_routes, retimed, timing_of_values
from planner.strategy.probes import probe_assignment
from planner.strategy.smoothing import smoothed

from .tiny import scenario

L_TURN = dict(horizon_s=110.0, tasks=[dict(name="A", waypoints_m=[[1000.0, 100.0, 150.0], [1000.0, 600.0, 150.0]])])


@pytest.fixture(scope="module")
def probed(tin):
    """An L-shaped task probed for feasibility only, landing by step 21 (the least mission is 18)."""
    data = PlannerData(scenario(**L_TURN), tin)
    built = build_model(data)
    assert probe_assignment(built, ((0,),), 21, 30.0) == "plan"
    values = {v.name: v.value for v in built.model.component_data_objects(pyo.Var)}
    return data, built, values


def _turn_cost(search: TurnSearch, points, steps) -> float:
    """(A1) of one fixed timing, leg by leg (the landing last)."""
    names = ["start", *points, "land"]
    times = [0, *steps]
    legs = [search.leg(a, b, t1 - t0) for a, b, t0, t1 in zip(names, names[1:], times, times[1:])]
    return search.turn(None, legs[0]) + sum(search.turn(x, y) for x, y in zip(legs, legs[1:])) + \
        search.stop(legs[-1], times[-1])


def test_re_timing_keeps_order_and_landing_and_turns_least(probed):
    data, _, values = probed
    routes, _ = timing_of_values(data, values)
    new = least_turn_routes(data, routes)
    assert new is not None
    old, fresh = routes[0], new[0]
    assert [v.centre_m for v in fresh.visits] == [v.centre_m for v in old.visits]
    assert fresh.landing_step == old.landing_step
    steps = [v.step for v in fresh.visits]
    assert steps == sorted(set(steps)) and steps[0] >= 1 and steps[-1] < fresh.landing_step
    search = TurnSearch(data, 0)
    points = [0, 1]
    before = _turn_cost(search, points, [*(v.step for v in old.visits), old.landing_step])
    after = _turn_cost(search, points, [*steps, fresh.landing_step])
    assert after <= before + 1e-9
    assert after == pytest.approx(search.timing(points, old.landing_step)[0])


@pytest.mark.parametrize("make", [retimed, descended])
def test_each_smoothing_completes_to_a_cheaper_checked_plan(probed, grid, make):
    data, built, values = probed
    as_probed = complete_candidate(built, candidate_from_values(data, values), 20.0)
    candidate = make(data, values)
    assert candidate is not None
    done = complete_candidate(built, candidate, 20.0)
    assert done.has_plan and done.objective < as_probed.objective
    plan = extract_plan(built)
    assert verify_plan(data.scenario, plan, tin=data.tin, grid=grid, r_con_m=data.r_con_m).empty
    assert done.objective >= objective_lower_bound(data).objective - 1e-6


def test_smoothed_keeps_the_best_plan_in_the_model(probed, grid):
    data, built, values = probed
    for var in built.model.component_data_objects(pyo.Var):
        if not var.fixed:
            var.set_value(values[var.name], skip_validation=True)
    start = complete_candidate(built, candidate_from_values(data, values), 20.0)
    assert start.has_plan
    best = smoothed(built, start.objective, Budget(60.0), 0.0, StrategyOptions(),
                    SolveOptions(time_limit_s=60.0, mip_gap=0.0, threads=1, progress=False))
    assert best < start.objective
    assert pyo.value(built.model.objective) == pytest.approx(best, rel=1e-6)
    plan = extract_plan(built)
    assert verify_plan(data.scenario, plan, tin=data.tin, grid=grid, r_con_m=data.r_con_m).empty
