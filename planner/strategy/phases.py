"""The default solve strategy: a constructed, communication-aware start completed by HiGHS with the
positions fixed, then the full model warm-started from it, every phase inside one time budget.

Each lever is a named option of :class:`StrategyOptions` and can be switched off to measure it;
``StrategyOptions.plain()`` is the straightforward cold solve.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field, replace

from planner.bounds.mission import assignment_bounds
from planner.bounds.turns import SEARCH_S
from planner.model.build import build_model
from planner.model.clock import deterministic_clock, now
from planner.model.data import PlannerData
from planner.model.highs import FEASIBLE, INFEASIBLE, OPTIMAL, SolveOptions, SolveResult, relative_gap
from planner.strategy.bound_guided import bound_guided_plans
from planner.strategy.budget import Budget
from planner.strategy.candidate import Candidate
from planner.strategy.completion import complete_candidate, probe_mission, snapshot
from planner.strategy.compress import compress
from planner.strategy.construct import best_first, constructed_search
from planner.strategy.corridor import applies as corridor_applies
from planner.strategy.final import final_solve, objective_floor, settle
from planner.strategy.heartbeat import Heartbeat
from planner.strategy.no_plan import explain_no_plan
from planner.strategy.options import StrategyOptions
from planner.strategy.probes import probe_missions
from planner.strategy.reduction import incumbent_reduction
from planner.strategy.smoothing import settle_probe_plan, smoothed

__all__ = ["StrategyOptions", "StrategyResult", "solve_with_strategy"]

#: HiGHS's presolve rule "probing" (kPresolveRuleProbing = 15) as a presolve_rule_off bit
PROBING_RULE_BIT = 1 << 15
#: the share of the final solve's reserve that settling a probe's plan may use: a probe that takes
#: all the time before the reserve and finds its plan at the end still gets it smoothed and completed
SETTLE_RESERVE_SHARE = 0.5


@dataclass
class StrategyResult:
    solve: SolveResult
    start_s: float | None          # seconds to the completed constructed plan (None if none)
    start_objective: float | None
    candidates_tried: int
    built: object
    mission_proven: bool = False   # the start's mission time eta is proven optimal (bound or probes)
    probes: list = None            # (horizon steps, outcome, seconds)
    phases: dict = field(default_factory=dict)  # seconds per phase (build, bound, starts, probes, final)
    #: the phase whose plan came back: "start" (a completed start), "smoothing", "probes" or "final"
    #: (HiGHS's own search); None without a plan
    found_by: str | None = None


class _Goal:
    """What a start must beat: once a plan is completed, only shorter missions are worth trying,
    and only until ``until_s`` seconds into the solve."""

    def __init__(self, budget: Budget):
        self.budget = budget
        self.shorter_than: int | None = None
        self.until_s: float | None = None

    def accepts(self, candidate: Candidate) -> bool:
        return self.shorter_than is None or candidate.mission_steps < self.shorter_than

    def over(self) -> bool:
        return self.until_s is not None and self.budget.elapsed() >= self.until_s

    def allow(self, wanted_s: float, reserve_s: float) -> float:
        """Seconds for a part of the starts: ``wanted_s`` at most, within the budget and the goal's time."""
        limit = min(wanted_s, self.budget.left() - reserve_s)
        if self.until_s is not None:
            limit = min(limit, self.until_s - self.budget.elapsed())
        return max(limit, 0.0)


