"""The strategy for missions whose full model is too large to build within the time limit
(planner.strategy.corridor): the starts completed each in its corridor's model, the best one
improved there for the rest of the limit, and the whole problem's bound beside it."""

from __future__ import annotations

from dataclasses import dataclass, replace

import pyomo.environ as pyo

from planner.model.build import build_model, check_buildable
from planner.model.clock import clock, deterministic_clock
from planner.model.data import PlannerData
from planner.model.highs import NO_PLAN, SolveOptions, SolveResult, apply_start
from planner.strategy import workers
from planner.strategy.budget import Budget
from planner.strategy.candidate import Candidate
from planner.strategy.completion import complete_candidate
from planner.strategy.corridor import (as_whole_problem, build_corridor, corridor_data, no_corridor_plan,
                                       translation_s)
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
    executor = workers.current()
    with budget.phase("starts"):
        if executor is None:
            best, best_built = _starts_in_order(data, strategy, budget, reserve, quiet, least_eta_steps)
        else:
            best, best_built = _starts_on_workers(data, strategy, budget, reserve, quiet, least_eta_steps, executor)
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


def _starts_in_order(data, strategy, budget, reserve, quiet, least_eta_steps):
    """Each start built and completed in its corridor here, one after the other: (the best, its model)."""
    goal, best, best_built = _Goal(budget), _Incumbent(), None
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
        if _took_in(best, candidate, done.objective, goal, strategy, budget, best.tried, least_eta_steps):
            break
    return best, best_built


def _took_in(best: _Incumbent, candidate, objective: float, goal: _Goal, strategy, budget, number: int,
             least_eta_steps: int) -> bool:
    """A completed start is the best so far (already recorded in ``best``): the goal now asks for
    shorter missions, for the improving share of the limit. Whether it is near enough to the bound
    to stop looking."""
    goal.shorter_than = candidate.mission_steps
    goal.until_s = strategy.improve_share * budget.time_limit_s
    budget.best = f"objective {objective:.2f} ({candidate.mission_steps} steps)"
    budget.say(f"start: plan {number} completed, {budget.best}")
    return candidate.mission_steps - least_eta_steps <= strategy.improve_above_bound_steps


@dataclass
class CorridorOutcome:
    """A start completed in its corridor by a worker (:func:`complete_in_corridor`)."""
    objective: float | None
    values: dict | None    # the completed plan's variable values by name (None without one)
    work_s: float          # seconds on the job's own clock: work seconds in deterministic mode


def complete_in_corridor(data: PlannerData, positions, least_eta_steps: int, cap_s: float,
                         completion_s: float, options: SolveOptions) -> CorridorOutcome:
    """The job a worker runs: the corridor's model around ``positions`` built and completed by HiGHS
    within ``completion_s`` plus its expected translation, at most ``cap_s``, on a clock of its own
    (work seconds where ``options.deterministic``). ``data`` comes without its derived results (they
    do not travel): the mission bound's cut is set from ``least_eta_steps``, not computed again."""
    with deterministic_clock(options.deterministic, cap_s) as job_clock:
        started = job_clock.now()
        built = build_model(corridor_data(replace(data, options=replace(data.options, mission_bound_cut=False)),
                                          positions))
        built.model.tasks__eta.setlb(least_eta_steps)  # the cut (planner.model.constraints.tasks)
        size = built.size()
        limit = min(cap_s - (job_clock.now() - started), completion_s + translation_s(size))
        candidate = Candidate(positions, [], 0, ())
        done = complete_candidate(built, candidate, max(limit, 0.0), options) if limit >= 1.0 else None
        values = None
        if done is not None and done.has_plan:
            values = {v.name: v.value for v in built.model.component_data_objects(pyo.Var) if v.value is not None}
        return CorridorOutcome(None if values is None else done.objective, values, job_clock.now() - started)


#: completions submitted and not yet taken in, in wall-clock mode, past which the main process waits
MAX_PENDING = 2


def _take_now(pending: list, deterministic: bool) -> bool:
    """Whether to take the oldest pending completion in now. Deterministic: once a later start is
    found (the same order on any workers). Wall clock: as soon as it is done, or where more than
    MAX_PENDING wait."""
    if deterministic:
        return len(pending) > 1
    return pending[0][2].done() or len(pending) > MAX_PENDING


