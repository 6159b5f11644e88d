"""Visit windows of the relaxation and the assignment probes that raise the bound on eta."""

from planner import PlannerData, build_model, extract_plan, verify_plan
from planner.bounds.mission import mission_lower_bound, visit_windows
from planner.strategy.probes import probe_assignment, probe_missions

from .tiny import relay_scenario, scenario


def test_visit_windows_follow_the_slack(tin):
    # 7 steps out, 7 back (test_timed): landing by 14 leaves no slack, by 16 two steps either way
    data = PlannerData(scenario(), tin)
    assert visit_windows(data, 0, (0,), 14) == {0: (7, 7), "land": (14, 14)}
    assert visit_windows(data, 0, (0,), 16) == {0: (7, 9), "land": (14, 16)}
    assert visit_windows(data, 0, (0,), 13) is None


def test_probe_proves_one_step_less_infeasible_and_finds_the_optimum(tin):
    built = build_model(PlannerData(scenario(), tin, options=scenario_options()))
    assert probe_assignment(built, ((0,),), 13, 20.0) == "infeasible"
    assert probe_assignment(built, ((0,),), 14, 20.0) == "plan"
    assert round(built.model.tasks__eta.value) == 14
    # the probe's fixings are undone
    assert not any(v.fixed for v in built.model.tasks__btask.values())


def scenario_options():
    from planner import FormulationOptions

    return FormulationOptions(mission_bound_cut=False)  # the probe, not the cut, must see 13 fail


def test_probes_find_a_shorter_relay_mission_than_the_start(grid, tin):
    # the probes go up from the mission bound (a valid lower bound: nothing shorter exists) to just
    # below the start's mission; here the first probe, at the bound itself, finds a plan there
    data = PlannerData(relay_scenario(0.0).model_copy(update={"horizon_s": 80.0}), tin)
    bound = mission_lower_bound(data).eta_steps
    built = build_model(data)
    outcomes = probe_missions(built, below=bound + 1, time_limit_s=60.0, probe_time_limit_s=20.0)
    assert [(o.mission_steps, o.outcome) for o in outcomes] == [(bound, "plan")]
    plan = extract_plan(built)
    assert plan.mission_steps == bound
    violations = verify_plan(data.scenario, plan, tin=tin, grid=grid, r_con_m=data.r_con_m)
    assert violations.empty, violations


def test_probes_raise_the_bound_where_no_relay_exists(tin):
    # one UAV and t_delay 0: the far task can never reach the base, which the relaxation cannot see;
    # each probe proves "no plan lands by E" and raises the model's bound on eta
    data = PlannerData(relay_scenario(0.0, vehicles=1).model_copy(update={"horizon_s": 80.0}), tin)
    built = build_model(data)
    first = mission_lower_bound(data).eta_steps
    outcomes = probe_missions(built, below=first + 3, time_limit_s=60.0, probe_time_limit_s=20.0)
    assert [o.outcome for o in outcomes] == ["infeasible"] * 3
    assert built.model.tasks__eta.lb == first + 3


def test_a_probe_asks_for_feasibility_and_gives_the_model_its_objective_back(tin):
    import pyomo.environ as pyo

    built = build_model(PlannerData(scenario(), tin))
    objective = built.model.objective
    assert probe_assignment(built, ((0,),), 14, 20.0) == "plan"
    active = list(built.model.component_data_objects(pyo.Objective, active=True))
    assert active == [objective] and not hasattr(built.model, "probes__objective")