def _starts(data: PlannerData, strategy: StrategyOptions, budget: Budget, reserve_s: float, goal: _Goal):
    """Candidate plans, best kind first, each kind within its share of the budget; once ``goal`` is
    set, only plans shorter than it. The bound-guided search gets ``bound_guided_first_s`` first;
    with a plan it goes on (for shorter ones, while the goal leaves time), without one the simulated
    plans come next and then the rest of its time, from where it paused."""
    guided = None
    if strategy.bound_guided_start:
        first_s = min(strategy.bound_guided_time_s, strategy.bound_guided_first_s)
        guided_budget = budget.sub(goal.allow(first_s, reserve_s))
        guided = bound_guided_plans(data, budget=guided_budget, goal=goal, planned_s=strategy.bound_guided_time_s,
                                    beyond_without_plan=strategy.search_on_without_plan)
        yield from _offer(guided, strategy.candidates, goal)
        if goal.until_s is not None:  # it gave a plan: it goes on for shorter ones
            if not goal.over():
                guided_budget.extend(goal.allow(float("inf"), reserve_s))
                yield from _offer(guided, strategy.candidates, goal)
            guided = None
    if strategy.constructed_start and not goal.over():
        sub = budget.sub(goal.allow(strategy.constructed_time_s, reserve_s))
        search = constructed_search(data, sub)

        def resume(used_s: float) -> None:  # the search's time left after the first plan, from now
            sub.extend(goal.allow(strategy.constructed_time_s - used_s, reserve_s))
        for candidate in _constructed(search, strategy.candidates, goal, resume):
            if goal.over():
                return
            if strategy.compress_constructed:
                shorter = compress(data, candidate, budget.sub(goal.allow(strategy.compress_time_s, reserve_s)))
                if shorter is not None and goal.accepts(shorter):
                    yield shorter
            if goal.accepts(candidate):
                yield candidate
    if guided is not None and not goal.over():
        rest_s = float("inf") if goal.until_s is not None else strategy.bound_guided_time_s - first_s
        # its own budget (the constructed search's has run out): before, its rest was never given
        guided_budget.extend(goal.allow(rest_s, reserve_s))
        yield from _offer(guided, strategy.candidates, goal)
        while goal.until_s is None and strategy.search_on_without_plan and goal.allow(float("inf"), reserve_s) >= 1.0:
            # still no plan: the search goes on, to longer missions, until the final solve's share
            guided_budget.extend(goal.allow(float("inf"), reserve_s))
            offered = 0
            for candidate in _offer(guided, strategy.candidates, goal):
                offered += 1
                yield candidate
            if not offered and not guided_budget.expired():
                return  # the search is through: every mission to the horizon tried


def _constructed(search, limit: int, goal: _Goal, resume=None):
    """Up to ``limit`` plans of the constructed search: without any plan yet, the first one found at
    once; the search then goes on (``resume`` is called with the seconds the first took, to give the
    search what is left of its time from now: the caller spent its own on completing it), and the
    others come shortest mission first."""
    taken = 0
    if goal.until_s is None:
        t0 = now()
        first = next(search, None)
        if first is None:
            return
        used_s = now() - t0
        taken = 1
        yield first
        if resume is not None:
            resume(used_s)
    yield from best_first(itertools.islice(search, max(limit - taken, 0)))


def _offer(guided, limit: int, goal: _Goal):
    """Up to ``limit`` plans from the bound-guided generator that the goal accepts, until it pauses."""
    offered = 0
    for candidate in guided:
        if candidate is None or offered >= limit or goal.over():
            return
        if goal.accepts(candidate):
            offered += 1
            yield candidate


def probe_allowance(left_s: float, above_steps: int, strategy: StrategyOptions, time_limit_s: float):
    """(seconds for all the probes, seconds for the first probe at each E, seconds for the other
    probes in all) when ``left_s`` seconds are left before the final solve's share and the start is
    ``above_steps`` above the bound on eta (:func:`probe_for_shorter`)."""
    allowed = min(strategy.assignment_probes_budget_s, 0.5 * left_s)
    others_s = allowed
    if strategy.probes_until_final:
        return left_s, left_s, others_s
    first_s = min(strategy.first_probe_time_s, allowed)  # the least mission's assignment at each E
    if above_steps >= strategy.wide_gap_steps:
        first_s = max(first_s, min(strategy.wide_gap_probe_share * time_limit_s, left_s))
        allowed = max(allowed, first_s)
    return allowed, first_s, others_s


def probe_for_shorter(built, budget: Budget, reserve: float, strategy: StrategyOptions, options: SolveOptions):
    """The assignment probes after a start (planner.strategy.probes), from the model's bound on eta up
    to the start's eta (loaded in the model). With ``probes_until_final`` they have all that
    ``budget`` has left before ``reserve`` (the final solve's share), and the first probe at each E
    may take all of it (the others at each E, proofs one assignment at a time, share half of it, at
    most ``assignment_probes_budget_s``, as before); else half of it, the first probe at each E
    ``first_probe_time_s``, and where the start is ``wide_gap_steps`` or more above the bound up to
    ``wide_gap_probe_share`` of the time limit (:func:`probe_allowance`). A plan a probe finds is settled (smoothed and completed) within what is left before half
    of ``reserve``. Returns (outcomes, the objective of that plan, or None)."""
    m = built.model
    eta = int(round(m.tasks__eta.value))
    above = eta - max(int(m.tasks__eta.lb), assignment_bounds(built.data).least_eta_steps)
    allowed, first_s, others_s = probe_allowance(budget.allow(budget.left(), reserve_s=reserve), above, strategy,
                                                 options.time_limit_s)
    outcomes = probe_missions(built, eta, allowed, strategy.assignment_probe_time_s, say=budget.say,
                              first_probe_s=first_s, terrain_free=strategy.terrain_free_probes,
                              others_time_s=others_s, proofs_on_session=strategy.proofs_on_session)
    if outcomes and outcomes[-1].outcome == "plan":
        return outcomes, settle_probe_plan(built, budget, SETTLE_RESERVE_SHARE * reserve, strategy, options)
    return outcomes, None