def _starts_on_workers(data, strategy, budget, reserve, quiet, least_eta_steps, executor):
    """The starts pipelined (planner.strategy.workers, :class:`_Pipeline`): (the best, its model)."""
    return _Pipeline(data, strategy, budget, reserve, quiet, least_eta_steps, executor).run()


class _Pipeline:
    """Each start's completion submitted to the executor as soon as the start is found (unless one no
    shorter is pending), its result taken in as :func:`_take_now` says (in wall-clock mode also as
    soon as it is done, from the budget's ticks while the starts' search runs) or once the starts are
    over, its work then charged to the solve's clock. The best is then built here, with its plan's
    values."""

    def __init__(self, data, strategy, budget, reserve, quiet, least_eta_steps, executor):
        self.data, self.strategy, self.budget, self.reserve = data, strategy, budget, reserve
        self.least, self.executor = least_eta_steps, executor
        self.goal, self.best = _Goal(budget), _Incumbent()
        self.slim = PlannerData(data.scenario, data.tin, r_con_m=data.r_con_m, link_shadows=data.link_shadows,
                                options=data.options)  # what travels: no derived results
        self.job_options = replace(quiet, progress=False)
        self.pending: list = []  # (number, candidate, future)
        self.winner = None  # (candidate, values)
        self.near = False  # a plan near enough to the bound: no more starts
        self.deterministic = clock().deterministic

    def run(self):
        if not self.deterministic:
            self.budget.on_tick = self.take_in_done
        try:
            self.submit_starts()
        finally:
            self.budget.on_tick = None
        while self.pending and not self.near:
            self.take_in(*self.pending.pop(0))
        for _, _, future in self.pending:  # not taken in, on any number of workers
            future.cancel()
        if self.winner is None:
            return self.best, None
        candidate, values = self.winner
        self.budget.say("start: the best plan's corridor model built here, with its values")
        built = build_corridor(self.data, candidate)
        apply_start(built.model, values)
        return self.best, built

    def submit_starts(self) -> None:
        best, budget, strategy = self.best, self.budget, self.strategy
        for candidate in _starts(self.data, strategy, budget, self.reserve, self.goal):
            if self.near or (best.exists and budget.elapsed() > self.goal.until_s):
                return
            if budget.allow(strategy.completion_time_limit_s, reserve_s=self.reserve) < 1.0:
                return
            if any(c.mission_steps <= candidate.mission_steps for _, c, _ in self.pending):
                continue  # the goal will ask for shorter than that one's (as once it is taken in)
            best.tried += 1
            budget.say(f"start: plan {best.tried} ({candidate.mission_steps} steps): its corridor's completion "
                       "handed to a worker")
            cap = budget.allow(float("inf"), reserve_s=self.reserve)
            self.pending.append((best.tried, candidate, self.executor.submit(
                complete_in_corridor, self.slim, candidate.positions, self.least, cap,
                strategy.completion_time_limit_s, self.job_options)))
            while self.pending and not self.near and _take_now(self.pending, self.deterministic):
                self.take_in(*self.pending.pop(0))

    def take_in_done(self) -> None:
        """Wall clock: the results that are done, taken in while the starts' search runs."""
        while not self.near and self.pending and self.pending[0][2].done():
            self.take_in(*self.pending.pop(0))

    def take_in(self, number, candidate, future) -> None:
        best, budget = self.best, self.budget
        out = future.result()
        clock().charge(out.work_s, "corridor-job", None)  # nothing in wall-clock mode
        if out.objective is None or (best.exists and out.objective >= best.objective):
            budget.say(f"start: plan {number} not completed in its corridor" if out.objective is None else
                       f"start: plan {number} completed, objective {out.objective:.2f}: no better")
            return
        best.completed(out.objective, budget.elapsed(), candidate.mission_steps)
        self.winner = (candidate, out.values)
        self.near = _took_in(best, candidate, out.objective, self.goal, self.strategy, budget, number, self.least)
