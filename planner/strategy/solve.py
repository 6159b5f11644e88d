"""The default solve strategy: a constructed, communication-aware start completed by HiGHS with the
positions fixed, then the full model warm-started from it, every phase inside one time budget.

Each lever is a named option of :class:`StrategyOptions` and can be switched off to measure it;
``StrategyOptions.plain()`` is the straightforward cold solve.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field, replace

import pyomo.environ as pyo

from ..clock import clock, deterministic_clock, now
from ..build import build_model
from ..constraints.acceleration import raise_turn_bound
from ..data import PlannerData
from ..acceleration_bound import SEARCH_S, objective_lower_bound
from ..mission_bound import assignment_bounds, bounds_hold
from ..solve import FEASIBLE, NO_PLAN, OPTIMAL, SolveOptions, SolveResult, relative_gap, solve_model
from .budget import Budget
from .candidate import Candidate, candidate_from_values
from .compress import compress
from .polish import DESCENT_S, descended, polish, retimed, unlinked
from .construct import best_first, constructed_search
from .bound_guided import bound_guided_plans
from .probes import probe_missions
from .reduction import Reduction, holding_eta, incumbent_reduction


#: HiGHS's presolve rule "probing" (kPresolveRuleProbing = 15) as a presolve_rule_off bit
PROBING_RULE_BIT = 1 << 15


@dataclass(frozen=True)
class StrategyOptions:
    """bound_guided_start : plans built on the mission bound's routes (planner.strategy.bound_guided):
        each route timed with its least steps per leg, positions and acceleration cost from the
        trajectory LP, the data's way home from planner.strategy.link_search; tried first, least mission first
    bound_guided_time_s : time for building those plans
    bound_guided_first_s : of which first, before the simulated plans where it has none
    constructed_start : simulated plans (planner.strategy.construct), their positions fixed and HiGHS
        completing the binaries and flows; the first that completes is the MIP start
    constructed_time_s : time for simulating them
    compress_constructed : shorten a constructed plan step by step with the trajectory LP
        (planner.strategy.compress) before it is completed
    compress_time_s : time for shortening each constructed plan
    candidates : how many plans of each kind to try, best first
    completion_time_limit_s : time for each completion solve
    final_share : the share of the time limit kept for the final solve of the full model: the
        starts, completions and probes stop when only that is left
    no_probing_above_triangles : the final solve switches HiGHS's presolve probing off (presolve_rule_off
        2^15) over a TIN of more triangles: it probes every terrain binary (vehicles x steps x triangles)
        and notices its time limit late. Measured (120 s): ridge-valley, 127 triangles, presolve > 50 s
        with probing, 0.4 s without; paper-s0, 31 triangles, 1 % gap after 43 s with it, 51 s without
    improve_share, improve_above_bound_steps : after the first completed start, shorter plans are
        still built and completed until this share of the time limit, unless the start's mission is
        within ``improve_above_bound_steps`` of the mission bound
    assignment_probes : after the start, prove "no plan lands by step E" for E from the mission bound
        up, one task assignment at a time (planner.strategy.probes); each proof raises the model's
        bound on eta, a probe that finds a plan gives a shorter mission
    assignment_probe_time_s : time for each assignment probe
    assignment_probes_budget_s : time for all of them
    wide_gap_steps, wide_gap_probe_share : where the best start's mission is at least
        ``wide_gap_steps`` above the model's bound on eta, the first probe (the least mission's
        assignment at the bound, for a plan there) gets up to this share of the time limit, within
        what is left before the final solve's share. Measured (120 s, 1 thread): three-uav from a
        27-step start to a 24-step plan (the bound), mixed-fleet from 26 to 21 steps
    fix_proven_eta : once the start's eta equals the bound on eta, solve with eta fixed (the model's
        bound then covers the acceleration cost only; gamma (eta + 1) bounds the longer missions).
        Off: seconds to the 1 % gap went 44.9 -> 71.4 (S0), 73.3 -> 49.4 (S1), 34.7 -> 47.1 (S2)
    incumbent_reduction : the final solve holds fixed what no plan cheaper than the incumbent can use
        (planner.strategy.reduction): eta's upper bound, the assignments and visit windows of the
        missions short enough
    mission_probes : after the start, solve the model with the horizon N = eta - 1 for feasibility: a
        plan found there is a shorter mission (completed as the new start), a proof of infeasibility
        makes eta optimal; then the full model is solved with eta fixed (acceleration cost only left)
    probe_time_limit_s : time for each probe

    Measured on the paper's scenarios (benchmarks/milp.py, 120 s, 1 thread): the bound-guided start
    gives checked plans in 1.0-2.8 s with the optimal mission (25, 26, 25 steps: the mission bound,
    and for Scenario 1 the bound raised by the probes, which prove 25 steps infeasible in ~2 s); the
    1 % gap follows in 35-75 s. The horizon-cut probe (mission_probes) found neither a plan nor a proof
    in 30 s, so it is off.
    """

    bound_guided_start: bool = True
    bound_guided_time_s: float = 15.0
    bound_guided_first_s: float = 6.0
    constructed_start: bool = True
    constructed_time_s: float = 20.0
    compress_constructed: bool = True
    compress_time_s: float = 5.0
    candidates: int = 4
    completion_time_limit_s: float = 15.0
    final_share: float = 0.2
    no_probing_above_triangles: int = 64
    improve_share: float = 0.35
    improve_above_bound_steps: int = 1
    assignment_probes: bool = True
    assignment_probe_time_s: float = 5.0
    assignment_probes_budget_s: float = 40.0
    wide_gap_steps: int = 2
    wide_gap_probe_share: float = 0.5
    fix_proven_eta: bool = False
    incumbent_reduction: bool = True
    mission_probes: bool = False
    probe_time_limit_s: float = 30.0

    @classmethod
    def plain(cls) -> "StrategyOptions":
        return cls(bound_guided_start=False, constructed_start=False, compress_constructed=False,
                   assignment_probes=False, fix_proven_eta=False, incumbent_reduction=False, mission_probes=False)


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


def complete_candidate(built, candidate, time_limit_s: float, options: SolveOptions | None = None,
                       free=frozenset()) -> SolveResult:
    """Hold the candidate's positions, except at the (vehicle, step) pairs in ``free``, and let HiGHS
    find the rest (binaries, flows), on the model's HiGHS session (translated once); the values are
    loaded into the model where a plan is found. ``options`` gives the progress settings (quiet by
    default)."""
    m = built.model
    hold = []
    for p in built.data.vehicles:
        for i in range(1, built.data.n + 1):
            if (p, i) in free:
                continue
            for d in range(3):
                var = m.vehicle__pos[p, i, d]
                lo, hi = var.bounds
                hold.append((var, float(min(max(candidate.positions[p, i, d], lo), hi))))
    base = options or SolveOptions(progress=False)
    return built.session().solve(replace(base, time_limit_s=time_limit_s, mip_gap=1.0,
                                         highs_options={**base.highs_options, "mip_max_improving_sols": 1}),
                                 hold=hold, sync=[m.tasks__eta])


def probe_mission(data: PlannerData, steps: int, time_limit_s: float):
    """Feasibility of the scenario with the horizon cut to ``steps``: ("infeasible", None),
    ("plan", positions (vehicles, N + 1, 3) padded with the landed positions) or ("unknown", None)."""
    import numpy as np

    scenario = data.scenario.model_copy(update={"horizon_s": steps * data.scenario.dt_s})
    r_con = None if data.r_con_m is None else data.r_con_m[:, :, : steps + 1]
    probe = PlannerData(scenario, data.tin, r_con_m=r_con, options=data.options)
    try:
        built = build_model(probe)
    except ValueError:
        return "infeasible", None  # the landing site is out of reach within the cut horizon
    result = solve_model(built.model, SolveOptions(time_limit_s=time_limit_s, mip_gap=1.0, progress=False,
                                                   highs_options={"mip_max_improving_sols": 1}))
    if result.status == "infeasible":
        return "infeasible", None
    if not result.has_plan:
        return "unknown", None
    m = built.model
    pos = np.empty((len(data.vehicles), data.n + 1, 3))
    for p in data.vehicles:
        for i in range(data.n + 1):
            k = min(i, steps)
            pos[p, i] = [m.vehicle__pos[p, k, d].value for d in range(3)]
    return "plan", pos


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
        sub = budget.sub(goal.allow(first_s, reserve_s))
        guided = bound_guided_plans(data, budget=sub, goal=goal, planned_s=strategy.bound_guided_time_s)
        yield from _offer(guided, strategy.candidates, goal)
        if goal.until_s is not None:  # it gave a plan: it goes on for shorter ones
            if not goal.over():
                sub.extend(goal.allow(float("inf"), reserve_s))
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
        sub.extend(goal.allow(rest_s, reserve_s))
        yield from _offer(guided, strategy.candidates, goal)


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


def probe_for_shorter(built, budget: Budget, reserve: float, strategy: StrategyOptions, options: SolveOptions):
    """The assignment probes after a start (planner.strategy.probes), from the model's bound on eta up
    to the start's eta (loaded in the model), within half of what ``budget`` has left before
    ``reserve``; where the start is ``wide_gap_steps`` or more above the bound, the first probe gets up
    to ``wide_gap_probe_share`` of the time limit. Returns (outcomes, the objective of a shorter plan
    the probes left in the model, smoothed and completed, or None)."""
    m = built.model
    eta = int(round(m.tasks__eta.value))
    left = budget.allow(budget.left(), reserve_s=reserve)
    allowed = min(strategy.assignment_probes_budget_s, 0.5 * left)
    first_s = None
    if eta - max(int(m.tasks__eta.lb), assignment_bounds(built.data).least_eta_steps) >= strategy.wide_gap_steps:
        first_s = min(strategy.wide_gap_probe_share * options.time_limit_s, left)
        allowed = max(allowed, first_s)
    outcomes = probe_missions(built, eta, allowed, strategy.assignment_probe_time_s, say=budget.say,
                              first_probe_s=first_s)
    if outcomes and outcomes[-1].outcome == "plan":
        return outcomes, _settle_probe_plan(built, budget, reserve, strategy, options)
    return outcomes, None


def _settle_probe_plan(built, budget: Budget, reserve: float, strategy: StrategyOptions, options: SolveOptions) -> float:
    """The objective of the plan a probe left in the model, made smoother first: a probe minimises eta
    alone, so its positions are re-planned by the trajectory LP for the same timing and links
    (planner.strategy.polish) and completed by HiGHS with them held under the model's own objective;
    where that finds nothing, the probe's plan itself is completed so (its acceleration slacks need
    not be tight), and where that fails too its values stay."""
    m = built.model
    snapshot = _snapshot(m)
    values = {var.name: value for var, value in snapshot}
    for candidate in (polish(built.data, values), candidate_from_values(built.data, values)):
        limit = budget.allow(strategy.completion_time_limit_s, reserve_s=reserve)
        if candidate is None or limit < 1.0:
            continue
        done = complete_candidate(built, candidate, limit, replace(options, progress_label="completion",
                                                                   clock_offset_s=budget.elapsed()))
        if done.has_plan:
            budget.say(f"probes: the probe's plan completed, objective {done.objective:.2f}")
            return smoothed(built, done.objective, budget, reserve, strategy, options)
    for var, value in snapshot:
        if not var.fixed:
            var.set_value(value, skip_validation=True)
    return float(m.objective.expr())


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
    best = (objective, _snapshot(m))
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
                best = (done.objective, _snapshot(m))
                if events is not None:
                    events.append((budget.elapsed(), done.objective))
    finally:  # the best plan back in the model, whatever a later attempt left there
        for var, value in best[1]:
            if not var.fixed:
                var.set_value(value, skip_validation=True)
    return best[0]


def _snapshot(model) -> list:
    """Every variable with its value, to put a completed plan back after later attempts."""
    return [(v, v.value) for v in model.component_data_objects(pyo.Var)]


def final_solve(built, options: SolveOptions, budget: Budget, start: str | None, floor_s: float = 0.0,
                reduction: Reduction | None = None) -> SolveResult:
    """The final phase: the full model on the HiGHS session the completions translated (eta's bound
    synced: probes raise it), warm-started from the plan loaded in the model where ``start`` is
    "model", for what is left of ``budget``; with the incumbent's ``reduction`` held (its binaries and
    eta's upper bound, planner.strategy.reduction). In deterministic mode it gets ``floor_s`` work seconds
    at least: there HiGHS cannot stop an earlier run inside its root node (planner.clock), and a run
    that overran must not take the final solve's share."""
    if built.data.options.turn_bound_cut and budget.left() > 2.0:  # probes raised eta's bound: the cut too
        raised = raise_turn_bound(built.model, built.data, seconds=min(1.0, 0.1 * budget.left()))
        if raised is not None:
            built.session().add(raised)
            budget.say(f"the turns' cut raised for eta >= {int(built.model.tasks__eta.lb)}")
    left = budget.left()
    if clock().deterministic:
        left = max(left, floor_s)
    budget.say(f"final solve of the full model ({left:.0f} s left)")
    if left < 0.5:
        return SolveResult(NO_PLAN, None, None, None, 0.0, None, [], "no time left for the final solve")
    final = replace(options, time_limit_s=left, clock_offset_s=budget.elapsed())
    if reduction is None:
        return built.session().solve(final, sync=[built.model.tasks__eta], start=start)
    with holding_eta(built.model, reduction):
        return built.session().solve(final, hold=reduction.hold, sync=[built.model.tasks__eta], start=start)