def solve_with_strategy(data: PlannerData, options: SolveOptions, strategy: StrategyOptions = StrategyOptions(),
                        built=None, started_at: float | None = None) -> StrategyResult:
    """Solve ``data``'s model within ``options.time_limit_s`` in all, counted from ``started_at``
    (now(); now by default): the build where it is done here, the mission bound, the
    starts and their completions, the probes and the final solve. At the limit the best plan found so
    far comes back (status feasible, with its bound), or status no_plan. With
    ``options.deterministic`` the seconds are work seconds (planner.model.clock)."""
    with deterministic_clock(options.deterministic, options.time_limit_s):
        return _solve_with_strategy(data, options, strategy, built, started_at)


@dataclass
class _Incumbent:
    """The best plan before the final solve: its objective and mission, when the first came, which
    phase found it, every better plan's (seconds, objective), and how many starts were tried."""

    objective: float | None = None
    mission_steps: int | None = None
    values: list | None = None        # snapshot of the model's values (the best completed start)
    first_s: float | None = None
    found_by: str | None = None
    events: list = field(default_factory=list)
    tried: int = 0

    @property
    def exists(self) -> bool:
        return self.objective is not None

    def improved(self, objective: float, seconds: float, by: str) -> None:
        self.objective, self.found_by = objective, by
        self.events.append((seconds, objective))

    def completed(self, objective: float, seconds: float, mission_steps: int) -> None:
        """A completed start that beats the best so far, ``seconds`` into the solve."""
        self.first_s = seconds if self.first_s is None else self.first_s
        self.improved(objective, seconds, "start")
        self.mission_steps = mission_steps


def _solve_with_strategy(data, options, strategy, built, started_at) -> StrategyResult:
    budget = Budget(options.time_limit_s, started_at, progress=options.progress)
    with Heartbeat(budget):  # a line at least every budget.every_s wall seconds
        return _phases(data, options, strategy, built, budget)


def _phases(data, options, strategy, built, budget: Budget) -> StrategyResult:
    s = data.scenario
    budget.say(f"{s.name}: {len(s.vehicles)} UAVs, {len(s.tasks)} tasks, N = {data.n}; "
               f"time limit {options.time_limit_s:g} s")
    in_corridors = built is None and corridor_applies(data, options.time_limit_s, strategy)
    if in_corridors:
        budget.say("the full model is too large to build in the time limit: each start in its corridor")
    elif built is None:
        with budget.phase("build"):
            built = build_model(data)
        budget.say(f"model built ({built.build_s:.1f} s)")
    with budget.phase("bound"):
        ranking = assignment_bounds(data)
        floor = objective_floor(data, ranking.least_eta_steps, seconds=min(SEARCH_S, 0.05 * options.time_limit_s))
    budget.bound = f"J >= {floor:.2f}"
    budget.say(f"mission bound {ranking.least_eta_steps} steps over "
               f"{len(ranking) if ranking.exhaustive else 'too many to list'} assignments; J >= {floor:.2f}")
    if in_corridors:
        from planner.strategy.long_missions import solve_in_corridors  # it builds on this module's starts
        return solve_in_corridors(data, options, strategy, budget, ranking.least_eta_steps)
    reserve = strategy.final_share * options.time_limit_s
    quiet = replace(options, progress_every_s=max(options.progress_every_s, budget.every_s))
    with budget.phase("starts"):
        best = _start_phase(data, built, strategy, options, budget, reserve, quiet, ranking.least_eta_steps)
    probes, eta_fixed = [], None
    _show_best(budget, best, built)  # smoothing may have lowered it
    if best.exists and strategy.assignment_probes:
        with budget.phase("probes"):
            outcomes, shorter = probe_for_shorter(built, budget, reserve, strategy, quiet)
            probes += [(o.mission_steps, o.outcome, o.seconds) for o in outcomes]
            if shorter is not None:
                best.improved(shorter, budget.elapsed(), "probes")
                _show_best(budget, best, built)
    m = built.model
    eta_proven = best.exists and int(m.tasks__eta.lb) >= int(round(m.tasks__eta.value))
    if eta_proven and strategy.fix_proven_eta and not strategy.mission_probes:
        # plans with a longer mission cost at least gamma (eta + 1) (J_acc >= 0); fixing eta leaves
        # the acceleration cost, and the bound below accounts for the longer missions
        eta_fixed = int(round(m.tasks__eta.value))
    if best.exists and strategy.mission_probes:
        with budget.phase("probes"):
            eta_fixed = _horizon_probes(data, built, strategy, budget, reserve, best, probes)
    if eta_fixed is not None:
        m.tasks__eta.fix(eta_fixed)
    keep = 0.0 if best.exists else kept_for_finding(budget.left(), strategy.no_plan_share)  # to explain no plan
    with budget.phase("final"):
        result = _final_phase(data, built, strategy, options, budget, reserve, best, keep)
    if eta_fixed is not None:
        m.tasks__eta.unfix()
        result = _bounded_by_longer_missions(result, s.gamma_finish * (eta_fixed + 1), options.mip_gap)
    final_found = result.has_plan and (not best.exists or result.objective < best.objective - 1e-6)
    result = settle(result, data, built, budget, best.first_s, best.objective, best.events)
    if not result.has_plan and strategy.no_plan_share > 0:
        _explain(data, options, budget, result, best, keep)
    found_by = None if not result.has_plan else ("final" if final_found else best.found_by)
    budget.say(f"done: {result.status}" + (f", objective {result.objective:.2f}" if result.objective is not None else ""))
    return StrategyResult(result, best.first_s, best.objective, best.tried, built,
                          eta_fixed is not None or eta_proven, probes, dict(budget.phases), found_by)


