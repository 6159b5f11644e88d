"""The radio loop's next solve from the previous plan (planner.strategy.retime): after a tightening its
mission is the least there is under the new R_con (HiGHS proves one step less infeasible), and the
independent checker finds every link within the new R_con."""

import time

import numpy as np
import pyomo.environ as pyo
import pytest

from planner import PlannerData, SolveOptions, build_model, extract_plan, plan_once, verify_plan
from planner.strategy.budget import Budget
from planner.strategy.candidate import candidate_from_values
from planner.strategy.completion import probe_mission
from planner.strategy.retime import broken_links, retime, solve_from_previous

from .tiny import relay_scenario

QUICK = SolveOptions(time_limit_s=20.0, mip_gap=0.05, progress=False)


@pytest.fixture(scope="module")
def first(grid, tin):
    """The relay scenario's plan under the initial R_con, its variable values and relayed steps."""
    sc = relay_scenario(t_delay_s=0.0).model_copy(update={"horizon_s": 80.0})
    result = plan_once(sc, tin, grid=grid, solve_options=QUICK)
    assert result.checker_ok
    values = {v.name: v.value for v in result.built.model.component_data_objects(pyo.Var) if v.value is not None}
    flows = result.plan.flows
    relayed = sorted(set(flows[(flows.tx != "base") & flows.rx.isin(["uav1", "uav2"])].step))
    assert relayed, "the task is out of the base's range: a UAV must relay"
    return sc, values, result.plan, relayed


def tightened(sc, plan, relayed, radius_m):
    """R_con shrunk to ``radius_m`` for the relay pair at the relayed steps (as Section 4.1 would)."""
    n = len(sc.node_names)
    r = np.full((n, n, sc.n_steps + 1), sc.communication.r_con_initial_m)
    r[0, 1, relayed] = r[1, 0, relayed] = radius_m
    return r


def test_the_previous_plan_breaks_where_the_radius_shrank(first, tin):
    sc, values, plan, relayed = first
    data = PlannerData(sc, tin, r_con_m=tightened(sc, plan, relayed, 300.0))
    broken = broken_links(data, values)
    assert broken and {i for _, _, i in broken} <= set(relayed)
    assert not broken_links(PlannerData(sc, tin), values)  # under the R_con it was planned for, none


@pytest.mark.parametrize("radius_m", [450.0, 300.0])
def test_resumed_plan_has_the_optimal_mission_for_the_new_radius(first, grid, tin, radius_m):
    sc, values, plan, relayed = first
    r_con = tightened(sc, plan, relayed, radius_m)
    data = PlannerData(sc, tin, r_con_m=r_con)
    built = build_model(data)
    t0 = time.perf_counter()
    out = solve_from_previous(data, built, values, QUICK, t0)
    wall_s = time.perf_counter() - t0
    assert out is not None
    result, how = out
    # the times count from the start of the solve, every phase included, and keep the limit
    assert 0.0 < result.first_plan_s <= result.solve_s <= QUICK.time_limit_s + 5.0
    # solve_s counts from t0, the whole resumption included: never more than the wall time since,
    # and not started late (a clock started after the repair or window phases would lose seconds)
    assert wall_s - 1.0 <= result.solve_s <= wall_s + 1e-6
    assert result.trace[-1][0] <= result.solve_s + 1e-6
    assert how != "afresh"
    resumed = extract_plan(built)
    assert verify_plan(sc, resumed, tin=tin, grid=grid, r_con_m=r_con).empty  # every link within the new R_con
    assert result.has_plan and resumed.mission_steps >= plan.mission_steps  # a tighter R_con gains nothing
    outcome, _ = probe_mission(data, resumed.mission_steps - 1, 30.0)
    assert outcome == "infeasible", "a shorter mission exists under the new R_con"


def test_retime_keeps_the_previous_assignment(first, grid, tin):
    sc, values, plan, relayed = first
    r_con = tightened(sc, plan, relayed, 300.0)
    data = PlannerData(sc, tin, r_con_m=r_con)
    built = build_model(data)
    previous = candidate_from_values(data, values)
    result = retime(data, built, previous, Budget(30.0))
    assert result.has_plan
    again = extract_plan(built)
    assert verify_plan(sc, again, tin=tin, grid=grid, r_con_m=r_con).empty
    assert again.visits.groupby("task").vehicle.first().to_dict() == plan.visits.groupby("task").vehicle.first().to_dict()


def test_the_plan_found_stands_when_the_final_solve_finds_none(first, tin):
    """The final phase shared with the default strategy (planner.strategy.final.settle): a final solve
    that found nothing in its time leaves the start plan, with a bound of gamma lb(eta) raised by the
    turns' bound (planner.bounds.turns), its time counted from the solve's start."""
    from planner.bounds.turns import objective_lower_bound
    from planner.model.highs import FEASIBLE, NO_PLAN, SolveResult
    from planner.strategy.final import settle

    sc, values, plan, relayed = first
    data = PlannerData(sc, tin)
    built = build_model(data)
    budget = Budget(30.0)
    nothing = SolveResult(NO_PLAN, None, None, None, 0.0, None, [], "time limit")
    out = settle(nothing, data, built, budget, start_s=1.5, start_objective=1234.0)
    assert out.status == FEASIBLE and out.objective == 1234.0
    least = built.model.tasks__eta.lb
    turns = objective_lower_bound(data, int(least)).objective
    assert turns > sc.gamma_finish * least
    assert out.bound == pytest.approx(turns)
    assert out.first_plan_s == 1.5 and out.trace[0] == (1.5, 1234.0, None)
    assert 0.0 <= out.solve_s <= budget.elapsed()
