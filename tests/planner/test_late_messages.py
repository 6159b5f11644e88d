"""The late messages' class (planner.model.constraints.dataflow.late_step): messages whose t_delay
window reaches the horizon's end share one class of variables. The model keeps its optimum, and the
class's flows split into messages that the independent checker accepts, every message delivered."""

from __future__ import annotations

import pytest

from planner import FormulationOptions, PlannerData, SolveOptions, build_model, plan_once
from planner.model.constraints.dataflow import late_step, message_windows

from .tiny import relay_scenario


@pytest.fixture(scope="module")
def terrain(flat_terrain):
    return flat_terrain


def test_data_ferried_home_need_variables_linear_in_the_horizon(terrain):
    _, tin = terrain
    ferried = PlannerData(relay_scenario(t_delay_s=120.0, vehicles=1), tin)  # t_delay = the horizon
    apart = PlannerData(relay_scenario(t_delay_s=120.0, vehicles=1), tin,
                        options=FormulationOptions(late_message_class=False))
    assert late_step(ferried) == 1  # every message's window reaches the end: one class
    store, rate = message_windows(ferried)
    store_apart, rate_apart = message_windows(apart)
    n = ferried.n
    assert len(rate) == n and len(store) == n - 1  # one vehicle, one base: a rate per step
    assert len(rate_apart) == n * (n + 1) // 2  # per message, each to the end: N (N + 1) / 2


@pytest.mark.parametrize("t_delay_s", [120.0, 60.0])
def test_the_class_keeps_the_optimum_and_its_flows_pass_the_checker(t_delay_s, terrain):
    grid, tin = terrain
    sc = relay_scenario(t_delay_s=t_delay_s, vehicles=1)
    options = SolveOptions(time_limit_s=60.0, mip_gap=1e-6, progress=False, deterministic=True)
    results = {}
    for late in (True, False):
        result = plan_once(sc, tin, grid=grid, solve_options=options,
                           formulation=FormulationOptions(late_message_class=late))
        assert result.solve.status == "optimal", result.solve.message
        assert result.checker_ok, result.violations
        results[late] = result
    assert results[True].solve.objective == pytest.approx(results[False].solve.objective, rel=1e-6)
    flows = results[True].plan.flows
    sensed = results[True].plan.trajectory.query("sensing")
    # every message sensed is delivered whole to the base, within its window (the checker's (52))
    delivered = flows[flows.rx == "base"].groupby("created_step").rate_mbps.sum() * sc.dt_s
    assert len(delivered) == len(sensed)
    assert delivered.to_numpy() == pytest.approx(sc.dt_s * sc.communication.sensing_rate_mbps)
    assert len(build_model(PlannerData(sc, tin)).model.dataflow__c) < \
        len(build_model(PlannerData(sc, tin, options=FormulationOptions(late_message_class=False))).model.dataflow__c)