def test_a_probe_plan_smoothed_by_the_trajectory_lp_costs_less_and_passes_the_checker(grid, tin):
    # the relay plan HiGHS finds for feasibility at the bound (12 steps), re-planned by the trajectory
    # LP for the same timing and links without margins (it lies on the MILP's limits): completed by
    # HiGHS and judged by the checker, it costs less than the probe's own plan completed the same way
    import pyomo.environ as pyo

    from planner.strategy.candidate import candidate_from_values
    from planner.strategy.polish import polish, timing_of_values

    from .tiny import completed

    data = PlannerData(relay_scenario(0.0).model_copy(update={"horizon_s": 80.0}), tin)
    built = build_model(data)
    assert probe_assignment(built, ((0,), ()), 12, 30.0) == "plan"
    values = {v.name: v.value for v in built.model.component_data_objects(pyo.Var)}
    routes, links = timing_of_values(data, values)
    assert max(r.landing_step for r in routes) <= 12
    assert any(data.is_vehicle(lk.b) for lk in links), "the far task's data go through the relay"
    smoother = polish(data, values)
    assert smoother is not None and smoother.mission_steps <= 12
    as_probed, _ = completed(data, candidate_from_values(data, values), grid)
    smoothed, plan = completed(data, smoother, grid)
    assert plan.mission_steps <= 12
    assert smoothed.objective < as_probed.objective  # measured: 1211.5 against 1306.1


def test_terrain_free_probes_give_the_full_probes_verdicts_and_plans_that_clear_the_terrain(grid, tin):
    # the probe without the terrain (17)-(24) is a relaxation: its "infeasible" is the full probe's;
    # its plan, re-planned over the terrain by the trajectory LP and completed by HiGHS on the full
    # model, is a plan of the scenario that lands by E (the independent checker sees the terrain)
    from planner.strategy.lazy_terrain import lazy_terrain

    built = build_model(PlannerData(scenario(), tin, options=scenario_options()))
    relaxed = lazy_terrain(built)
    assert relaxed is not None and relaxed.rows and "terrain" in built.groups
    assert probe_assignment(built, ((0,),), 13, 20.0, relaxed) == "infeasible"
    assert probe_assignment(built, ((0,),), 14, 20.0, relaxed) == "plan"
    plan = extract_plan(built)
    assert plan.mission_steps <= 14
    assert verify_plan(built.data.scenario, plan, tin=tin, grid=grid, r_con_m=built.data.r_con_m).empty
    assert not any(v.fixed for v in built.model.tasks__btask.values())
    assert all(row.active for rows in relaxed.rows.values() for row in rows)

    data = PlannerData(relay_scenario(0.0).model_copy(update={"horizon_s": 80.0}), tin)
    built = build_model(data)
    bound = mission_lower_bound(data).eta_steps
    outcomes = probe_missions(built, below=bound + 1, time_limit_s=60.0, probe_time_limit_s=20.0, terrain_free=True)
    assert [(o.mission_steps, o.outcome) for o in outcomes] == [(bound, "plan")]
    plan = extract_plan(built)
    assert plan.mission_steps == bound
    violations = verify_plan(data.scenario, plan, tin=tin, grid=grid, r_con_m=data.r_con_m)
    assert violations.empty, violations


def test_a_terrain_free_probe_plan_through_a_ridge_is_lifted_over_it():
    # out and back across a tent ridge 220 m high at 150 m: the probe without terrain rows flies
    # through it (the steps below the ridge found as an independent height function says); with the
    # rows of those steps added, or re-planned by the trajectory LP, the plan clears it
    import numpy as np
    import pyomo.environ as pyo

    from planner.strategy.lazy_terrain import lazy_terrain
    from planner.strategy.probes import _probe
    from terrain import build_tin

    from .tiny import ridge_grid, ridge_height_m

    grid = ridge_grid()
    ridge = build_tin(grid, max_error_m=1.0, max_triangles=16)
    data = PlannerData(scenario(horizon_s=80.0), ridge)
    built = build_model(data)
    relaxed = lazy_terrain(built)
    E = mission_lower_bound(data).eta_steps
    every_row = relaxed.rows_outside(set())
    assert len(every_row) == sum(len(rows) for rows in relaxed.rows.values())  # none held: all left out
    while _probe(built, ((0,),), E, 30.0, leave_out=every_row) != "plan":
        E += 1
    assert all(row.active for rows in relaxed.rows.values() for row in rows)
    pos = np.array([[pyo.value(built.model.vehicle__pos[0, i, d]) for d in range(3)] for i in range(1, data.n + 1)])
    under = {(0, i + 1) for i in np.flatnonzero(pos[:, 2] < ridge_height_m(pos[:, 0]) + 100.0 - 1e-2)}
    assert under, "the relaxed plan flies through"
    assert under <= relaxed.below_ground() <= under | {(0, i + 1) for i in np.flatnonzero(
        pos[:, 2] < ridge_height_m(pos[:, 0]) + 100.0)}
    held = relaxed.widened(relaxed.below_ground())
    assert all((p, i + k) in held for p, i in under for k in (-1, 0, 1) if (p, i + k) in relaxed.rows)
    if _probe(built, ((0,),), E, 30.0, leave_out=relaxed.rows_outside(held)) == "plan":
        assert not relaxed.below_ground() & held  # the rows in hold their steps above the ridge

    assert probe_assignment(built, ((0,),), E, 30.0, relaxed) == "plan"
    plan = extract_plan(built)
    assert plan.mission_steps <= E
    violations = verify_plan(data.scenario, plan, tin=ridge, grid=grid, r_con_m=data.r_con_m)
    assert violations.empty, violations


