"""Connectivity, eq. (57) in [GJ], Section 3.11: b_con[p, q, i] = 1 only if node q lies inside the
polytope of radius R_con[p, q, i] around vehicle p: |chi_pqi . xi_kl| <= R_con for every direction
(the direction set is symmetric, so chi . xi <= R_con + M (1 - b) over all xi covers |.|). Only this
direction of the equivalence is needed for (54). R_con is an input per ordered pair and step."""

from __future__ import annotations

import numpy as np
import pyomo.environ as pyo


def add_connectivity(m, data) -> None:
    P = list(data.vehicles)
    nodes = list(data.nodes)
    steps = range(1, data.n + 1)
    xi = data.con_directions
    K = range(len(xi))
    pairs = [(p, q) for p in P for q in nodes if q != p]
    m.connectivity__b = pyo.Var(pairs, steps, domain=pyo.Binary)
    if data.options.prune_by_bounds:
        _add_reachable_links(m, data, pairs, steps)
        return

    def within(_, p, q, i, k):
        big = data.bigm_connectivity(p, q, i, xi[k])
        if big == 0.0:
            return pyo.Constraint.Skip
        return _within(m, data, p, q, i, k, big)

    m.connectivity__within = pyo.Constraint(pairs, steps, K, rule=within)


def _within(m, data, p, q, i, k, big):
    """(57) in direction k: chi_pqi . xi_k <= R_con + big (1 - b_con)."""
    xi = data.con_directions

    def rel(d):
        if data.is_vehicle(q):
            return m.vehicle__pos[p, i, d] - m.vehicle__pos[q, i, d]
        return m.vehicle__pos[p, i, d] - float(data.base_position(q)[d])
    return (sum(float(xi[k, d]) * rel(d) for d in range(3) if xi[k, d] != 0.0)
            <= float(data.r_con_m[p, q, i]) + big * (1 - m.connectivity__b[p, q, i]))


def _add_reachable_links(m, data, pairs, steps) -> None:
    """(57) where ``prune_by_bounds`` (FormulationOptions): a link whose least chi . xi over the bounds
    exceeds R_con in some direction is fixed off, without rows; the others get the rows of the
    directions that can bind, the same as above (the big-Ms of every direction at once)."""
    rows, bigs = [], {}
    for p, q in pairs:
        for i in steps:
            if data.link_out_of_reach(p, q, i):
                m.connectivity__b[p, q, i].fix(0)
                continue
            top, r_con = data.link_reach(p, q, i)[1], float(data.r_con_m[p, q, i])
            for k in np.flatnonzero(top > r_con):
                rows.append((p, q, i, int(k)))
                bigs[p, q, i, int(k)] = float(top[k] - r_con)
    m.connectivity__within = pyo.Constraint(rows, rule=lambda _, p, q, i, k: _within(m, data, p, q, i, k,
                                                                                    bigs[p, q, i, k]))
