"""The incumbent's reduction (planner.strategy.reduction): it never removes a plan cheaper than the
incumbent. Checked against HiGHS's proven optimum of the whole model on a small two-UAV case."""

from __future__ import annotations

import pytest

from planner import FormulationOptions, PlannerData, SolveOptions, build_model
from planner.bounds.mission import assignment_bounds
from planner.bounds.turns import acceleration_lower_bound
from planner.model.highs import MODEL_VALUES
from planner.strategy.reduction import holding_eta, incumbent_reduction, longest_useful_mission

from .tiny import scenario

#: two UAVs, two short tasks: 4 assignments, HiGHS proves the 6-step optimum in about a second
TWO_TASKS = dict(horizon_s=60.0, t_separation_s=5.0,
                 vehicles=[dict(name="uav1", initial_position_m=[100.0, 100.0, 150.0]),
                           dict(name="uav2", initial_position_m=[100.0, 300.0, 150.0])],
                 tasks=[dict(name="A", waypoints_m=[[500.0, 100.0, 150.0]]),
                        dict(name="B", waypoints_m=[[300.0, 500.0, 150.0]])])
EXACT = SolveOptions(time_limit_s=60.0, mip_gap=1e-6, threads=1, seed=0)


@pytest.fixture(scope="module")
def optimum(tin):
    data = PlannerData(scenario(**TWO_TASKS), tin)
    built = build_model(data)
    result = built.session().solve(EXACT)
    assert result.status == "optimal"
    return data, built, result


def test_longest_useful_mission_follows_the_objective(optimum):
    data, built, result = optimum
    gamma = data.scenario.gamma_finish
    least = assignment_bounds(data).least_eta_steps
    E = longest_useful_mission(data, result.objective, least)
    assert gamma * E + acceleration_lower_bound(data, E)[0] <= result.objective
    assert E + 1 > data.n or gamma * (E + 1) + acceleration_lower_bound(data, E + 1)[0] > result.objective
    floor = gamma * least + acceleration_lower_bound(data, least)[0]
    assert longest_useful_mission(data, floor, least) == least
    assert longest_useful_mission(data, floor - 1e-3, least) is None


@pytest.mark.parametrize("worse_by", [0.0, 150.0])
def test_the_reduced_model_keeps_the_optimum(optimum, worse_by):
    """With the optimal plan loaded and an incumbent J* (or one 150 worse, so longer missions and more
    assignments stay), the reduction holds binaries the plan satisfies, and HiGHS over the reduced
    model proves the same optimum."""
    data, built, result = optimum
    reduction = incumbent_reduction(built, result.objective + worse_by)
    assert reduction is not None and reduction.hold
    eta = int(round(built.model.tasks__eta.value))
    assert reduction.eta_max_steps >= eta
    assert all(abs(var.value - value) < 1e-6 for var, value in reduction.hold)
    held = {var.name: value for var, value in reduction.hold}
    if worse_by == 0.0:  # one assignment of the four: who serves which task is held
        assert reduction.assignments == 1 < len(assignment_bounds(data))
        assert sum(name.startswith("tasks__btask") for name in held) == 4
    else:  # a longer mission and a second assignment stay open
        assert reduction.assignments == 2 and reduction.eta_max_steps > eta
    with holding_eta(built.model, reduction):
        again = built.session().solve(EXACT, hold=reduction.hold, sync=[built.model.tasks__eta], start=MODEL_VALUES)
    assert again.status == "optimal"
    assert again.objective == pytest.approx(result.objective, abs=1e-4)
    assert built.model.tasks__eta.ub == data.n or built.model.tasks__eta.ub is None  # restored


def test_no_reduction_for_an_incumbent_below_every_plan(optimum):
    """An incumbent value below what any plan costs (a wrong input) holds nothing."""
    data, built, result = optimum
    least = assignment_bounds(data).least_eta_steps
    assert incumbent_reduction(built, data.scenario.gamma_finish * least - 1.0) is None


def test_off_where_the_formulation_has_no_turns_bound(tin):
    """Without the turns' cut the reduction uses A = 0: E is the largest mission gamma alone allows."""
    data = PlannerData(scenario(**TWO_TASKS), tin, options=FormulationOptions(turn_bound_cut=False))
    least = assignment_bounds(data).least_eta_steps
    gamma = data.scenario.gamma_finish
    assert longest_useful_mission(data, gamma * (least + 2) + 0.5, least) == least + 2


def test_final_solve_holds_the_reduction_then_gives_eta_its_bounds_back(optimum):
    """The final phase with the reduction: the optimum stands, and afterwards eta's column in HiGHS has
    the model's own bounds again (a later solve without ``sync`` must not keep eta <= E)."""
    from planner.strategy.budget import Budget
    from planner.strategy.final import final_solve

    data, built, result = optimum
    reduction = incumbent_reduction(built, result.objective)
    eta = built.model.tasks__eta
    assert reduction.eta_max_steps < eta.ub
    again = final_solve(built, EXACT, Budget(30.0), warm=True, reduction=reduction)
    assert again.objective == pytest.approx(result.objective, abs=1e-4)
    session = built.session()
    from planner.model import pyomo_highs

    column = pyomo_highs.column_of(session._opt, eta)
    lp = pyomo_highs.highs_of(session._opt).getLp()
    assert lp.col_upper_[column] == pytest.approx(eta.ub)
    assert lp.col_lower_[column] == pytest.approx(eta.lb)
