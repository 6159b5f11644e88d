"""One plan on many workers (planner.strategy.workers, flows.workers): in deterministic mode the
corridors' pipelined starts give the same plan on a local two-worker Dask cluster as in-process."""

from __future__ import annotations

import pytest

from planner import SolveOptions, StrategyOptions, plan_once
from planner.strategy import workers
from planner.strategy.workers import InProcess

from flows.workers import plan_workers
from tests.planner.tiny import relay_scenario


@pytest.fixture(scope="module")
def terrain(flat_terrain):
    return flat_terrain


def _plan(terrain, deterministic=True):
    grid, tin = terrain
    options = SolveOptions(time_limit_s=30.0, mip_gap=1e-6, progress=False, deterministic=deterministic)
    return plan_once(relay_scenario(t_delay_s=120.0, vehicles=2), tin, grid=grid, solve_options=options,
                     strategy=StrategyOptions(corridor_build_share=0.0))


def test_two_dask_workers_give_the_in_process_plan(terrain):
    class Counting(InProcess):
        jobs = 0

        def submit(self, fn, *args):
            Counting.jobs += 1
            return super().submit(fn, *args)

    with workers.using(Counting()):
        here = _plan(terrain)
    assert Counting.jobs >= 1  # the starts' completions went through the executor
    with plan_workers(workers=2) as executor:
        assert workers.current() is executor
        there = _plan(terrain)
    assert workers.current() is None
    for result in (here, there):
        assert result.started_from == "afresh, in corridors"
        assert result.solve.has_plan and result.checker_ok, (result.solve.message, result.violations)
    assert here.solve.objective == there.solve.objective
    assert here.plan.trajectory.equals(there.plan.trajectory)
    assert here.solve.bound == there.solve.bound


def test_in_wall_clock_mode_results_are_taken_in_as_they_are_done(terrain):
    with workers.using(InProcess()):  # each job done at once: taken in from the budget's ticks, too
        result = _plan(terrain, deterministic=False)
    assert result.started_from == "afresh, in corridors"
    assert result.solve.has_plan and result.checker_ok, (result.solve.message, result.violations)
    assert result.solve.bound <= result.solve.objective
