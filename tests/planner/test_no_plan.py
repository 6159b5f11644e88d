"""What "no plan" means (planner.strategy.no_plan): proved infeasible by the whole model or by a
relaxation, or undecided; and the constraint group to relax first, found within the time limit."""

import time

from planner import PlannerData, SolveOptions, plan_once
from planner.model.highs import INFEASIBLE, NO_PLAN
from planner.strategy.budget import Budget
from planner.strategy.no_plan import NoPlanFinding, explain_no_plan

from .tiny import relay_scenario, scenario

#: a no-fly zone over the only task's only waypoint: no plan can visit it
OVER_A = dict(name="over A", polygon_m=[[850.0, -50.0], [1100.0, -50.0], [1100.0, 250.0], [850.0, 250.0]])


def test_out_of_range_without_a_relay_names_communication_within_the_limit(grid, tin):
    # one UAV, a task 900 m from the base beyond R_con = 750 m and t_delay 0: the data cannot reach
    # the base at once, and no second UAV can relay it
    limit_s = 30.0
    t0 = time.perf_counter()
    result = plan_once(relay_scenario(t_delay_s=0.0, vehicles=1), tin, grid=grid,
                       solve_options=SolveOptions(time_limit_s=limit_s, progress=False))
    took_s = time.perf_counter() - t0
    assert result.solve.status == INFEASIBLE and result.plan is None
    f = result.solve.finding
    assert f["verdict"] == "infeasible" and f["proved_by"].startswith("HiGHS on the whole model")
    assert f["relax_first"] == "communication" and f["tried"][-1] == {**f["tried"][-1], "group": "communication",
                                                                       "outcome": "plan"}
    assert any(i.startswith("communication.t_delay_s = 0") for i in f["inputs"])
    assert took_s <= limit_s + 5.0  # the finding is part of the time limit, not after it


def test_a_no_fly_zone_over_the_task_is_what_to_relax(tin):
    result = plan_once(scenario(no_fly_zones=[OVER_A]), tin, solve_options=SolveOptions(time_limit_s=40.0, progress=False))
    f = result.solve.finding
    assert result.solve.status == INFEASIBLE and f["relax_first"] == "nofly"
    # the units before it were left out in vain: infeasible without each of them too
    assert [t["group"] for t in f["tried"]][-1] == "nofly"
    assert all(t["outcome"] == "infeasible" for t in f["tried"][:-1])
    lines = NoPlanFinding(**f).lines()
    assert lines[0].startswith("infeasible, proved by HiGHS") and lines[1].startswith("relax first: nofly")
    assert "over A" in lines[1]


def test_a_relaxation_proved_infeasible_proves_the_scenario_infeasible(tin):
    # the whole solve undecided (status no_plan): the relaxation without collision is infeasible as
    # well, and every plan of the model would be one of it
    data = PlannerData(scenario(no_fly_zones=[OVER_A]), tin)
    budget = Budget(30.0)
    f = explain_no_plan(data, NO_PLAN, budget, SolveOptions(time_limit_s=30.0, progress=False), "nothing")
    assert f.verdict == "infeasible" and f.tried[0]["group"] == "collision" and f.tried[0]["outcome"] == "infeasible"
    assert f.proved_by == "HiGHS on the model without collision (13)-(16) (a relaxation)"
    assert f.relax_first == "nofly"


def test_no_time_left_is_undecided_and_says_so(tin):
    data = PlannerData(scenario(no_fly_zones=[OVER_A]), tin)
    f = explain_no_plan(data, NO_PLAN, Budget(1.0), SolveOptions(time_limit_s=1.0, progress=False),
                        "2 start(s) tried, none completed")
    assert f.verdict == "undecided" and f.tried == [] and f.relax_first is None
    assert NoPlanFinding(**f.as_dict()).lines() == [
        "undecided within the time limit: 2 start(s) tried, none completed", "no relaxation tried: no time was left"]


def test_the_share_kept_for_the_finding():
    from planner.strategy.phases import NO_PLAN_FLOOR_S, kept_for_finding

    assert kept_for_finding(100.0, 0.25) == 25.0
    assert kept_for_finding(24.0, 0.25) == 12.0 and NO_PLAN_FLOOR_S > 12.0  # at most half of what is left
    assert kept_for_finding(40.0, 0.25) == NO_PLAN_FLOOR_S  # the floor: a relaxed model's build and a solve
    assert kept_for_finding(40.0, 0.0) == 0.0 and kept_for_finding(-1.0, 0.25) == 0.0
