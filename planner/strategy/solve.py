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
from ..solve import FEASIBLE, NO_PLAN, SolveOptions, SolveResult, solve_model
from .construct import constructed_plans


@dataclass(frozen=True)
class StrategyOptions:
    """constructed_start : build candidate plans (planner.strategy.construct), fix their positions and
        let HiGHS complete the binaries and flows; the first that completes is the MIP start
    candidates : how many constructed plans to try, best first
    completion_time_limit_s : time for each completion solve
    """

    constructed_start: bool = True
    candidates: int = 4
    completion_time_limit_s: float = 15.0

    @classmethod
    def plain(cls) -> "StrategyOptions":
        return cls(constructed_start=False)


@dataclass
class StrategyResult:
    solve: SolveResult
    start_s: float | None          # seconds to the completed constructed plan (None if none)
    start_objective: float | None
    candidates_tried: int
    built: object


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
    left = max(options.time_limit_s - (time.perf_counter() - t0), 1.0)
    result = solve_model(built.model, replace(options, time_limit_s=left), start=start)
    offset = time.perf_counter() - t0 - result.solve_s
    result.solve_s += offset
    result.trace = [(t + offset, inc, bnd) for t, inc, bnd in result.trace]
    if start_s is not None:
        result.first_plan_s = start_s if result.first_plan_s is None else min(start_s, result.first_plan_s + offset)
        result.trace.insert(0, (start_s, start_objective, None))
    elif result.first_plan_s is not None:
        result.first_plan_s += offset
    if result.status == NO_PLAN and start_s is not None:
        result.status = FEASIBLE  # cannot happen with a valid start, kept for safety of reporting
    return StrategyResult(result, start_s, start_objective, tried, built)
