"""A plan's radio links over the real terrain (Section 4.1), and the R_con tightening they call for.

:func:`analyse_plan` runs ITM (propagation.analyse_links, as SPLAT! in the paper) for every ordered
node pair at every step of the plan and merges it with the plan's flows and R_con
(planner.loop.tightening.link_report). :func:`tighten_plan_links` applies the scenario's tightening rule
(``communication.tightening``): the paper's fixed step, or the distance along each violated link at
which its loss meets L_max (propagation.distance_meeting_limit_m over the plan's positions).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from planner.loop.tightening import link_report, tighten_r_con
from planner.model.solution import Plan, vehicle_positions
from planner.scenario.schema import Scenario
from propagation import RadioConfig, analyse_links
from propagation.links import distance_meeting_limit_m


def node_positions(scenario: Scenario, plan: Plan) -> dict:
    """Node name -> ENU positions [m]: each vehicle's (steps, 3) track, each base station's (3,)."""
    positions = vehicle_positions(plan.trajectory, [v.name for v in scenario.vehicles])
    for b in scenario.base_stations:
        positions[b.name] = np.asarray(b.position_m, dtype=float)
    return positions


def radio_config(scenario: Scenario) -> RadioConfig:
    """The scenario's radio parameters and L_max as ITM's configuration."""
    return RadioConfig(scenario.radio, l_max_db=scenario.communication.l_max_db)


def analyse_plan(scenario: Scenario, plan: Plan, grid, r_con_m: np.ndarray) -> pd.DataFrame:
    """ITM over ``grid`` for every ordered pair and step >= 1, merged with the plan's flows and R_con."""
    steps = np.arange(scenario.n_steps + 1)
    analysis = analyse_links(node_positions(scenario, plan), grid, radio_config(scenario), t_s=steps * scenario.dt_s,
                             steps=steps)
    return link_report(scenario, plan, analysis[analysis.step >= 1], r_con_m)


def meeting_limit(scenario: Scenario, plan: Plan, grid):
    """A link row (step, tx, rx, l_max_db) -> the distance [m] along it at which its loss meets L_max,
    from the plan's positions over the terrain grid."""
    positions, config = node_positions(scenario, plan), radio_config(scenario)

    def at(name, step):
        where = positions[name]
        return where if where.ndim == 1 else where[step]

    def meet(row) -> float:
        step = int(row.step)
        return distance_meeting_limit_m(at(row.tx, step), at(row.rx, step), grid, config, float(row.l_max_db))
    return meet


def tighten_plan_links(scenario: Scenario, links: pd.DataFrame, r_con_m: np.ndarray, plan: Plan | None = None,
                       grid=None):
    """The new R_con and the table of changes (planner.loop.tightening.tighten_r_con) by the scenario's rule; the
    ITM rule needs the plan and the grid."""
    meet = None
    if scenario.communication.tightening == "itm":
        if plan is None or grid is None:
            raise ValueError("the ITM tightening rule needs the plan and the terrain grid")
        meet = meeting_limit(scenario, plan, grid)
    return tighten_r_con(scenario, links, r_con_m, meet)
