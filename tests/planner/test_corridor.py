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

from .tiny import flat_grid, flat_tin, relay_scenario, ridge_grid, scenario


@pytest.fixture(scope="module")
def terrain():
    grid = flat_grid()
    return grid, flat_tin(grid)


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
