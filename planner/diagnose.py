"""Diagnosis of an infeasible scenario: which constraint group, left out, makes it feasible.

Each group (or bundle of groups that depend on each other) is dropped in turn and the rest solved for
feasibility only, with a short time limit. A group whose removal restores feasibility is a likely
cause; if none does, the cause lies in the tasks and timing (25)-(42) or the horizon itself.
"""

from __future__ import annotations

import pandas as pd

from .build import build_model
from .data import PlannerData
from .solve import FEASIBLE, INFEASIBLE, OPTIMAL, SolveOptions, solve_model

#: droppable units: (label, groups left out, equations)
UNITS = (
    ("speed", ("speed",), "(6)"),
    ("collision", ("collision",), "(13)-(16)"),
    ("terrain", ("terrain",), "(17)-(24)"),
    ("nofly", ("nofly",), "no-fly zones"),
    ("connectivity", ("connectivity",), "(57)"),
    ("communication", ("sensing", "connectivity", "dataflow"), "(43)-(57)"),
)


def diagnose_infeasibility(data: PlannerData, time_limit_s: float = 10.0) -> pd.DataFrame:
    """One row per droppable unit: ``group, equations, feasible_without`` (True, False or None if the
    solve did not finish) and ``status``; plus a ``likely_cause`` column marking the culprits."""
    full = build_model(data)
    present = set(full.groups)
    options = SolveOptions(time_limit_s=time_limit_s, mip_gap=1.0, progress=False,
                           highs_options={"mip_max_improving_sols": 1})
    rows = []
    for label, groups, equations in UNITS:
        if not present.intersection(groups):
            continue
        built = build_model(data, skip_groups=groups)
        result = solve_model(built.model, options)
        feasible = True if result.status in (OPTIMAL, FEASIBLE) else False if result.status == INFEASIBLE else None
        rows.append({"group": label, "equations": equations, "feasible_without": feasible, "status": result.status})
    table = pd.DataFrame(rows, columns=["group", "equations", "feasible_without", "status"])
    table["likely_cause"] = table.feasible_without.eq(True)
    if not table.likely_cause.any():
        table.loc[len(table)] = {"group": "tasks", "equations": "(25)-(42) and the horizon", "feasible_without": None,
                                 "status": "not droppable", "likely_cause": True}
    return table
