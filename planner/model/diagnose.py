"""Diagnosis of an infeasible scenario: which constraint group, left out, makes it feasible.

Each group (or bundle of groups that depend on each other) is dropped in turn and the rest solved for
feasibility only, with a short time limit. A group whose removal restores feasibility is a likely
cause; if none does, the cause lies in the tasks and timing (25)-(42) or the horizon itself. Each unit
names the scenario's inputs that shape it (:func:`unit_inputs`), with their values, so that a user
knows which fields to change (:func:`explain`).
"""

from __future__ import annotations

import pandas as pd

from planner.model.build import build_model, model_groups
from planner.model.clock import deterministic_clock, now
from planner.model.data import PlannerData
from planner.model.highs import FEASIBLE, INFEASIBLE, OPTIMAL, SolveOptions
from planner.scenario.schema import Scenario
from planner.strategy.no_plan import FIRST_PLAN
from planner.strategy.phases import solve_with_strategy

#: droppable units: (label, groups left out, equations)
UNITS = (
    ("speed", ("speed",), "(6)"),
    ("collision", ("collision",), "(13)-(16)"),
    ("terrain", ("terrain",), "(17)-(24)"),
    ("nofly", ("nofly",), "no-fly zones"),
    ("shadows", ("shadows",), "the link shadows the radio loop found"),
    ("connectivity", ("connectivity", "shadows"), "(57)"),
    ("communication", ("sensing", "connectivity", "shadows", "dataflow"), "(43)-(57)"),
)


def replace_communication(s: Scenario) -> Scenario:
    """The scenario without its communication section (Sections 3.9-3.11 left out)."""
    return s.model_copy(update={"communication": None})


def unit_inputs(label: str, s: Scenario) -> list[str]:
    """The scenario's inputs (field = value) that shape one droppable unit, or the tasks and horizon."""
    fleet = lambda key: [f"vehicles[{i}].{key} = {getattr(v, key):g}" for i, v in enumerate(s.vehicles)]  # noqa: E731
    c = s.communication
    bases = [f"base_stations[{i}].position_m = {list(b.position_m)}" for i, b in enumerate(s.base_stations)]
    if label == "speed":
        return fleet("v_min_mps") + fleet("v_max_mps") + [f"alpha_vel = {s.alpha_vel:g}"]
    if label == "collision":
        return [f"safety_distance_m = {list(s.safety_distance_m)}", f"t_separation_s = {s.t_separation_s:g}",
                f"landing_order = {s.landing_order!r}"] + [f"vehicles[{i}].initial_position_m = {list(v.initial_position_m)}"
                                                           for i, v in enumerate(s.vehicles)]
    if label == "terrain":
        return [f"terrain_clearance_m = {s.terrain_clearance_m:g}", f"tin.max_triangles = {s.tin.max_triangles!r}",
                f"limits.z_max_m = {s.limits.z_max_m:g}"]
    if label == "nofly":
        return [f"no_fly_zones[{i}] ({z.name!r}) = {[list(v) for v in z.polygon_m]}" for i, z in enumerate(s.no_fly_zones)]
    if label == "shadows":
        return [f"communication.l_max_db = {c.l_max_db:g} (the link shadows of the base stations are where the "
                "terrain makes links exceed it)"] + bases
    if label == "connectivity":
        return [f"communication.r_con_initial_m = {c.r_con_initial_m:g}", f"communication.d_con = {c.d_con}"] + bases
    if label == "communication":
        return ([f"communication.t_delay_s = {c.t_delay_s:g}", f"communication.sensing_rate_mbps = {c.sensing_rate_mbps:g}",
                 f"communication.c_max_mbps = {c.c_max_mbps:g}", f"communication.r_con_initial_m = {c.r_con_initial_m:g}"]
                + fleet("buffer_mbit") + bases)
    return ([f"horizon_s = {s.horizon_s:g}", f"landing_m = {list(s.landing_m)}", f"waypoint_tolerance_m = "
             f"{s.waypoint_tolerance_m:g}"] + fleet("v_max_mps")
            + [f"tasks[{t}] ({task.name!r}): {len(task.waypoints_m)} waypoints" for t, task in enumerate(s.tasks)])


