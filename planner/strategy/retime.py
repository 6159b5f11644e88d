"""The radio loop's next solve, started from the previous iteration's plan (Section 4.1 in [GJ]).

After a tightening only a few (pair, step) radii changed, so the previous plan is the best guide to
the next. In order, each step tried only where the one before found no plan:

1. **keep**: the previous positions held, HiGHS completes the binaries and flows;
2. **repair**: the trajectory LP moves the positions until every link the plan used fits the new
   R_con, with the same timing (:func:`planner.strategy.repair.repair`);
3. **window**: the positions of the vehicles of the links that broke set free within a few steps
   of those links, every other position held: HiGHS finds positions, relays and flows there
   (:func:`window_steps`);
4. **retime**: the same assignment planned again for the new R_con by the bound-guided search
   (planner.strategy.bound_guided), from the least mission up: its relay searches re-time the
   vehicles, adding steps only where the data need them, and the trajectory LP moves the relay
   points where the links need them (:func:`retime`);
5. otherwise None, and the caller plans afresh.

The plan found is then the MIP start of the full model; the assignment probes
(planner.strategy.probes) raise its bound on eta, and it is solved for what is left of the time limit.
"""

from __future__ import annotations

from dataclasses import replace

from planner.model.data import PlannerData
from planner.model.highs import NO_PLAN, SolveOptions, SolveResult
from planner.strategy.budget import Budget
from planner.strategy.candidate import candidate_from_values
from planner.strategy.geometry import link_need_m
from planner.strategy.repair import repair

#: steps around a broken link within which its vehicles' positions are set free, tried in turn
WINDOWS_STEPS = (3, 6)
#: the share of the time limit each of keep, repair and retime may take at most
STEP_SHARE = 0.25
#: and seconds at most
STEP_MAX_S = 20.0


def broken_links(data: PlannerData, values: dict) -> list[tuple[int, int, int]]:
    """The previous plan's links (p, q, step) that its connectivity binaries switched on (57) and
    that no longer fit the data's R_con at its positions."""
    pos = candidate_from_values(data, values).positions
    out = []
    for key, value in values.items():
        if not key.startswith("connectivity__b[") or value < 0.5:
            continue
        p, q, i = (int(k) for k in key[len("connectivity__b["):-1].split(","))
        other = pos[q, i] if data.is_vehicle(q) else data.base_position(q)
        if link_need_m(data, pos[p, i], other) > float(data.r_con_m[p, q, i]) + 1e-6:
            out.append((p, q, i))
    return out


def window_steps(data: PlannerData, broken, window_steps: int) -> set[tuple[int, int]]:
    """The (vehicle, step) pairs of the vehicles of the ``broken`` links within ``window_steps`` of
    their steps: the positions the window step sets free."""
    free = set()
    for p, q, i in broken:
        for v in (p, q):
            if data.is_vehicle(v):
                free |= {(v, k) for k in range(max(1, i - window_steps), min(data.n, i + window_steps) + 1)}
    return free


def retime(data: PlannerData, built, previous, budget: Budget) -> SolveResult:
    """The previous plan's assignment planned again on the new R_con (module docstring, step 4):
    planner.strategy.bound_guided restricted to it, each relay timing search given a third of
    ``budget``, from the least mission up; the first plan HiGHS completes is loaded into the model."""
    from planner.strategy.bound_guided import bound_guided_plans
    from planner.strategy.completion import complete_candidate

    found = None
    plans = bound_guided_plans(data, budget=budget, assignments=[previous.assignment],
                               pair_relays_s=budget.left() / 3, pair_relays_share=1.0)
    for candidate in plans:
        if candidate is None or budget.expired():
            break
        found = complete_candidate(built, candidate, budget.allow(STEP_MAX_S))
        if found.has_plan:
            return found
    return found or SolveResult(status=NO_PLAN, objective=None, bound=None, gap=None, solve_s=0.0,
                                first_plan_s=None, trace=[], message="no plan for the previous assignment")


def solve_from_previous(data: PlannerData, built, values: dict, options: SolveOptions, started_at: float):
    """Keep, repair, re-plan a window of or retime the previous plan (module docstring), then solve the full model from
    it for what is left of the time limit (counted from ``started_at``) by the default strategy's final
    phase (planner.strategy.final.final_solve and settle: the plan found stands where the final solve
    finds none in its time). Returns (the SolveResult, "keep" | "repair" | "window <steps>" |
    "retime"), or None when none of them gives a plan."""
    from planner.strategy.completion import complete_candidate
    from planner.strategy.final import final_solve, settle
    from planner.strategy.options import StrategyOptions
    from planner.strategy.phases import probe_for_shorter

    budget = Budget(options.time_limit_s, started_at)
    limit = min(STEP_MAX_S, options.time_limit_s * STEP_SHARE)
    previous = candidate_from_values(data, values)
    how = "keep"
    found = complete_candidate(built, previous, budget.allow(limit))
    if not found.has_plan:
        how = "repair"
        moved = repair(data, previous)
        if moved is not None:
            found = complete_candidate(built, moved, budget.allow(limit))
    broken = broken_links(data, values)
    for window in WINDOWS_STEPS:
        if found.has_plan or not broken:
            break
        how = f"window {window}"
        found = complete_candidate(built, previous, budget.allow(limit / len(WINDOWS_STEPS)),
                                   free=window_steps(data, broken, window))
    if not found.has_plan:
        how = "retime"
        found = retime(data, built, previous, budget.sub(limit))
    if not found.has_plan:
        return None
    found_s = budget.elapsed()
    strategy = StrategyOptions()
    found_objective = found.objective
    floor_s = strategy.final_share * options.time_limit_s  # deterministic mode: see final_solve
    if strategy.assignment_probes:  # proofs that no plan lands sooner raise the model's bound on eta
        _, shorter = probe_for_shorter(built, budget, floor_s, strategy, replace(options, progress=False))
        if shorter is not None:  # a shorter mission, loaded in the model
            found_objective = shorter
    result = settle(final_solve(built, options, budget, warm=True, floor_s=floor_s), data, built, budget, found_s,
                    found_objective)
    return result, how
