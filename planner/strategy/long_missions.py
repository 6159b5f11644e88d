"""The strategy for missions whose full model is too large to build within the time limit
(planner.strategy.corridor): the starts completed each in its corridor's model, the best one
improved there for the rest of the limit, and the whole problem's bound beside it."""

from __future__ import annotations

from dataclasses import replace

from planner.model.build import check_buildable
from planner.model.clock import clock
from planner.model.data import PlannerData
from planner.model.highs import NO_PLAN, SolveOptions, SolveResult
from planner.strategy.budget import Budget
from planner.strategy.corridor import as_whole_problem, build_corridor, no_corridor_plan, translation_s
from planner.strategy.final import final_solve, objective_floor, settle
from planner.strategy.options import StrategyOptions
from planner.strategy.phases import StrategyResult, _Goal, _Incumbent, _starts, completed_better


def solve_in_corridors(data: PlannerData, options: SolveOptions, strategy: StrategyOptions, budget: Budget,
                       least_eta_steps: int) -> StrategyResult:
    """Plan ``data`` without its full model: each start (best kind first, as planner.strategy.phases
    offers them) completed by HiGHS in the model of its corridor, until one lands within
    ``improve_above_bound_steps`` of the mission bound or the starts' time is up; then HiGHS on the
    best one's corridor, warm-started from it, for what is left (not in deterministic mode: the work
    meter does not see HiGHS's root node there, and on the 12 km example the final solve ran to the
    promise, 165 wall s for a 120 s limit, and found nothing better). The bound is the whole problem's."""
    check_buildable(data)  # the whole model's checks: the same errors as its build
    reserve = strategy.final_share * options.time_limit_s
    quiet = replace(options, progress_every_s=max(options.progress_every_s, budget.every_s))
    goal, best, best_built = _Goal(budget), _Incumbent(), None
    with budget.phase("starts"):
        for candidate in _starts(data, strategy, budget, reserve, goal):
            if best.exists and budget.elapsed() > goal.until_s:
                break
            if budget.allow(strategy.completion_time_limit_s, reserve_s=reserve) < 1.0:
                break
            best.tried += 1
            budget.say(f"start: plan {best.tried} ({candidate.mission_steps} steps): its corridor's model")
            built = build_corridor(data, candidate)
            size = built.size()
            # the completion's limit counts its translation (planner.model.highs): HiGHS gets its own share
            limit = budget.allow(strategy.completion_time_limit_s + translation_s(size), reserve_s=reserve)
            if translation_s(size) > budget.left():  # it could not be stopped: the limit is a promise
                budget.say(f"start: plan {best.tried}'s corridor ({size['constraints']:,} constraints) would take "
                           f"about {translation_s(size):.0f} s to pass to HiGHS, more than the "
                           f"{budget.left():.0f} s left")
                break
            budget.say(f"start: completing plan {best.tried} in its corridor ({size['binaries']:,} binaries)")
            done = completed_better(built, candidate, limit, quiet, budget, best)
            if done is None:
                continue
            best_built = built
            goal.shorter_than = candidate.mission_steps
            goal.until_s = strategy.improve_share * options.time_limit_s
            budget.best = f"objective {done.objective:.2f} ({candidate.mission_steps} steps)"
            budget.say(f"start: plan {best.tried} completed, {budget.best}")
            if candidate.mission_steps - least_eta_steps <= strategy.improve_above_bound_steps:
                break
    if not best.exists:
        budget.say(f"start: none of {best.tried} plans completed in its corridor")
        return StrategyResult(no_corridor_plan(best.tried, budget.elapsed()), None, None, best.tried, None,
                              phases=dict(budget.phases))
    with budget.phase("final"):
        if clock().deterministic:  # its root node is beyond the work meter (planner.model.clock)
            budget.say("no final solve in deterministic mode: HiGHS's root node on a corridor's model runs "
                       "uncounted by the work meter; the best completed start is the plan")
            result = SolveResult(NO_PLAN, None, None, None, 0.0, None, [], "")
        else:
            result = final_solve(best_built, options, budget, warm=True, floor_s=reserve,
                                 what="the best start's corridor")
    final_found = result.has_plan and result.objective < best.objective - 1e-6
    result = settle(result, data, best_built, budget, best.first_s, best.objective, best.events)
    result = as_whole_problem(result, objective_floor(data, least_eta_steps), options.mip_gap)
    result.message = (result.message + "; " if result.message else "") + \
        "solved in the corridor of the best start (the whole model is too large); the bound is the whole problem's"
    budget.say(f"done: {result.status}, objective {result.objective:.2f}, bound {result.bound:.2f} (whole problem)")
    return StrategyResult(result, best.first_s, best.objective, best.tried, best_built, False, [], dict(budget.phases),
                          "final" if final_found else best.found_by)
