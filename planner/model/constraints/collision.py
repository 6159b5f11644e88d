"""Anti-collision constraints, eqs. (13)-(16) in [GJ], Section 3.6.

For each pair p < q and step: on at least one axis the vehicles are at least d apart (13)-(15) with
sum_l b_l <= 5 (16). A landed vehicle is out of the air (a pilot brings it down), and both vehicles
end in the same landing cube, so (16) is relaxed for a pair once either has landed: sum_l b_l <=
5 + b_land_p + b_land_q (taken literally the paper's problem would be infeasible).
"""

from __future__ import annotations

import pyomo.environ as pyo


def add_collision(m, data) -> None:
    P = list(data.vehicles)
    pairs = [(p, q) for p in P for q in P if p < q]
    if not pairs:
        return
    steps = range(1, data.n + 1)
    dist = data.scenario.safety_distance_m
    if data.options.prune_by_bounds:  # the pairs the bounds keep apart need nothing (FormulationOptions)
        near = [(p, q, i) for p, q in pairs for i in steps if not data.apart(p, q, i)]
        m.collision__b = pyo.Var([(p, q, i, side) for p, q, i in near for side in range(6)], domain=pyo.Binary)
        rows, per_step = ([(p, q, i, d) for p, q, i in near for d in range(3)],), (near,)
    else:
        m.collision__b = pyo.Var(pairs, steps, range(6), domain=pyo.Binary)
        rows, per_step = (pairs, steps, range(3)), (pairs, steps)

    def lower(_, p, q, i, d):
        big = data.bigm_collision(p, q, i)[d, 0]
        return dist[d] - big * m.collision__b[p, q, i, 2 * d] <= m.vehicle__pos[p, i, d] - m.vehicle__pos[q, i, d]

    def upper(_, p, q, i, d):
        big = data.bigm_collision(p, q, i)[d, 1]
        return m.vehicle__pos[p, i, d] - m.vehicle__pos[q, i, d] <= big * m.collision__b[p, q, i, 2 * d + 1] - dist[d]

    m.collision__lower = pyo.Constraint(*rows, rule=lower)  # (13)-(15), left side
    m.collision__upper = pyo.Constraint(*rows, rule=upper)  # (13)-(15), right side
    m.collision__one_axis = pyo.Constraint(*per_step, rule=lambda _, p, q, i: (
        sum(m.collision__b[p, q, i, l] for l in range(6)) <= 5 + m.tasks__bland[p, i] + m.tasks__bland[q, i]))  # (16)
