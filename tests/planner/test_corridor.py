"""Long missions in corridors (planner.strategy.corridor): the starts completed in a model narrowed
around their positions. Its plans are plans of the whole model (the independent checker sees the
scenario), and the bound it reports is the whole problem's: below the optimum HiGHS proves on the
whole model."""

from __future__ import annotations

import numpy as np
import pytest

from planner import PlannerData, SolveOptions, StrategyOptions, plan_once
from planner.strategy.corridor import applies, corridor_around, corridor_data, growing_components

from terrain import build_tin

from .tiny import relay_scenario, ridge_grid, scenario


@pytest.fixture(scope="module")
def terrain(flat_terrain):
    return flat_terrain


def test_the_corridor_spans_the_neighbouring_steps_and_its_width():
    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 1000, size=(2, 12, 3))
    box = corridor_around(pos, steps=2, half_width_m=40.0)
    for p in range(2):
        for i in range(12):
            near = pos[p, max(i - 2, 0):i + 3]
            assert np.allclose(box[p, i, :, 0], near.min(axis=0) - 40.0)
            assert np.allclose(box[p, i, :, 1], near.max(axis=0) + 40.0)


def test_a_corridor_only_narrows_the_bounds_and_the_model():
    tin = build_tin(ridge_grid(), max_error_m=1.0, max_triangles=16)
    data = PlannerData(scenario(horizon_s=150.0), tin)
    pos = np.repeat(np.asarray(data.scenario.vehicles[0].initial_position_m, dtype=float)[None, None], data.n + 1, 1)
    inner = corridor_data(data, pos)
    full, narrow = data.position_bounds, inner.position_bounds
    assert np.all(narrow[..., 0] >= full[..., 0] - 1e-9) and np.all(narrow[..., 1] <= full[..., 1] + 1e-9)
    assert growing_components(inner) < growing_components(data)
    assert not applies(data, 120.0, StrategyOptions())  # a small model is built whole
    assert applies(data, 120.0, StrategyOptions(corridor_build_share=0.0))
    assert not applies(data, 120.0, StrategyOptions.plain())


@pytest.mark.parametrize("case", ["ferried", "direct"])
def test_in_corridors_the_plan_is_checked_and_the_bound_lies_below_the_whole_models_optimum(case, terrain):
    grid, tin = terrain
    sc = (relay_scenario(t_delay_s=120.0, vehicles=1) if case == "ferried" else
          scenario(horizon_s=150.0, tasks=[dict(name="A", waypoints_m=[[800.0, 300.0, 150.0], [1200.0, 500.0, 150.0]])]))
    options = SolveOptions(time_limit_s=60.0, mip_gap=1e-6, progress=False, deterministic=True)
    whole = plan_once(sc, tin, grid=grid, solve_options=options)
    assert whole.solve.status == "optimal" and whole.checker_ok, whole.solve.message
    narrow = plan_once(sc, tin, grid=grid, solve_options=options, strategy=StrategyOptions(corridor_build_share=0.0))
    assert narrow.started_from == "afresh, in corridors"
    assert narrow.solve.has_plan and narrow.checker_ok, (narrow.solve.message, narrow.violations)
    assert narrow.solve.objective >= whole.solve.objective - 1e-6
    assert narrow.solve.bound <= whole.solve.objective + 1e-6
    assert narrow.solve.gap == pytest.approx((narrow.solve.objective - narrow.solve.bound) / narrow.solve.objective)
    assert "whole problem" in narrow.solve.message


def test_pruning_by_a_corridors_bounds_keeps_its_optimum(terrain):
    """FormulationOptions.prune_by_bounds (on in corridors): the vehicle pairs the corridor keeps apart
    lose their collision rows, the links it puts out of reach their rows and rates; HiGHS proves the
    same optimum with and without on the corridor around a checked plan."""
    from dataclasses import replace

    from planner import build_model, extract_plan, verify_plan
    from planner.model.highs import solve_model

    grid, tin = terrain
    far = relay_scenario(t_delay_s=0.0, vehicles=2).model_dump()
    far["tasks"][0]["waypoints_m"] = [[1400.0, 500.0, 200.0]]  # 1 300 m from the base: a relay, and links out of reach
    far["horizon_s"] = 200.0
    data = PlannerData(type(relay_scenario())(**far), tin)
    options = SolveOptions(time_limit_s=60.0, mip_gap=1e-6, progress=False, deterministic=True)
    first = plan_once(data.scenario, tin, grid=grid, solve_options=replace(options, time_limit_s=20.0, mip_gap=0.05))
    assert first.solve.has_plan and first.checker_ok
    m = first.built.model
    pos = np.array([[[m.vehicle__pos[p, i, d].value for d in range(3)] for i in range(data.n + 1)]
                    for p in data.vehicles])
    pruned = corridor_data(data, pos, steps=0, half_width_m=10.0)  # narrow: HiGHS proves its optimum fast
    kept = PlannerData(data.scenario, tin, options=replace(pruned.options, prune_by_bounds=False),
                       derived=data.derived, corridor_m=pruned.corridor_m)
    a, b = build_model(pruned), build_model(kept)
    assert a.data.options.prune_by_bounds and not b.data.options.prune_by_bounds
    assert len(a.model.collision__b) < len(b.model.collision__b)  # pairs kept apart
    assert any(v.fixed for v in a.model.connectivity__b.values())  # links out of reach
    assert len(a.model.dataflow__c) < len(b.model.dataflow__c)
    assert a.size()["binaries"] < b.size()["binaries"] and a.size()["constraints"] < b.size()["constraints"]
    results = [solve_model(built.model, options) for built in (a, b)]
    assert all(r.status == "optimal" for r in results), [r.message for r in results]
    assert results[0].objective == pytest.approx(results[1].objective, abs=1e-6)
    assert results[0].objective <= first.solve.objective + 1e-6  # the corridor holds the plan it is around
    plan = extract_plan(a)
    assert verify_plan(data.scenario, plan, tin=tin, grid=grid, r_con_m=data.r_con_m).empty
