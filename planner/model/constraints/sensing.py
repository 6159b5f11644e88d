"""Data gathering, eqs. (43)-(45) in [GJ], Section 3.9.

lambda'_{p,i,t} is 1 while vehicle p serves task t (from the visit of its first waypoint to the visit
of its last, inclusive) and 0 otherwise; b_sensor is their sum over tasks. (44) as printed has its
sign inverted; as the reading notes say, the sum of lambda' is the inclusive number of steps between
the two visits: sum_i i b_{p,i,last} - sum_i i b_{p,i,first} + b_task_{p,t}.
"""

from __future__ import annotations

from bisect import bisect_left

import pyomo.environ as pyo


def add_sensing(m, data) -> None:
    P = list(data.vehicles)
    N = data.n
    steps = range(1, N + 1)
    tasks = range(len(data.scenario.tasks))
    m.sensing__lam = pyo.Var(P, steps, tasks, bounds=(0.0, 1.0))
    m.sensing__b = pyo.Var(P, steps, domain=pyo.Binary)

    # the visits a step can have (planner.model.constraints.tasks.open_visit_steps): over N = 360
    # steps the sums of (43) alone were 18 million terms, most of them fixed
    open_steps = m._visit_steps

    def visits(p, t, ks):
        out = []
        for w in data.task_waypoints(t):
            open_ = open_steps[p, w.index]
            out += [m.tasks__bwp[p, k, w.index] for k in open_[bisect_left(open_, ks.start):bisect_left(open_, ks.stop)]]
        return sum(out)

    m.sensing__after_first = pyo.Constraint(P, steps, tasks, rule=lambda _, p, i, t: (
        m.sensing__lam[p, i, t] <= visits(p, t, range(1, i + 1))))  # (43) left
    m.sensing__before_last = pyo.Constraint(P, steps, tasks, rule=lambda _, p, i, t: (
        m.sensing__lam[p, i, t] <= visits(p, t, range(i, N + 1))))  # (43) right

    def window(_, p, t):
        first, last = data.task_waypoints(t)[0].index, data.task_waypoints(t)[-1].index
        return (sum(m.sensing__lam[p, i, t] for i in steps)
                == sum(i * m.tasks__bwp[p, i, last] for i in open_steps[p, last])
                - sum(i * m.tasks__bwp[p, i, first] for i in open_steps[p, first]) + m.tasks__btask[p, t])

    m.sensing__window = pyo.Constraint(P, tasks, rule=window)  # (44), sign as intended
    m.sensing__serving = pyo.Constraint(P, steps, rule=lambda _, p, i: (
        sum(m.sensing__lam[p, i, t] for t in tasks) == m.sensing__b[p, i]))  # (45)