#: wall seconds the turns' bound may take where probes raised eta's bound after the bound phase
RAISED_FLOOR_S = 1.0


def objective_floor(data: PlannerData, least_eta_steps: float, seconds: float = RAISED_FLOOR_S) -> float:
    """A valid lower bound on J where eta >= ``least_eta_steps`` holds: gamma times it, raised by the
    turns' bound where the formulation has it (planner.acceleration_bound; computed once per data and
    least eta, within about ``seconds`` where not computed yet)."""
    least = float(least_eta_steps)
    floor = data.scenario.gamma_finish * least
    if data.options.turn_bound_cut and bounds_hold(data):
        floor = max(floor, objective_lower_bound(data, int(math.ceil(least - 1e-9)), seconds).objective)
    return floor


def settle(result: SolveResult, data: PlannerData, built, budget: Budget, start_s: float | None,
           start_objective: float | None, events=None) -> SolveResult:
    """The final solve's result as the whole solve's: the bound at least that of the turns every plan
    makes (planner.acceleration_bound, for missions no shorter than eta's valid lower bound) and gamma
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


def solve_with_strategy(data: PlannerData, options: SolveOptions, strategy: StrategyOptions = StrategyOptions(),
                        built=None, started_at: float | None = None) -> StrategyResult:
    """Solve ``data``'s model within ``options.time_limit_s`` in all, counted from ``started_at``
    (now(); now by default): the build where it is done here, the mission bound, the
    starts and their completions, the probes and the final solve. At the limit the best plan found so
    far comes back (status feasible, with its bound), or status no_plan. With
    ``options.deterministic`` the seconds are work seconds (planner.clock)."""
    with deterministic_clock(options.deterministic):
        return _solve_with_strategy(data, options, strategy, built, started_at)


def _solve_with_strategy(data, options, strategy, built, started_at) -> StrategyResult:
    budget = Budget(options.time_limit_s, started_at, progress=options.progress)
    s = data.scenario
    budget.say(f"{s.name}: {len(s.vehicles)} UAVs, {len(s.tasks)} tasks, N = {data.n}; "
               f"time limit {options.time_limit_s:g} s")
    if built is None:
        with budget.phase("build"):
            built = build_model(data)
        budget.say(f"model built ({built.build_s:.1f} s)")
    with budget.phase("bound"):
        ranking = assignment_bounds(data)
        floor = objective_floor(data, ranking.least_eta_steps, seconds=min(SEARCH_S, 0.05 * options.time_limit_s))
    budget.say(f"mission bound {ranking.least_eta_steps} steps over "
               f"{len(ranking) if ranking.exhaustive else 'too many to list'} assignments; J >= {floor:.2f}")
    reserve = strategy.final_share * options.time_limit_s
    m = built.model
    quiet = replace(options, progress_every_s=max(options.progress_every_s, budget.every_s))
    start = None
    start_s = start_objective = None
    tried = 0
    goal = _Goal(budget)
    best = None  # (objective, mission steps, snapshot of the model's values)
    events = []  # (seconds, objective) of each better plan before the final solve
    with budget.phase("starts"):
        for candidate in _starts(data, strategy, budget, reserve, goal):
            if best is not None and budget.elapsed() > strategy.improve_share * options.time_limit_s:
                break
            tried += 1
            limit = budget.allow(strategy.completion_time_limit_s, reserve_s=reserve)
            if limit < 1.0:
                break
            budget.say(f"start: completing plan {tried} ({candidate.mission_steps} steps)")
            done = complete_candidate(built, candidate, limit,
                                      replace(quiet, progress_label="completion", clock_offset_s=budget.elapsed()))
            if done.has_plan and (best is None or done.objective < best[0]):
                start = "model"
                start_s = budget.elapsed() if start_s is None else start_s
                start_objective = done.objective
                events.append((budget.elapsed(), done.objective))
                best = (done.objective, candidate.mission_steps, _snapshot(m))
                goal.shorter_than = candidate.mission_steps
                goal.until_s = strategy.improve_share * options.time_limit_s
                budget.best = f"objective {done.objective:.2f} ({candidate.mission_steps} steps)"
                budget.say(f"start: plan {tried} completed, {budget.best}")
                if candidate.mission_steps - ranking.least_eta_steps <= strategy.improve_above_bound_steps:
                    break  # near the bound: the final solve settles the rest
                if not goal.over():
                    budget.say(f"start: looking for a shorter mission until {goal.until_s:.0f} s")
        if start is None:
            budget.say(f"start: none of {tried} plans completed; HiGHS from scratch")
        else:
            for var, value in best[2]:  # the best completed plan, whatever came after it
                if not var.fixed:
                    var.set_value(value, skip_validation=True)
            if best[1] - ranking.least_eta_steps < strategy.wide_gap_steps:  # else the wide-gap probe's turn
                start_objective = smoothed(built, start_objective, budget, reserve, strategy, quiet, events)
    probes = []
    proven = False
    if strategy.assignment_probes and start is not None:
        with budget.phase("probes"):
            outcomes, shorter = probe_for_shorter(built, budget, reserve, strategy, quiet)
            probes += [(o.mission_steps, o.outcome, o.seconds) for o in outcomes]
            if shorter is not None:
                start_objective = shorter
                events.append((budget.elapsed(), shorter))
    eta_proven = False  # by the mission bound or the assignment probes: the model's bound on eta
    if start is not None:
        eta_proven = int(m.tasks__eta.lb) >= int(round(m.tasks__eta.value))
        if eta_proven and strategy.fix_proven_eta and not strategy.mission_probes:
            # plans with a longer mission cost at least gamma (eta + 1) (J_acc >= 0); fixing eta leaves
            # the acceleration cost, and the bound below accounts for the longer missions
            eta = int(round(m.tasks__eta.value))
            m.tasks__eta.fix(eta)
            proven = True
    if strategy.mission_probes and start is not None:
        with budget.phase("probes"):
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
                    proven = True
                    break
                if outcome != "plan":
                    break
                done = complete_candidate(built, Candidate(pos, [], eta - 1, ()),
                                          budget.allow(strategy.completion_time_limit_s))
                if not done.has_plan:
                    break
                start_objective = done.objective
                events.append((budget.elapsed(), done.objective))
                eta = int(round(m.tasks__eta.value))
            if proven:
                m.tasks__eta.fix(eta)
    with budget.phase("final"):
        final = options
        if data.tin.n_triangles > strategy.no_probing_above_triangles:  # HiGHS's probing: long, late to stop
            final = replace(final, highs_options={"presolve_rule_off": PROBING_RULE_BIT, **final.highs_options})
        reduction = None
        if strategy.incumbent_reduction and start is not None:
            reduction = incumbent_reduction(built, start_objective)
            if reduction is not None:
                budget.say(reduction.describe())
        result = final_solve(built, final, budget, start, floor_s=reserve, reduction=reduction)
    if proven:
        m.tasks__eta.unfix()
        # plans with a longer mission cost at least gamma (eta + 1): a valid bound for the full problem
        longer = s.gamma_finish * (eta + 1)
        result.trace = [(t, inc, None if bnd is None else min(bnd, longer)) for t, inc, bnd in result.trace]
        if result.bound is not None:
            result.bound = min(result.bound, longer)
            result.gap = relative_gap(result.objective, result.bound)
            if result.status == OPTIMAL and result.gap is not None and result.gap > options.mip_gap:
                result.status = FEASIBLE
    result = settle(result, data, built, budget, start_s, start_objective, events)
    budget.say(f"done: {result.status}" + (f", objective {result.objective:.2f}" if result.objective is not None else ""))
    return StrategyResult(result, start_s, start_objective, tried, built, proven or eta_proven, probes,
                          dict(budget.phases))
