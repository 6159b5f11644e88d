"""Acceleration cost, eqs. (7)-(9) in [GJ], Section 3.4: slacks w >= |v_{i+1} - v_i| per axis."""

from __future__ import annotations

import pyomo.environ as pyo


def add_acceleration(m, data) -> None:
    P = list(data.vehicles)
    N = data.n
    D = range(3)
    m.acceleration__w = pyo.Var(P, range(N - 1), D, domain=pyo.NonNegativeReals)
    m.acceleration__up = pyo.Constraint(P, range(N - 1), D, rule=lambda _, p, i, d: (
        m.vehicle__vel[p, i + 1, d] - m.vehicle__vel[p, i, d] <= m.acceleration__w[p, i, d]))  # (8)
    m.acceleration__down = pyo.Constraint(P, range(N - 1), D, rule=lambda _, p, i, d: (
        -(m.vehicle__vel[p, i + 1, d] - m.vehicle__vel[p, i, d]) <= m.acceleration__w[p, i, d]))  # (9)


def acceleration_cost(m, data):
    """J_acc of eq. (7): sum over vehicles and steps of r_p . w_pi."""
    return sum(data.scenario.vehicles[p].acceleration_weights[d] * m.acceleration__w[p, i, d]
               for p in data.vehicles for i in range(data.n - 1) for d in range(3))
