"""The R_con tightening of Section 4.1 in [GJ]: where a link that carries data exceeds its path-loss
limit, shrink the connectivity radius of that pair at that step by r_con, in both directions.

The paper (as the reading notes correct it): if at step i the loss between p and q exceeds L_max
while c_pqi != 0 or c_qpi != 0, then R_pqi = R_qpi = R_pqi - r_con.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from planner.model.directions import polytope_factor, unit_directions
from planner.scenario.schema import Scenario

LINK_COLUMNS = ["step", "t_s", "tx", "rx", "distance_m", "r_con_m", "planned_rate_mbps", "itm_db", "fspl_db",
                "loss_db", "l_max_db", "carries_data", "violated"]


def link_report(scenario: Scenario, plan, analysis: pd.DataFrame, r_con_m: np.ndarray) -> pd.DataFrame:
    """Merge the link analysis (propagation.analyse_links) with the plan's flows and R_con.

    One row per (step, tx, rx); ``carries_data`` where the plan sends data over the link at that
    step, ``violated`` where it carries data and its loss exceeds L_max.
    """
    names = scenario.node_names
    rate = plan.flows.groupby(["step", "tx", "rx"]).rate_mbps.sum() if len(plan.flows) else pd.Series(dtype=float)
    df = analysis.copy()
    df["planned_rate_mbps"] = [float(rate.get((s, a, b), 0.0)) for s, a, b in zip(df.step, df.tx, df.rx)]
    df["r_con_m"] = [float(r_con_m[names.index(a), names.index(b), s]) for s, a, b in zip(df.step, df.tx, df.rx)]
    df["carries_data"] = df.planned_rate_mbps > 1e-6
    df["violated"] = df.carries_data & (df.loss_db > df.l_max_db)
    extra = [c for c in df.columns if c not in LINK_COLUMNS]
    return df[LINK_COLUMNS + extra]


def tighten_r_con(scenario: Scenario, links: pd.DataFrame, r_con_m: np.ndarray, meet_m=None):
    """New R_con and the table of changes (step, node_a, node_b, old_m, new_m, rule).

    Each violated link shrinks R_con of its pair, symmetrically, once per step. The paper's rule
    (Section 4.1): by r_con_step_m. With ``meet_m`` (a callable: violated link row -> the distance
    [m] along that link at which its loss meets L_max, propagation.distance_meeting_limit_m), the
    ITM-informed rule: the radius becomes that distance (divided by the polytope's corner factor, so
    that no link (57) allows is longer than it; planner.model.directions.polytope_factor), but never below the paper's result minus
    r_con_step_m and never above the old radius less 1 m (so that the loop moves): in
    [old - 2 step, old - 1 m]; it shrinks less than the paper's rule where the link needs less. A radius
    that would drop to 0 or below is marked ``exhausted`` (the loop cannot shrink it further).
    """
    step_m = scenario.communication.r_con_step_m
    corner_factor = polytope_factor(unit_directions(scenario.communication.d_con))
    names = scenario.node_names
    new = r_con_m.copy()
    changes = []
    seen = set()
    for row in links[links.violated].itertuples():
        a, b = sorted((names.index(row.tx), names.index(row.rx)))
        key = (int(row.step), a, b)
        if key in seen:
            continue
        seen.add(key)
        old = float(new[a, b, row.step])
        value = old - step_m
        rule = "paper"
        if meet_m is not None:  # (57) holds a polytope: links up to corner_factor x R_con long pass it
            value = min(max(float(meet_m(row)) / corner_factor, old - 2 * step_m), old - 1.0)
            rule = "itm"
        exhausted = value <= 0.0
        if not exhausted:
            new[a, b, row.step] = new[b, a, row.step] = value
        changes.append({"step": int(row.step), "node_a": names[a], "node_b": names[b], "old_m": old,
                        "new_m": old if exhausted else value, "exhausted": exhausted, "rule": rule})
    return new, pd.DataFrame(changes, columns=["step", "node_a", "node_b", "old_m", "new_m", "exhausted", "rule"])


def reintroduced_violations(history: list[pd.DataFrame]) -> list[dict]:
    """Violations that come back: a (pair, step) tightened at some iteration, free of violations at a
    later one, and violated again after that. ``history`` holds each iteration's table of changes
    (tighten_r_con's, in iteration order); one row per such link: node_a, node_b, step, the iteration
    it was first tightened in, the one that had it fixed and the one it came back in."""
    violated: dict = {}  # (node_a, node_b, step) -> the iterations it was violated in
    for k, changes in enumerate(history, start=1):
        for key in {(c.node_a, c.node_b, int(c.step)) for c in changes.itertuples()}:
            violated.setdefault(key, []).append(k)
    out = []
    for (a, b, step), ks in violated.items():
        gaps = [(i, j) for i, j in zip(ks, ks[1:]) if j > i + 1]
        if gaps:
            out.append({"node_a": a, "node_b": b, "step": step, "tightened_in": ks[0], "fixed_in": gaps[0][0] + 1,
                        "back_in": gaps[0][1]})
    return out
