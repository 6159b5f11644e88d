"""The default solve strategy: a constructed, communication-aware start completed by HiGHS with the
positions fixed, then the full model warm-started from it.

Each lever is a named option of :class:`StrategyOptions` and can be switched off to measure it;
``StrategyOptions.plain()`` is the straightforward cold solve.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, replace

from ..build import build_model
from ..data import PlannerData
from ..solve import FEASIBLE, SolveOptions, SolveResult, solve_model
from .construct import constructed_plans
from .probes import probe_missions
from .timed import bound_guided_plans, compress


@dataclass(frozen=True)
class StrategyOptions:
    """bound_guided_start : plans built on the mission bound's routes (planner.strategy.timed): each
        route timed with its least steps per leg, positions and acceleration cost from the trajectory
        LP, relays inserted where the data need them; tried first, least mission first
    bound_guided_time_s : time for building those plans
    constructed_start : build candidate plans (planner.strategy.construct), fix their positions and
        let HiGHS complete the binaries and flows; the first that completes is the MIP start
    compress_constructed : shorten a constructed plan step by step with the trajectory LP
        (planner.strategy.timed.compress) before it is completed
    compress_time_s : time for shortening each constructed plan
    candidates : how many plans of each kind to try, best first
    completion_time_limit_s : time for each completion solve
    assignment_probes : after the start, prove "no plan lands by step E" for E from the mission bound
        up, one task assignment at a time (planner.strategy.probes); each proof raises the model's
        bound on eta, a probe that finds a plan gives a shorter mission
    assignment_probe_time_s : time for each assignment probe
    assignment_probes_budget_s : time for all of them
    fix_proven_eta : once the start's eta equals the bound on eta, solve with eta fixed (the model's
        bound then covers the acceleration cost only; gamma (eta + 1) bounds the longer missions).
        Off: seconds to the 1 % gap went 44.9 -> 71.4 (S0), 73.3 -> 49.4 (S1), 34.7 -> 47.1 (S2)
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
    bound_guided_time_s: float = 10.0
    constructed_start: bool = True
    compress_constructed: bool = True
    compress_time_s: float = 5.0
    candidates: int = 4
    completion_time_limit_s: float = 15.0
    assignment_probes: bool = True
    assignment_probe_time_s: float = 10.0
    assignment_probes_budget_s: float = 40.0
    fix_proven_eta: bool = False
    mission_probes: bool = False
    probe_time_limit_s: float = 30.0

    @classmethod
    def plain(cls) -> "StrategyOptions":
        return cls(bound_guided_start=False, constructed_start=False, compress_constructed=False,
                   assignment_probes=False, fix_proven_eta=False, mission_probes=False)


@dataclass
class StrategyResult:
    solve: SolveResult
    start_s: float | None          # seconds to the completed constructed plan (None if none)
    start_objective: float | None
    candidates_tried: int
    built: object
    mission_proven: bool = False   # the start's mission time eta is proven optimal (bound or probes)
    probes: list = None            # (horizon steps, outcome, seconds)


def complete_candidate(built, candidate, time_limit_s: float) -> SolveResult:
    """Fix the candidate's positions and let HiGHS find the rest (binaries, flows); unfixes after."""
    m = built.model
    fixed = []
    for p in built.data.vehicles:
        for i in range(1, built.data.n + 1):
            for d in range(3):
                var = m.vehicle__pos[p, i, d]
                lo, hi = var.bounds
                value = float(min(max(candidate.positions[p, i, d], lo), hi))
                var.fix(value)
                fixed.append(var)
    try:
        return solve_model(m, SolveOptions(time_limit_s=time_limit_s, mip_gap=1.0, progress=False,
                                           highs_options={"mip_max_improving_sols": 1}))
    finally:
        for var in fixed:
            var.unfix()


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


