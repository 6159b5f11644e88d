"""Anti-grounding constraints over the TIN, eqs. (17)-(24) in [GJ], Section 3.7.

The point below the vehicle is a convex combination of TIN vertices (17)-(21) whose weights are
nonzero only on the vertices of one chosen triangle (22)-(23); the vehicle stays d_TIN above it (24).
"""

from __future__ import annotations

import pyomo.environ as pyo


def add_terrain(m, data) -> None:
    P = list(data.vehicles)
    steps = range(1, data.n + 1)
    tin = data.tin
    V = range(tin.n_vertices)
    T = range(tin.n_triangles)
    vx, vy, vh = (tin.vertices_m[:, k] for k in range(3))
    sets = tin.vertex_triangles
    clearance = data.scenario.terrain_clearance_m

    m.terrain__lam = pyo.Var(P, steps, V, bounds=(0.0, 1.0))  # (20)
    m.terrain__b = pyo.Var(P, steps, T, domain=pyo.Binary)
    m.terrain__x = pyo.Constraint(P, steps, rule=lambda _, p, i: (
        m.vehicle__pos[p, i, 0] == sum(float(vx[l]) * m.terrain__lam[p, i, l] for l in V)))  # (17)
    m.terrain__y = pyo.Constraint(P, steps, rule=lambda _, p, i: (
        m.vehicle__pos[p, i, 1] == sum(float(vy[l]) * m.terrain__lam[p, i, l] for l in V)))  # (18)
    m.terrain__convex = pyo.Constraint(P, steps, rule=lambda _, p, i: (
        sum(m.terrain__lam[p, i, l] for l in V) == 1))  # (21)
    m.terrain__one_triangle = pyo.Constraint(P, steps, rule=lambda _, p, i: (
        sum(m.terrain__b[p, i, t] for t in T) == 1))  # (22)
    m.terrain__vertex = pyo.Constraint(P, steps, V, rule=lambda _, p, i, l: (
        m.terrain__lam[p, i, l] <= sum(m.terrain__b[p, i, t] for t in sets[l])))  # (23)
    m.terrain__clearance = pyo.Constraint(P, steps, rule=lambda _, p, i: (
        m.vehicle__pos[p, i, 2] >= sum(float(vh[l]) * m.terrain__lam[p, i, l] for l in V) + clearance))  # (19), (24)
