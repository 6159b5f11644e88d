"""Smoothing a completed plan: lower its acceleration cost with the trajectory LP
(planner.strategy.polish) while HiGHS can complete the result, within the budget."""

from __future__ import annotations

from dataclasses import replace

from planner.model.data import PlannerData
from planner.model.highs import SolveOptions, relative_gap
from planner.strategy.budget import Budget
from planner.strategy.candidate import candidate_from_values
from planner.strategy.completion import complete_candidate, snapshot
from planner.strategy.final import objective_floor
from planner.strategy.options import StrategyOptions
from planner.strategy.polish import DESCENT_S, descended, polish, retimed, unlinked

SMOOTHINGS = ("retimed", "descended", "descended with its links", "unlinked", "polished")


def _smoothing(label: str, data: PlannerData, values: dict, seconds: float):
    """The candidate of one smoothing of planner.strategy.polish (see :func:`smoothed`)."""
    if label == "retimed":
        return retimed(data, values)
    if label.startswith("descended"):
        return descended(data, values, seconds, hold_links=label.endswith("links"))
    return unlinked(data, values) if label == "unlinked" else polish(data, values)


def smoothed(built, objective: float, budget: Budget, reserve: float, strategy: StrategyOptions,
             options: SolveOptions, events: list | None = None) -> float:
    """The objective of the completed plan in the model (``objective``) after trying to lower its
    acceleration cost with the trajectory LP (planner.strategy.polish), in the order of SMOOTHINGS:
    its visits re-timed to turn least; moved a step at a time while the LP costs less, without the
    links its data flowed over and then with them; its own timing without its links, then with them.
    Each is completed by HiGHS from the best plan so far and kept where that costs less, until the
    plan is within the gap of the valid floor (objective_floor). The best plan stays in the model."""
    m = built.model
    floor = objective_floor(built.data, m.tasks__eta.lb)
    best = (objective, snapshot(m))
    try:
        for label in SMOOTHINGS:
            if relative_gap(best[0], floor) <= options.mip_gap:
                break  # within the gap of a valid bound already: nothing to gain
            if budget.allow(strategy.completion_time_limit_s, reserve_s=reserve) < 2.0:
                break
            # a descent gets half of what is left before the reserve, the rest is for its completion
            seconds = min(DESCENT_S, 0.5 * budget.allow(budget.left(), reserve_s=reserve))
            candidate = _smoothing(label, built.data, {var.name: value for var, value in best[1]}, seconds)
            limit = budget.allow(strategy.completion_time_limit_s, reserve_s=reserve)
            if candidate is None or limit < 1.0:
                continue
            done = complete_candidate(built, candidate, limit, replace(options, progress_label="completion",
                                                                       clock_offset_s=budget.elapsed()))
            if done.has_plan and done.objective < best[0] - 1e-6:
                budget.say(f"smoothing: {label} plan completed, objective {done.objective:.2f}")
                best = (done.objective, snapshot(m))
                if events is not None:
                    events.append((budget.elapsed(), done.objective))
    finally:  # the best plan back in the model, whatever a later attempt left there
        for var, value in best[1]:
            if not var.fixed:
                var.set_value(value, skip_validation=True)
    return best[0]


def settle_probe_plan(built, budget: Budget, reserve: float, strategy: StrategyOptions, options: SolveOptions) -> float:
    """The objective of the plan a probe left in the model, made smoother first: a probe minimises eta
    alone, so its positions are re-planned by the trajectory LP for the same timing and links
    (planner.strategy.polish) and completed by HiGHS with them held under the model's own objective;
    where that finds nothing, the probe's plan itself is completed so (its acceleration slacks need
    not be tight), and where that fails too its values stay."""
    m = built.model
    saved = snapshot(m)
    values = {var.name: value for var, value in saved}
    for candidate in (polish(built.data, values), candidate_from_values(built.data, values)):
        limit = budget.allow(strategy.completion_time_limit_s, reserve_s=reserve)
        if candidate is None or limit < 1.0:
            continue
        done = complete_candidate(built, candidate, limit, replace(options, progress_label="completion",
                                                                   clock_offset_s=budget.elapsed()))
        if done.has_plan:
            budget.say(f"probes: the probe's plan completed, objective {done.objective:.2f}")
            return smoothed(built, done.objective, budget, reserve, strategy, options)
    for var, value in saved:
        if not var.fixed:
            var.set_value(value, skip_validation=True)
    return float(m.objective.expr())
