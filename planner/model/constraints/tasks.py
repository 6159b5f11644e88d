"""Task assignment and timing, eqs. (25)-(42) in [GJ], Section 3.8.

Waypoint visits inside cubes of half-side d_wp (25)-(30); every task waypoint visited exactly once
(31); every vehicle reaches the landing waypoint (32) and stays (33); visit steps theta_w (34) in task
order (35); the landing step of each vehicle (36)-(37) and the mission time eta (38); landings
t_separation apart (40); one vehicle per task (41)-(42).

(40) as printed fixes the landing order (p lands after q for p < q). ``landing_order = "any"`` (the
default) lets the solver choose the order with one binary per pair; ``"fixed"`` keeps the paper's.
"""

from __future__ import annotations

import pyomo.environ as pyo

from planner.bounds.mission import bounds_hold, mission_lower_bound


def _cube(m, data, prefix, index, binary, point):
    """(25)-(30) over ``index`` of (vehicle, step, key): ``binary(p, i, key)`` true puts vehicle p at
    step i inside the cube around ``point(key)``."""
    d_wp = data.scenario.waypoint_tolerance_m

    def upper(_, p, i, key, d):
        big = data.bigm_waypoint(p, i, point(key))[d, 0]
        return m.vehicle__pos[p, i, d] - point(key)[d] - d_wp <= big * (1 - binary(p, i, key))

    def lower(_, p, i, key, d):
        big = data.bigm_waypoint(p, i, point(key))[d, 1]
        return -m.vehicle__pos[p, i, d] + point(key)[d] - d_wp <= big * (1 - binary(p, i, key))

    full = [(p, i, key, d) for (p, i, key) in index for d in range(3)]
    setattr(m, f"{prefix}_upper", pyo.Constraint(full, rule=upper))
    setattr(m, f"{prefix}_lower", pyo.Constraint(full, rule=lower))


def open_visit_steps(m, data) -> dict:
    """(vehicle, waypoint index) -> the steps whose visit binary is not fixed at 0 (out of reach,
    FormulationOptions.fix_unreachable_visits): the sums over visits (31), (34), (41), (43)-(44) leave
    the fixed ones out, as HiGHS's translation folds them into constants anyway (the same HiGHS model).
    On a corridor of ``jacksboro-two-lines`` 105 507 of 105 840 visits are fixed. A waypoint no
    vehicle can visit at any step keeps every step (its rows then say so, as before)."""
    P, steps = list(data.vehicles), range(1, data.n + 1)

    def open_(b) -> bool:
        return not (b.fixed and b.value == 0)
    out = {(p, w.index): [i for i in steps if open_(m.tasks__bwp[p, i, w.index])] for p in P for w in data.waypoints}
    for w in data.waypoints:
        if not any(out[p, w.index] for p in P):
            for p in P:
                out[p, w.index] = list(steps)
    return out


