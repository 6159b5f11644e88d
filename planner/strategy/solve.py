"""The default solve strategy: a constructed, communication-aware start completed by HiGHS with the
positions fixed, then the full model warm-started from it.

Each lever is a named option of :class:`StrategyOptions` and can be switched off to measure it;
``StrategyOptions.plain()`` is the straightforward cold solve.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

from ..build import build_model
from ..data import PlannerData
from ..solve import FEASIBLE, SolveOptions, SolveResult, solve_model
from .construct import constructed_plans


@dataclass(frozen=True)
class StrategyOptions:
    """constructed_start : build candidate plans (planner.strategy.construct), fix their positions and
        let HiGHS complete the binaries and flows; the first that completes is the MIP start
    candidates : how many constructed plans to try, best first
    completion_time_limit_s : time for each completion solve
    mission_probes : after the start, solve the model with the horizon N = eta - 1 for feasibility: a
        plan found there is a shorter mission (completed as the new start), a proof of infeasibility
        makes eta optimal; then the full model is solved with eta fixed (acceleration cost only left)
    probe_time_limit_s : time for each probe

    Measured on the paper's Scenario 0 (benchmarks/milp.py): the constructed start completes in ~2 s;
    the probe at eta - 1 found neither a plan nor a proof in 30 s, so probes are off by default.
    """

    constructed_start: bool = True
    candidates: int = 4
    completion_time_limit_s: float = 15.0
    mission_probes: bool = False
    probe_time_limit_s: float = 30.0

    @classmethod
    def plain(cls) -> "StrategyOptions":
        return cls(constructed_start=False, mission_probes=False)


@dataclass
class StrategyResult:
    solve: SolveResult
    start_s: float | None          # seconds to the completed constructed plan (None if none)
    start_objective: float | None
    candidates_tried: int
    built: object
    mission_proven: bool = False   # the mission time eta is proven optimal by a probe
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
    if strategy.constructed_start:
        for candidate in constructed_plans(data, strategy.candidates):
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
                    print(f"  start: constructed plan {tried} completed in {start_s:.1f} s, objective "
                          f"{done.objective:.2f} ({candidate.mission_steps} steps)", flush=True)
                break
    probes = []
    proven = False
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
    return StrategyResult(result, start_s, start_objective, tried, built, proven, probes)
