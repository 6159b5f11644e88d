"""Completing a candidate plan: HiGHS finds the binaries and flows for its positions (held fixed),
and the horizon-cut feasibility probe; both on the model's HiGHS session or a fresh model."""

from __future__ import annotations

from dataclasses import replace

import pyomo.environ as pyo

from planner.model.build import build_model
from planner.model.constraints.terrain import triangle_choice_for
from planner.model.data import PlannerData
from planner.model.highs import SolveOptions, SolveResult, solve_model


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
    hold += triangle_choice_for(m, built.data, candidate.positions, free)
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
    probe = PlannerData(scenario, data.tin, r_con_m=r_con, link_shadows=data.link_shadows, options=data.options)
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


def snapshot(model) -> list:
    """Every variable with its value, to put a completed plan back after later attempts."""
    return [(v, v.value) for v in model.component_data_objects(pyo.Var)]