def _show_best(budget: Budget, best: _Incumbent, built) -> None:
    """The best plan's line in the progress (the heartbeat's and the ticks' "best:"), from the plan now
    in the model (its mission) and its objective."""
    if best.exists:
        budget.best = f"objective {best.objective:.2f} ({int(round(built.model.tasks__eta.value))} steps)"


def _start_phase(data, built, strategy, options, budget, reserve, quiet, least_eta_steps) -> _Incumbent:
    """Complete the starts (:func:`_starts`), best kind first, until one lands near the bound or the
    goal's time is up; the best completed plan is left in the model (smoothed where it is near the
    bound: else the wide-gap probe's turn)."""
    m = built.model
    goal = _Goal(budget)
    best = _Incumbent()
    for candidate in _starts(data, strategy, budget, reserve, goal):
        if best.exists and budget.elapsed() > goal.until_s:
            break
        best.tried += 1
        limit = budget.allow(strategy.completion_time_limit_s, reserve_s=reserve)
        if limit < 1.0:
            break
        budget.say(f"start: completing plan {best.tried} ({candidate.mission_steps} steps)")
        done = completed_better(built, candidate, limit, quiet, budget, best)
        if done is None:
            continue
        best.values = snapshot(m)
        goal.shorter_than = candidate.mission_steps
        wide = candidate.mission_steps - least_eta_steps >= strategy.wide_gap_steps
        share = strategy.wide_gap_improve_share if wide and strategy.wide_gap_improve_share is not None \
            else strategy.improve_share
        goal.until_s = share * options.time_limit_s
        budget.best = f"objective {done.objective:.2f} ({candidate.mission_steps} steps)"
        budget.say(f"start: plan {best.tried} completed, {budget.best}")
        if candidate.mission_steps - least_eta_steps <= strategy.improve_above_bound_steps:
            break  # near the bound: the final solve settles the rest
        if not goal.over():
            budget.say(f"start: looking for a shorter mission until {goal.until_s:.0f} s")
    if not best.exists:
        budget.say(f"start: none of {best.tried} plans completed; HiGHS from scratch")
        return best
    for var, value in best.values:  # the best completed plan, whatever came after it
        if not var.fixed:
            var.set_value(value, skip_validation=True)
    if best.mission_steps - least_eta_steps < strategy.wide_gap_steps:  # else the wide-gap probe's turn
        before = best.objective
        best.objective = smoothed(built, best.objective, budget, reserve, strategy, quiet, best.events)
        best.found_by = "smoothing" if best.objective < before else best.found_by
    return best


def completed_better(built, candidate, limit_s: float, quiet: SolveOptions, budget: Budget, best: _Incumbent):
    """HiGHS completes ``candidate`` on ``built`` within ``limit_s``; where that beats ``best``, it is
    recorded there (its first plan's time, the improvement, the mission) and the result returned,
    else None."""
    done = complete_candidate(built, candidate, limit_s,
                              replace(quiet, progress_label="completion", clock_offset_s=budget.elapsed()))
    if not done.has_plan or (best.exists and done.objective >= best.objective):
        return None
    best.completed(done.objective, budget.elapsed(), candidate.mission_steps)
    return done


