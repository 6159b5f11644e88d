"""Vehicle model and velocity constraints, eqs. (1)-(6) in [GJ], Sections 3.2-3.3.

(1) p_{i+1} = p_i + dt v_i; (2) v . xi_kl <= V; (3) alpha v . xi_kl >= V - M (1 - b_kl);
(4) sum_kl b_kl = 1; (6) V_min (1 - b_land) <= V <= V_max (1 - b_land). The directions xi_kl are
those of eq. (5) (see planner.model.directions). The velocity-direction binaries of (3)-(4) exist only to
impose the minimum speed; with V_min = 0 they are left out.
"""

from __future__ import annotations

import pyomo.environ as pyo


def add_vehicle(m, data) -> None:
    s = data.scenario
    N = data.n
    P = list(data.vehicles)
    D = range(3)
    K = range(len(data.speed_directions))
    xi = data.speed_directions
    bounds = data.position_bounds

    m.vehicle__pos = pyo.Var(P, range(N + 1), D, bounds=lambda _, p, i, d: tuple(bounds[p, i, d]))
    m.vehicle__vel = pyo.Var(P, range(N), D, bounds=lambda _, p, i, d: (-data.v_max(p), data.v_max(p)))
    m.vehicle__speed = pyo.Var(P, range(N), bounds=lambda _, p, i: (0.0, data.v_max(p)))

    m.vehicle__dynamics = pyo.Constraint(P, range(N), D, rule=lambda _, p, i, d: (
        m.vehicle__pos[p, i + 1, d] == m.vehicle__pos[p, i, d] + s.dt_s * m.vehicle__vel[p, i, d]))  # (1)

    def projection(p, i, k):
        return sum(float(xi[k, d]) * m.vehicle__vel[p, i, d] for d in D if xi[k, d] != 0.0)

    m.vehicle__speed_polytope = pyo.Constraint(P, range(N), K, rule=lambda _, p, i, k: (
        projection(p, i, k) <= m.vehicle__speed[p, i]))  # (2)

    if any(data.v_min(p) > 0 for p in P):
        m.vehicle__bvel = pyo.Var(P, range(N), K, domain=pyo.Binary)
        m.vehicle__speed_direction = pyo.Constraint(P, range(N), K, rule=lambda _, p, i, k: (
            s.alpha_vel * projection(p, i, k)
            >= m.vehicle__speed[p, i] - data.bigm_velocity(p) * (1 - m.vehicle__bvel[p, i, k])))  # (3)
        m.vehicle__one_direction = pyo.Constraint(P, range(N), rule=lambda _, p, i: (
            sum(m.vehicle__bvel[p, i, k] for k in K) == 1))  # (4)


def add_speed_limits(m, data) -> None:
    """(6): speed between V_min and V_max until landed, zero once landed (needs the tasks group)."""
    P = list(data.vehicles)
    N = data.n

    def landed(p, i):
        return m.tasks__bland[p, i] if i >= 1 else 0

    m.vehicle__speed_min = pyo.Constraint(P, range(N), rule=lambda _, p, i: (
        data.v_min(p) * (1 - landed(p, i)) <= m.vehicle__speed[p, i]) if data.v_min(p) > 0 else pyo.Constraint.Skip)
    m.vehicle__speed_max = pyo.Constraint(P, range(N), rule=lambda _, p, i: (
        m.vehicle__speed[p, i] <= data.v_max(p) * (1 - landed(p, i))))