def add_tasks(m, data) -> None:
    s = data.scenario
    N = data.n
    P = list(data.vehicles)
    steps = range(1, N + 1)
    W = data.waypoints
    tasks = range(len(s.tasks))
    landing = tuple(s.landing_m)

    m.tasks__bwp = pyo.Var(P, steps, [w.index for w in W], domain=pyo.Binary)
    m.tasks__bland = pyo.Var(P, steps, domain=pyo.Binary)
    if data.options.fix_unreachable_visits:
        for p in P:
            for i in steps:
                for w in W:
                    if not data.visit_possible(p, i, w.position_m):
                        m.tasks__bwp[p, i, w.index].fix(0)
                if not data.visit_possible(p, i, landing):
                    m.tasks__bland[p, i].fix(0)

    m._visit_steps = visit_steps = open_visit_steps(m, data)
    live = [(p, i, w.index) for p in P for i in steps for w in W if not m.tasks__bwp[p, i, w.index].fixed]
    _cube(m, data, "tasks__cube", live, lambda p, i, w: m.tasks__bwp[p, i, w], lambda w: W[w].position_m)  # (25)-(30)
    live_land = [(p, i, 0) for p in P for i in steps if not m.tasks__bland[p, i].fixed]
    _cube(m, data, "tasks__landing_cube", live_land, lambda p, i, _k: m.tasks__bland[p, i], lambda _k: landing)

    m.tasks__visit_once = pyo.Constraint([w.index for w in W], rule=lambda _, w: (
        sum(m.tasks__bwp[p, i, w] for p in P for i in visit_steps[p, w]) == 1))  # (31)
    m.tasks__land = pyo.Constraint(P, rule=lambda _, p: sum(m.tasks__bland[p, i] for i in steps) >= 1)  # (32)
    m.tasks__stay_landed = pyo.Constraint(P, range(1, N), rule=lambda _, p, i: (
        m.tasks__bland[p, i + 1] >= m.tasks__bland[p, i]))  # (33)

    def theta(w):
        return sum(i * m.tasks__bwp[p, i, w] for p in P for i in visit_steps[p, w])  # (34)

    order = [(a.index, b.index) for t in tasks for a, b in zip(data.task_waypoints(t), data.task_waypoints(t)[1:])]
    m.tasks__order = pyo.Constraint(order, rule=lambda _, a, b: theta(b) >= theta(a) + 1)  # (35)

    m.tasks__theta_finish = pyo.Var(P, bounds=(1, N))
    # eta >= the least mission of a relaxation (planner.bounds.mission): a valid inequality
    least = mission_lower_bound(data).eta_steps if data.options.mission_bound_cut and bounds_hold(data) else 1
    m.tasks__eta = pyo.Var(bounds=(least, N))

    def landed(p, i):
        return m.tasks__bland[p, i] if i >= 1 else 0

    m.tasks__finish_upper = pyo.Constraint(P, range(0, N + 1), rule=lambda _, p, i: (
        m.tasks__theta_finish[p] <= data.bigm_finish() * (1 - landed(p, i)) + i * landed(p, i)))  # (36)
    m.tasks__finish_lower = pyo.Constraint(P, range(0, N + 1), rule=lambda _, p, i: (
        m.tasks__theta_finish[p] >= (i + 1) * (1 - landed(p, i))) if i < N else pyo.Constraint.Skip)  # (37)
    m.tasks__mission_time = pyo.Constraint(P, rule=lambda _, p: m.tasks__eta >= m.tasks__theta_finish[p])  # (38)

    pairs = [(p, q) for p in P for q in P if p < q]
    sep = s.t_separation_steps
    if pairs and sep > 0:
        if s.landing_order == "fixed":
            m.tasks__separation = pyo.Constraint(pairs, rule=lambda _, p, q: (
                m.tasks__theta_finish[p] >= m.tasks__theta_finish[q] + sep))  # (40) as printed
        else:
            big = data.bigm_landing_order()
            m.tasks__p_lands_later = pyo.Var(pairs, domain=pyo.Binary)
            m.tasks__separation_a = pyo.Constraint(pairs, rule=lambda _, p, q: (
                m.tasks__theta_finish[p] - m.tasks__theta_finish[q] >= sep - big * (1 - m.tasks__p_lands_later[p, q])))
            m.tasks__separation_b = pyo.Constraint(pairs, rule=lambda _, p, q: (
                m.tasks__theta_finish[q] - m.tasks__theta_finish[p] >= sep - big * m.tasks__p_lands_later[p, q]))

    m.tasks__btask = pyo.Var(P, tasks, domain=pyo.Binary)
    m.tasks__served_whole = pyo.Constraint(P, tasks, rule=lambda _, p, t: (
        -sum(m.tasks__bwp[p, i, w.index] for w in data.task_waypoints(t) for i in visit_steps[p, w.index])
        <= -len(data.task_waypoints(t)) * m.tasks__btask[p, t]))  # (41)
    m.tasks__one_vehicle = pyo.Constraint(tasks, rule=lambda _, t: sum(m.tasks__btask[p, t] for p in P) == 1)  # (42)
