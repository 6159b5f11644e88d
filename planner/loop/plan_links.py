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

from planner.loop.shadows import shadow_at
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
                       grid=None, coverage: dict | None = None, shadows=(), earlier=()):
    """The new R_con, the table of changes and the link shadows after this iteration's links.

    A violated link from a vehicle to a base station whose coverage map (``coverage``: base name ->
    propagation.coverage.CoverageMap) shows a shadow at the vehicle's position becomes a shadow of that
    base (planner.loop.shadows.shadow_at; change rule "shadow", R_con unchanged), and so does every
    other violated link found inside a shadow found now. The other violated links shrink R_con by the
    scenario's rule (planner.loop.tightening.tighten_r_con: the paper's step, or where the link's loss
    meets L_max; the ITM rule needs the plan and the grid). A violation between two vehicles in the
    same geometry as one tightened at another step of an earlier iteration (``earlier``: those
    iterations' changes, with positions) has moved in time, not away: its pair's R_con is then
    shrunk to the new radius at every step (:func:`moved_in_time`; the change's ``pair_wide``).
    Returns (R_con, changes, shadows: the given ones and the new)."""
    found, handled, shadow_rows = list(shadows), [], []
    if coverage and plan is not None:
        positions = node_positions(scenario, plan)
        for row in links[links.violated].itertuples():
            if row.rx not in coverage or row.tx not in positions or positions[row.tx].ndim != 2:
                continue
            point = positions[row.tx][int(row.step)]
            if not any(z.base == row.rx and z.contains(point) for z in found[len(shadows):]):
                bands = shadow_at(coverage[row.rx], row.rx, point, scenario,
                                  found={"step": int(row.step), "vehicle": row.tx, "position_m": [float(c) for c in point],
                                         "loss_db": float(row.loss_db)})
                if not bands:
                    continue  # covered by the map: not the terrain's shadow, the R_con rule's
                found += bands
            handled.append(row.Index)
            r = float(r_con_m[scenario.node_names.index(row.tx), scenario.node_names.index(row.rx), int(row.step)])
            shadow_rows.append({"step": int(row.step), "node_a": row.tx, "node_b": row.rx, "old_m": r, "new_m": r,
                                "exhausted": False, "rule": "shadow"})
    rest = links.copy()
    if handled:
        rest.loc[handled, "violated"] = False
    meet = None
    if scenario.communication.tightening == "itm":
        if plan is None or grid is None:
            raise ValueError("the ITM tightening rule needs the plan and the terrain grid")
        meet = meeting_limit(scenario, plan, grid)
    new, changes = tighten_r_con(scenario, rest, r_con_m, meet)
    if shadow_rows:
        changes = pd.concat([changes, pd.DataFrame(shadow_rows, columns=changes.columns)], ignore_index=True)
    changes["pair_wide"] = False
    if plan is not None and len(changes):  # where each end was: the region a link kept failing in
        positions = node_positions(scenario, plan)
        for end in ("a", "b"):
            changes[f"position_{end}_m"] = [_at(positions[name], int(step))
                                            for name, step in zip(changes[f"node_{end}"], changes.step)]
        names = scenario.node_names
        for row in moved_in_time(scenario, changes, earlier):
            a, b = names.index(changes.at[row, "node_a"]), names.index(changes.at[row, "node_b"])
            radius = float(changes.at[row, "new_m"])
            new[a, b, :] = new[b, a, :] = np.minimum(new[a, b, :], radius)
            changes.at[row, "pair_wide"] = True
    return new, changes, tuple(found)


def moved_in_time(scenario: Scenario, changes: pd.DataFrame, earlier) -> list:
    """The rows of ``changes`` (R_con rules, between two vehicles) whose ends lie within one step's
    flight (the faster vehicle's V_max dt) of the ends of a change of the same pair at another step in
    ``earlier`` (each earlier iteration's changes, as dicts with positions), either way round."""
    vehicles = {v.name: v for v in scenario.vehicles}
    past = [c for changes_k in earlier for c in changes_k
            if c.get("rule") != "shadow" and c.get("position_a_m") is not None]
    out = []
    for row in changes.itertuples():
        if row.rule == "shadow" or row.exhausted or row.node_a not in vehicles or row.node_b not in vehicles:
            continue
        reach_m = max(vehicles[n].v_max_mps for n in (row.node_a, row.node_b)) * scenario.dt_s
        here = np.array([row.position_a_m, row.position_b_m])
        for c in past:
            if {c["node_a"], c["node_b"]} != {row.node_a, row.node_b} or int(c["step"]) == int(row.step):
                continue
            then = np.array([c["position_a_m"], c["position_b_m"]])
            if c["node_a"] != row.node_a:
                then = then[::-1]
            if np.all(np.linalg.norm(here - then, axis=1) <= reach_m):
                out.append(row.Index)
                break
    return out


def _at(track_m: np.ndarray, step: int) -> list[float]:
    """A node's ENU position [m] at ``step`` (a base station's at every step)."""
    return [round(float(c), 2) for c in (track_m if track_m.ndim == 1 else track_m[step])]
