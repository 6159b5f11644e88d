"""The final phase: the full model warm-started for what is left of the budget, and its result
settled as the whole solve's (valid floors on the bound, the trace on the budget's clock)."""

from __future__ import annotations

import math
from dataclasses import replace

from planner.bounds.mission import assignment_bounds, bounds_hold
from planner.bounds.turns import objective_lower_bound
from planner.model.clock import clock
from planner.model.constraints.acceleration import raise_turn_bound
from planner.model.data import PlannerData
from planner.model.highs import FEASIBLE, MODEL_VALUES, NO_PLAN, SolveOptions, SolveResult, relative_gap
from planner.strategy.budget import Budget
from planner.strategy.reduction import Reduction, holding_eta


def final_solve(built, options: SolveOptions, budget: Budget, warm: bool, floor_s: float = 0.0,
                reduction: Reduction | None = None, keep_s: float = 0.0, what: str = "the full model") -> SolveResult:
    """The final phase: the full model on the HiGHS session the completions translated (eta's bound
    synced: probes raise it), warm-started from the plan loaded in the model where ``warm``, for what
    is left of ``budget``; with the incumbent's ``reduction`` held (its binaries and
    eta's upper bound, planner.strategy.reduction). In deterministic mode it gets ``floor_s`` work seconds
    at least: there HiGHS cannot stop an earlier run inside its root node (planner.model.clock), and a run
    that overran must not take the final solve's share. ``keep_s`` seconds of the budget are left
    over (the floor lowered by as much). ``what``: the model's name in the progress line."""
    if built.data.options.turn_bound_cut and budget.left() > 2.0:  # probes raised eta's bound: the cut too
        raised = raise_turn_bound(built.model, built.data, seconds=min(1.0, 0.1 * budget.left()))
        if raised is not None:
            built.session().add(raised)
            budget.say(f"the turns' cut raised for eta >= {int(built.model.tasks__eta.lb)}")
    left = budget.left() - keep_s
    if clock().deterministic:
        left = max(left, floor_s - keep_s)
    budget.say(f"final solve of {what} ({left:.0f} s left)")
    if left < 0.5:
        return SolveResult(NO_PLAN, None, None, None, 0.0, None, [], "no time left for the final solve")
    # keep_s wall seconds of the promise too: the work meter sees little of a root node without a plan
    final = replace(options, time_limit_s=left, clock_offset_s=budget.elapsed(), wall_reserve_s=keep_s,
                    full_model=True)
    start = MODEL_VALUES if warm else None
    if reduction is None:
        return built.session().solve(final, sync=[built.model.tasks__eta], start=start)
    try:
        with holding_eta(built.model, reduction):
            return built.session().solve(final, hold=reduction.hold, sync=[built.model.tasks__eta], start=start)
    finally:  # eta's own bounds back in HiGHS too (the held columns the session restores itself)
        built.session().sync([built.model.tasks__eta])


#: wall seconds the turns' bound may take where probes raised eta's bound after the bound phase
RAISED_FLOOR_S = 1.0


def objective_floor(data: PlannerData, least_eta_steps: float, seconds: float = RAISED_FLOOR_S) -> float:
    """A valid lower bound on J where eta >= ``least_eta_steps`` holds: gamma times it, raised by the
    turns' bound where the formulation has it (planner.bounds.turns; computed once per data and
    least eta, within about ``seconds`` where not computed yet)."""
    least = float(least_eta_steps)
    floor = data.scenario.gamma_finish * least
    if data.options.turn_bound_cut and bounds_hold(data):
        floor = max(floor, objective_lower_bound(data, int(math.ceil(least - 1e-9)), seconds).objective)
    return floor


def settle(result: SolveResult, data: PlannerData, built, budget: Budget, start_s: float | None,
           start_objective: float | None, events=None) -> SolveResult:
    """The final solve's result as the whole solve's: the bound at least that of the turns every plan
    makes (planner.bounds.turns, for missions no shorter than eta's valid lower bound) and gamma
    lb(eta); the trace's bounds at least the floor known since the bound phase; the start plan (still
    loaded in the model) where the final solve found none; the plans found before the final solve
    (``events``: (seconds, objective); the start alone by default) put in the trace at their times;
    and every time counted from the budget's start, as the time limit is."""
    offset = budget.elapsed() - result.solve_s  # when the final solve began
    floor = objective_floor(data, built.model.tasks__eta.lb)
    known = objective_floor(data, assignment_bounds(data).least_eta_steps)  # since the bound phase
    result.trace = [(t, inc, None if bnd is None else max(bnd, known)) for t, inc, bnd in result.trace]
    if result.has_plan:
        if result.bound is None or result.bound < floor:
            result.bound = floor
            result.gap = relative_gap(result.objective, floor)
    elif start_s is not None:
        result = SolveResult(FEASIBLE, start_objective, floor, relative_gap(start_objective, floor), result.solve_s,
                             None, result.trace, "the start plan: the final solve found no better one in its time")
    result.solve_s = budget.elapsed()
    result.trace = [(t + offset, inc, bnd) for t, inc, bnd in result.trace]
    if start_s is not None:
        result.first_plan_s = start_s if result.first_plan_s is None else min(start_s, result.first_plan_s + offset)
        before = sorted(events) if events else [(start_s, start_objective)]
        result.trace[:0] = [(t, objective, None) for t, objective in before]
    elif result.first_plan_s is not None:
        result.first_plan_s += offset
    return result
