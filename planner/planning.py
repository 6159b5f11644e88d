"""One build-and-solve of a scenario: the model built, solved (the strategy, or resumed from the
previous iteration's plan), its plan read back and passed through the independent checker."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import pandas as pd
import pyomo.environ as pyo

from planner.model.build import BuiltModel, build_model
from planner.model.clock import deterministic_clock, now
from planner.model.data import FormulationOptions, PlannerData
from planner.model.highs import SolveOptions, SolveResult, solve_model
from planner.model.solution import Plan, extract_plan
from planner.scenario.clearance import check_ground
from planner.scenario.schema import Scenario
from planner.strategy.options import StrategyOptions
from planner.strategy.corridor import applies as corridor_applies
from planner.strategy.phases import solve_with_strategy
from planner.strategy.retime import solve_from_previous
from planner.verify import verify_plan


@dataclass
class PlanResult:
    """One build-and-solve: the solver's result, the plan's tables (if any) and the checker's verdict."""

    solve: SolveResult
    plan: Plan | None
    violations: pd.DataFrame | None
    built: BuiltModel | None  # the corridor's model where the strategy solved in corridors; None without a plan there
    started_from: str = "afresh"  # how the solve started: afresh, or how the previous plan was resumed

    @property
    def checker_ok(self) -> bool | None:
        return None if self.violations is None else self.violations.empty

    def values(self) -> dict:
        """The solved model's variable values by name (a plan to resume from in the next iteration)."""
        return {v.name: v.value for v in self.built.model.component_data_objects(pyo.Var) if v.value is not None}


def plan_once(scenario: Scenario, tin, *, r_con_m=None, grid=None, solve_options: SolveOptions | None = None,
              formulation: FormulationOptions | None = None, start: dict | None = None,
              strategy: StrategyOptions | None = None, previous: dict | None = None,
              link_shadows: tuple = ()) -> PlanResult:
    """Build the model, solve it, extract the plan and pass it through the independent checker.

    ``strategy`` defaults to :class:`planner.strategy.options.StrategyOptions` (bound-guided or
    constructed start, assignment probes);
    ``StrategyOptions.plain()`` solves cold. A given MIP ``start`` takes the place of the constructed one.
    ``link_shadows`` (planner.model.link_shadows) are the regions the radio loop found whose links to
    a base carry no data. ``previous`` (the previous iteration's variable values, :meth:`PlanResult.values`) is resumed by
    planner.strategy.retime.solve_from_previous (keep, repair, window, retime) within the time limit,
    and the solve starts afresh only where none of those works; ``started_from`` says which.

    With ``solve_options.deterministic`` (or the scenario's ``solver.deterministic``) every phase
    counts work, not wall seconds (planner.model.clock), on one thread: the same inputs give the same plan.
    """
    options = solve_options or SolveOptions(time_limit_s=scenario.solver.time_limit_s, mip_gap=scenario.solver.mip_gap,
                                            threads=scenario.solver.threads, seed=scenario.solver.seed,
                                            deterministic=scenario.solver.counts_work(default=False))
    if options.deterministic:
        options = replace(options, threads=1)  # one thread: the same search on every run
    wall_started = time.perf_counter()
    # the user's limit makes the promise (planner.model.clock.WorkClock.promise: the first limit given
    # counts): given here, not by the first phase that asks, since resuming from a previous plan begins
    # with sub-solves of a few seconds, and the first of them held the whole solve to its promise (a
    # final solve with 44 s of work left was given 10 wall seconds, and no plan)
    with deterministic_clock(options.deterministic, options.time_limit_s) as clock:
        result = _plan_once(scenario, tin, r_con_m, grid, options, formulation, start, strategy, previous,
                            tuple(link_shadows))
    result.solve.wall_s = time.perf_counter() - wall_started
    result.solve.deterministic = options.deterministic and clock.broken is None
    if clock.broken is not None:
        result.solve.message += f"; not deterministic: {clock.broken}"
    return result


def _plan_once(scenario, tin, r_con_m, grid, options, formulation, start, strategy, previous,
               link_shadows) -> PlanResult:
    started = now()  # the time limit covers the build too
    if grid is not None:
        check_ground(scenario, grid)
    data = PlannerData(scenario, tin, r_con_m=r_con_m, link_shadows=link_shadows,
                       options=formulation or FormulationOptions())
    strategy = strategy or StrategyOptions()
    plain = start is not None or strategy == StrategyOptions.plain()
    # too large to build in the time limit: the strategy solves in corridors (planner.strategy.corridor)
    in_corridors = not plain and corridor_applies(data, options.time_limit_s, strategy)
    built = None if in_corridors else build_model(data)
    resumed = None
    if previous is not None and built is not None:
        resumed = solve_from_previous(data, built, previous, options, started)
    if resumed is not None:
        result, how = resumed
    elif plain:
        result, how = solve_model(built.model, options, start=start), "mip start" if start is not None else "plain"
    else:
        if previous is not None and built is not None:  # the previous plan could not be resumed: afresh
            built = build_model(data)
        solved = solve_with_strategy(data, options, strategy, built=built, started_at=started)
        result, built, how = solved.solve, solved.built, "afresh" if not in_corridors else "afresh, in corridors"
    if not result.has_plan:
        return PlanResult(result, None, None, built, how)
    plan = extract_plan(built)
    violations = verify_plan(scenario, plan, tin=tin, grid=grid, r_con_m=data.r_con_m)
    return PlanResult(result, plan, violations, built, how)