def test_the_probes_may_take_all_the_time_before_the_final_share():
    # probes_until_final (default): every second left before the final solve's share, the first probe
    # at each E all of it, however near the start is to the bound; off: the rule before 2026-12-25
    from planner.strategy.options import StrategyOptions
    from planner.strategy.phases import probe_allowance

    # (all the probes, the first at each E, the others in all: half of what is left, at most 40 s)
    assert probe_allowance(61.0, 1, StrategyOptions(), 120.0) == (61.0, 61.0, 30.5)
    assert probe_allowance(100.0, 1, StrategyOptions(), 120.0) == (100.0, 100.0, 40.0)
    old = StrategyOptions(probes_until_final=False)
    assert probe_allowance(61.0, 1, old, 120.0) == (30.5, 15.0, 30.5)  # half of it; the first probe 15 s
    assert probe_allowance(61.0, 2, old, 120.0) == (60.0, 60.0, 30.5)  # a wide gap: half the time limit
    assert probe_allowance(100.0, 1, old, 120.0) == (40.0, 15.0, 40.0)  # assignment_probes_budget_s


def test_a_proof_on_the_session_leaves_its_model_as_it_found_it(tin):
    # a proof runs on the strategy's one translation of the model (planner.model.highs.HighsSession):
    # its holds, the terrain rows it leaves out and its objective (eta alone) are HiGHS's for that run
    # only; after it every column bound, row bound, cost and the offset are the model's again
    import numpy as np

    from planner.model import pyomo_highs
    from planner.strategy.lazy_terrain import lazy_terrain

    built = build_model(PlannerData(scenario(), tin, options=scenario_options()))
    relaxed = lazy_terrain(built)
    assert probe_assignment(built, ((0,),), 14, 20.0, relaxed, on_session=True) == "plan"  # translates first

    def lp_arrays():
        lp = pyomo_highs.highs_of(built.session()._opt).getLp()
        return [np.array(a, dtype=float).copy() for a in (lp.col_lower_, lp.col_upper_, lp.row_lower_,
                                                          lp.row_upper_, lp.col_cost_)] + [lp.offset_]

    before = lp_arrays()
    assert np.count_nonzero(before[4]) > 1  # the model's objective, not eta alone
    assert probe_assignment(built, ((0,),), 14, 20.0, relaxed, on_session=True) == "plan"
    # a proof: no plan lands by step 13 with this assignment where the translated probe says so too
    translated = probe_assignment(built, ((0,),), 13, 20.0, relaxed)
    assert probe_assignment(built, ((0,),), 13, 20.0, relaxed, on_session=True) == translated
    after = lp_arrays()
    for a, b in zip(before[:5], after[:5]):
        assert np.array_equal(a, b)
    assert before[5] == after[5]