def _horizon_probes(data, built, strategy, budget, reserve, best: _Incumbent, probes: list) -> int | None:
    """The horizon-cut probes (``mission_probes``): N = eta - 1 solved for feasibility, each plan found
    completed as the new start; returns eta where a probe proved the shorter horizon infeasible."""
    m = built.model
    eta = int(round(m.tasks__eta.value))
    while eta > 1:
        allowed = min(strategy.probe_time_limit_s, 0.5 * budget.allow(budget.left(), reserve_s=reserve))
        if allowed < 2.0:
            break
        tp = now()
        outcome, pos = probe_mission(data, eta - 1, allowed)
        probes.append((eta - 1, outcome, now() - tp))
        budget.say(f"probe: horizon {eta - 1} steps -> {outcome} ({now() - tp:.1f} s)")
        if outcome == "infeasible":
            return eta
        if outcome != "plan":
            break
        done = complete_candidate(built, Candidate(pos, [], eta - 1, ()), budget.allow(strategy.completion_time_limit_s))
        if not done.has_plan:
            break
        best.improved(done.objective, budget.elapsed(), "probes")
        eta = int(round(m.tasks__eta.value))
    return None


#: seconds kept for the finding without a plan at least (within half of what is left): a relaxed model
#: of 10 000-16 000 binaries takes about 10 work s to build (generated four-004 had 6 s kept and no
#: relaxation tried)
NO_PLAN_FLOOR_S = 15.0


def kept_for_finding(left_s: float, share: float) -> float:
    """Seconds kept, of ``left_s`` when the final solve begins without a plan, for the finding:
    ``share`` of them, at least NO_PLAN_FLOOR_S where that is at most half of them; none where the
    share is 0."""
    if share <= 0 or left_s <= 0:
        return 0.0
    return max(share * left_s, min(NO_PLAN_FLOOR_S, 0.5 * left_s))


def _explain(data, options, budget, result: SolveResult, best: _Incumbent, kept_s: float) -> None:
    """A solve without a plan: what that means, within what is left of the budget (at least the
    ``kept_s`` kept for it, in deterministic mode; planner.strategy.no_plan), as ``result.finding``;
    a relaxation proved infeasible makes the status infeasible."""
    final_s = budget.phases.get("final", 0.0)
    attempted = (f"{best.tried} start(s) tried, none completed; HiGHS on the whole model found no plan in "
                 f"{final_s:.0f} s" if result.status != INFEASIBLE else f"{best.tried} start(s) tried")
    with budget.phase("no-plan"):
        finding = explain_no_plan(data, result.status, budget, options, attempted, floor_s=kept_s)
    result.finding = finding.as_dict()
    if finding.verdict == "infeasible" and result.status != INFEASIBLE:
        result.status, result.message = INFEASIBLE, f"proved infeasible by {finding.proved_by}"
    result.solve_s = budget.elapsed()


def _final_phase(data, built, strategy, options, budget, reserve, best: _Incumbent, keep_s: float = 0.0) -> SolveResult:
    """The full model for what is left of the budget but ``keep_s``, warm-started from the best plan,
    with the incumbent's reduction held where it applies."""
    final = options
    if data.tin.n_triangles > strategy.no_probing_above_triangles:  # HiGHS's probing: long, late to stop
        final = replace(final, highs_options={"presolve_rule_off": PROBING_RULE_BIT, **final.highs_options})
    reduction = None
    if strategy.incumbent_reduction and best.exists:
        reduction = incumbent_reduction(built, best.objective)
        if reduction is not None:
            budget.say(reduction.describe())
    return final_solve(built, final, budget, warm=best.exists, floor_s=reserve, reduction=reduction, keep_s=keep_s)


def _bounded_by_longer_missions(result: SolveResult, longer: float, mip_gap: float) -> SolveResult:
    """A solve with eta fixed, as a bound on the full problem: plans with a longer mission cost at
    least ``longer`` = gamma (eta + 1), so neither the bound nor the trace's bounds exceed it."""
    result.trace = [(t, inc, None if bnd is None else min(bnd, longer)) for t, inc, bnd in result.trace]
    if result.bound is not None:
        result.bound = min(result.bound, longer)
        result.gap = relative_gap(result.objective, result.bound)
        if result.status == OPTIMAL and result.gap is not None and result.gap > mip_gap:
            result.status = FEASIBLE
    return result
