"""Connectivity, eq. (57) in [GJ], Section 3.11: b_con[p, q, i] = 1 only if node q lies inside the
polytope of radius R_con[p, q, i] around vehicle p: |chi_pqi . xi_kl| <= R_con for every direction
(the direction set is symmetric, so chi . xi <= R_con + M (1 - b) over all xi covers |.|). Only this
direction of the equivalence is needed for (54). R_con is an input per ordered pair and step."""

from __future__ import annotations

import pyomo.environ as pyo


def add_connectivity(m, data) -> None:
    P = list(data.vehicles)
    nodes = list(data.nodes)
    steps = range(1, data.n + 1)
    xi = data.con_directions
    K = range(len(xi))
    pairs = [(p, q) for p in P for q in nodes if q != p]
    m.connectivity__b = pyo.Var(pairs, steps, domain=pyo.Binary)

    def rel(p, q, i, d):
        if data.is_vehicle(q):
            return m.vehicle__pos[p, i, d] - m.vehicle__pos[q, i, d]
        return m.vehicle__pos[p, i, d] - float(data.base_position(q)[d])

    def within(_, p, q, i, k):
        big = data.bigm_connectivity(p, q, i, xi[k])
        if big == 0.0:
            return pyo.Constraint.Skip
        return (sum(float(xi[k, d]) * rel(p, q, i, d) for d in range(3) if xi[k, d] != 0.0)
                <= float(data.r_con_m[p, q, i]) + big * (1 - m.connectivity__b[p, q, i]))

    m.connectivity__within = pyo.Constraint(pairs, steps, K, rule=within)