def solve_with_strategy(data: PlannerData, options: SolveOptions, strategy: StrategyOptions = StrategyOptions(),
                        built=None) -> StrategyResult:
    """Solve ``data``'s model within ``options.time_limit_s`` in all (construction included)."""
    t0 = time.perf_counter()
    built = built or build_model(data)
    start = None
    start_s = start_objective = None
    tried = 0

    def starts():
        if strategy.bound_guided_start:
            yield from itertools.islice(bound_guided_plans(data, time_budget_s=strategy.bound_guided_time_s),
                                        strategy.candidates)
        if strategy.constructed_start:
            for candidate in constructed_plans(data, strategy.candidates):
                if strategy.compress_constructed:
                    shorter = compress(data, candidate, strategy.compress_time_s)
                    if shorter is not None:
                        yield shorter
                yield candidate

    for candidate in starts():
        tried += 1
        left = options.time_limit_s - (time.perf_counter() - t0)
        if left <= 1.0:
            break
        done = complete_candidate(built, candidate, min(strategy.completion_time_limit_s, left))
        if done.has_plan:
            start = "model"
            start_s = time.perf_counter() - t0
            start_objective = done.objective
            if options.progress:
                print(f"  start: plan {tried} completed in {start_s:.1f} s, objective "
                      f"{done.objective:.2f} ({candidate.mission_steps} steps)", flush=True)
            break
    probes = []
    proven = False
    eta_proven = False  # by the mission bound or the assignment probes: the model's bound on eta
    if strategy.assignment_probes and start is not None:
        eta = int(round(built.model.tasks__eta.value))
        left = options.time_limit_s - (time.perf_counter() - t0)
        outcomes = probe_missions(built, eta, min(strategy.assignment_probes_budget_s, 0.5 * left),
                                  strategy.assignment_probe_time_s, options.progress)
        probes += [(o.mission_steps, o.outcome, o.seconds) for o in outcomes]
        if outcomes and outcomes[-1].outcome == "plan":
            start_objective = float(built.model.objective.expr())
    if start is not None:
        eta_proven = int(built.model.tasks__eta.lb) >= int(round(built.model.tasks__eta.value))
        if eta_proven and strategy.fix_proven_eta and not strategy.mission_probes:
            # plans with a longer mission cost at least gamma (eta + 1) (J_acc >= 0); fixing eta leaves
            # the acceleration cost, and the bound below accounts for the longer missions
            eta = int(round(built.model.tasks__eta.value))
            built.model.tasks__eta.fix(eta)
            proven = True
    if strategy.mission_probes and start is not None:
        from .construct import Candidate

        eta = int(round(built.model.tasks__eta.value))
        while eta > 1:
            left = options.time_limit_s - (time.perf_counter() - t0)
            budget = min(strategy.probe_time_limit_s, 0.5 * left)
            if budget < 2.0:
                break
            tp = time.perf_counter()
            outcome, pos = probe_mission(data, eta - 1, budget)
            probes.append((eta - 1, outcome, time.perf_counter() - tp))
            if options.progress:
                print(f"  probe: horizon {eta - 1} steps -> {outcome} ({time.perf_counter() - tp:.1f} s)", flush=True)
            if outcome == "infeasible":
                proven = True
                break
            if outcome != "plan":
                break
            done = complete_candidate(built, Candidate(pos, [], eta - 1, ()), strategy.completion_time_limit_s)
            if not done.has_plan:
                break
            start_objective = done.objective
            eta = int(round(built.model.tasks__eta.value))
        if proven:
            built.model.tasks__eta.fix(eta)
    left = max(options.time_limit_s - (time.perf_counter() - t0), 1.0)
    result = solve_model(built.model, replace(options, time_limit_s=left), start=start)
    if proven:
        built.model.tasks__eta.unfix()
        # plans with a longer mission cost at least gamma (eta + 1): a valid bound for the full problem
        from ..solve import OPTIMAL, relative_gap

        longer = data.scenario.gamma_finish * (eta + 1)
        result.trace = [(t, inc, None if bnd is None else min(bnd, longer)) for t, inc, bnd in result.trace]
        if result.bound is not None:
            result.bound = min(result.bound, longer)
            result.gap = relative_gap(result.objective, result.bound)
            if result.status == OPTIMAL and result.gap is not None and result.gap > options.mip_gap:
                result.status = FEASIBLE
    offset = time.perf_counter() - t0 - result.solve_s
    result.solve_s += offset
    result.trace = [(t + offset, inc, bnd) for t, inc, bnd in result.trace]
    if start_s is not None:
        result.first_plan_s = start_s if result.first_plan_s is None else min(start_s, result.first_plan_s + offset)
        result.trace.insert(0, (start_s, start_objective, None))
    elif result.first_plan_s is not None:
        result.first_plan_s += offset
    return StrategyResult(result, start_s, start_objective, tried, built, proven or eta_proven, probes)
