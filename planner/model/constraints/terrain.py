"""Anti-grounding constraints over the TIN, eqs. (17)-(24) in [GJ], Section 3.7.

The point below the vehicle is a convex combination of TIN vertices (17)-(21) whose weights are
nonzero only on the vertices of one chosen triangle (22)-(23); the vehicle stays d_TIN above it (24).
Per vehicle and step only the triangles that meet its position bounds take part, and the choice of one
is coded in ceil(log2 T) bits (planner.model.terrain_sets; FormulationOptions.terrain_encoding
"one-hot" keeps the paper's binary per triangle).
"""

from __future__ import annotations

import numpy as np
import pyomo.environ as pyo


def add_terrain(m, data) -> None:
    tin = data.tin
    vx, vy, vh = (tin.vertices_m[:, k] for k in range(3))
    vertex_sets = tin.vertex_triangles
    clearance = data.scenario.terrain_clearance_m
    sets = data.terrain_sets  # (p, i) -> TriangleSet
    steps = list(sets)
    one_hot = data.options.terrain_encoding == "one-hot"

    m.terrain__lam = pyo.Var([(p, i, int(l)) for (p, i), s in sets.items() for l in s.vertices],
                             bounds=(0.0, 1.0))  # (20)
    m.terrain__b = pyo.Var([(p, i, int(t)) for (p, i), s in sets.items() for t in s.triangles],
                           domain=pyo.Binary if one_hot else pyo.UnitInterval)
    m.terrain__bit = pyo.Var([(p, i, j) for (p, i), s in sets.items() for j in range(s.n_bits)], domain=pyo.Binary)

    def lam_sum(p, i, weight=None):
        return sum((1.0 if weight is None else float(weight[l])) * m.terrain__lam[p, i, int(l)]
                   for l in sets[p, i].vertices)

    m.terrain__x = pyo.Constraint(steps, rule=lambda _, p, i: m.vehicle__pos[p, i, 0] == lam_sum(p, i, vx))  # (17)
    m.terrain__y = pyo.Constraint(steps, rule=lambda _, p, i: m.vehicle__pos[p, i, 1] == lam_sum(p, i, vy))  # (18)
    m.terrain__convex = pyo.Constraint(steps, rule=lambda _, p, i: lam_sum(p, i) == 1)  # (21)
    m.terrain__one_triangle = pyo.Constraint(steps, rule=lambda _, p, i: (
        sum(m.terrain__b[p, i, int(t)] for t in sets[p, i].triangles) == 1))  # (22)

    local = {key: frozenset(int(t) for t in s.triangles) for key, s in sets.items()}

    def vertex_rule(_, p, i, l):  # (23), over the step's triangles that share vertex l
        return m.terrain__lam[p, i, l] <= sum(m.terrain__b[p, i, t] for t in vertex_sets[l] if t in local[p, i])

    m.terrain__vertex = pyo.Constraint(list(m.terrain__lam.index_set()), rule=vertex_rule)

    def bit_rule(_, p, i, j):  # the code of the chosen triangle (22): bit j is its code's place j
        s = sets[p, i]
        return m.terrain__bit[p, i, j] == sum(m.terrain__b[p, i, int(t)] for t in s.triangles[s.codes[:, j] == 1])

    m.terrain__code = pyo.Constraint(list(m.terrain__bit.index_set()), rule=bit_rule)
    m.terrain__clearance = pyo.Constraint(steps, rule=lambda _, p, i: (
        m.vehicle__pos[p, i, 2] >= lam_sum(p, i, vh) + clearance))  # (19), (24)


def triangle_choice_for(m, data, positions_m, free=frozenset()) -> list:
    """(variable, value) pairs that hold the triangle choice (22) and its code at the triangle under
    each held position (positions_m (vehicles, N + 1, 3)), for every (vehicle, step) not in ``free``:
    with the positions held, the choice is then no search (HiGHS would otherwise branch on the code's
    bits to find it). A position outside its step's triangles holds nothing there."""
    from terrain.tin import locate

    out = []
    if not hasattr(m, "terrain__b"):  # a model built without the terrain group (diagnosis)
        return out
    tin = data.tin
    held = [(key, s) for key, s in data.terrain_sets.items() if key not in free]
    if not held:
        return out
    xy = np.array([positions_m[p, i, :2] for (p, i), _ in held])
    under, _ = locate(tin.vertices_m[:, :2], tin.triangles, xy[:, 0], xy[:, 1], tin.trifinder)  # one point location for all
    for ((p, i), s), tri in zip(held, under):
        where = np.flatnonzero(s.triangles == int(tri)) if tri >= 0 else []
        if len(where) == 0:
            continue
        k = int(where[0])
        out += [(m.terrain__b[p, i, int(t)], 1.0 if j == k else 0.0) for j, t in enumerate(s.triangles)]
        out += [(m.terrain__bit[p, i, j], float(s.codes[k, j])) for j in range(s.n_bits)]
    return out
