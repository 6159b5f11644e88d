"""Acceleration cost, eqs. (7)-(9) in [GJ], Section 3.4: slacks w >= |v_{i+1} - v_i| per axis; and a
valid inequality on it from the turns every plan must make (planner.bounds.turns)."""

from __future__ import annotations

import math

import pyomo.environ as pyo

from planner.bounds.mission import bounds_hold
from planner.bounds.turns import acceleration_lower_bound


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


def add_turn_bound(m, data) -> None:
    """J_acc >= A (E + 1 - eta), E the model's least eta (its lower bound) and A the J_acc bound of
    planner.bounds.turns for missions landing by step E. Valid for every plan: one with
    eta < E + 1 lands by step E (landing steps are whole), so J_acc >= A; one with eta >= E + 1 has a
    right-hand side <= 0. Without it HiGHS's bound on J_acc stays near 0 (fractional visits)."""
    if not bounds_hold(data):
        return  # a landed vehicle may still visit a waypoint here: no itinerary bound holds
    least = int(math.ceil(m.tasks__eta.lb - 1e-9))
    bound, _ = acceleration_lower_bound(data, least)
    if not math.isfinite(bound) or bound <= 0.0:
        return
    m.acceleration__turn_bound_value = bound
    m.acceleration__turn_bound_eta = least
    m.acceleration__turn_bound = pyo.Constraint(expr=acceleration_cost(m, data) >= bound * (least + 1 - m.tasks__eta))


def raise_turn_bound(m, data, seconds: float = 1.0):
    """Where eta's lower bound has risen above the cut's E (probes proved shorter missions impossible),
    the same cut for the new E as one more constraint (valid for the same reason); returns it, or
    None where there is no cut, E has not risen, or the bound for the new E is 0."""
    if not hasattr(m, "acceleration__turn_bound"):
        return None
    least = int(math.ceil(m.tasks__eta.lb - 1e-9))
    if least <= m.acceleration__turn_bound_eta:
        return None
    bound, _ = acceleration_lower_bound(data, least, seconds=seconds)
    if not math.isfinite(bound) or bound <= 0.0:
        return None
    name = f"acceleration__turn_bound_{least}"
    if hasattr(m, name):
        return None
    setattr(m, name, pyo.Constraint(expr=acceleration_cost(m, data) >= bound * (least + 1 - m.tasks__eta)))
    return getattr(m, name)