def explain(table: pd.DataFrame, s: Scenario) -> list[str]:
    """Lines for a user: each likely cause, its equations and the inputs to look at."""
    lines = []
    for row in table[table.likely_cause].itertuples():
        why = ("feasible without it" if row.feasible_without is True else
               "no group left out makes the plan feasible")
        lines.append(f"{row.group} {row.equations}: {why}; inputs: " + "; ".join(unit_inputs(row.group, s)))
    open_ = table[table.feasible_without.isna() & (table.status != "not droppable")]
    if len(open_):
        lines.append("undecided in the time given (neither a plan nor a proof without it): " + ", ".join(open_.group))
    return lines


def droppable_units(data: PlannerData, order=None):
    """The units of :data:`UNITS` that this scenario's model has (in ``order`` of labels where given):
    (label, groups, equations)."""
    present = set(model_groups(data))
    units = {u[0]: u for u in UNITS}
    for label in order or [u[0] for u in UNITS]:
        _, groups, equations = units[label]
        if not present.intersection(groups) or (label == "nofly" and not data.scenario.no_fly_zones) \
                or (label == "shadows" and not data.link_shadows):
            continue
        yield label, groups, equations


def solve_without(data: PlannerData, label: str, groups: tuple, options: SolveOptions, strategy=None):
    """The model with one unit's ``groups`` left out, solved by the strategy (its constructed starts find
    a plan where HiGHS alone often finds none in time; ``strategy``: its options) within ``options``,
    the build included: the SolveResult. Without communication the scenario loses its communication
    section, so that the starts ignore it too."""
    with deterministic_clock(options.deterministic, options.time_limit_s):  # the build on the solve's clock
        started = now()
        unit = data
        if label == "communication":
            unit = PlannerData(replace_communication(data.scenario), data.tin, options=data.options)
        built = build_model(unit, skip_groups=() if unit is not data else groups)
        kwargs = {} if strategy is None else {"strategy": strategy}
        return solve_with_strategy(unit, options, built=built, started_at=started, **kwargs).solve


def outcome(status: str) -> bool | None:
    """A solve's status as feasibility: True (a plan), False (proved infeasible) or None (undecided)."""
    return True if status in (OPTIMAL, FEASIBLE) else False if status == INFEASIBLE else None


def diagnose_infeasibility(data: PlannerData, time_limit_s: float = 10.0, deterministic: bool = False) -> pd.DataFrame:
    """One row per droppable unit: ``group, equations, feasible_without`` (True, False or None if the
    solve did not finish), ``status`` and the ``inputs`` that shape it; plus a ``likely_cause`` column
    marking the culprits. Each unit's solve gets ``time_limit_s`` (work seconds where ``deterministic``,
    planner.model.clock: the same table on any machine and load)."""
    options = SolveOptions(time_limit_s=time_limit_s, mip_gap=1.0, progress=False, deterministic=deterministic,
                           highs_options={"mip_max_improving_sols": 1})
    rows = []
    for label, groups, equations in droppable_units(data):
        result = solve_without(data, label, groups, options, FIRST_PLAN)
        rows.append({"group": label, "equations": equations, "feasible_without": outcome(result.status),
                     "status": result.status, "inputs": "; ".join(unit_inputs(label, data.scenario))})
    table = pd.DataFrame(rows, columns=["group", "equations", "feasible_without", "status", "inputs"])
    table["likely_cause"] = table.feasible_without.eq(True)
    if not table.likely_cause.any():
        table.loc[len(table)] = {"group": "tasks", "equations": "(25)-(42) and the horizon", "feasible_without": None,
                                 "status": "not droppable", "inputs": "; ".join(unit_inputs("tasks", data.scenario)),
                                 "likely_cause": True}
    return table
