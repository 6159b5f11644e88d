"""Travel-time cuts: valid inequalities from the speed limit (not in [GJ]; they cut off no plan).

Each axis component of the velocity is at most V_max (the unit axes are among the directions of
(2)), so between a point of one cube and a point of another a vehicle needs at least
T = ceil(max_d (|c1_d - c2_d| - h1 - h2) / (V_max dt)) steps, h the cubes' half-sides (0 for a point).
(a) consecutive waypoints of a task: theta_{w+1} - theta_w >= T (strengthens (35));
(b) from vehicle p's start to waypoint w: sum_i i b_piw >= T(start_p, w) sum_i b_piw;
(c) from waypoint w to the landing cube: theta_finish_p >= sum_i i b_piw + T(w, landing) sum_i b_piw.
"""

from __future__ import annotations

import math

import numpy as np
import pyomo.environ as pyo


def steps_between(a, b, half_a_m, half_b_m, v_max_mps, dt_s) -> int:
    gap = np.max(np.abs(np.asarray(a) - np.asarray(b)) - half_a_m - half_b_m)
    return max(0, int(math.ceil(max(gap, 0.0) / (v_max_mps * dt_s) - 1e-9)))


def add_travel_time_cuts(m, data) -> None:
    s = data.scenario
    P = list(data.vehicles)
    steps = range(1, data.n + 1)
    d = s.waypoint_tolerance_m
    v = max(data.v_max(p) for p in P)

    def theta(w):
        return sum(i * m.tasks__bwp[p, i, w] for p in P for i in steps)

    pairs = []
    for t in range(len(s.tasks)):
        wps = data.task_waypoints(t)
        pairs += [(a.index, b.index, steps_between(a.position_m, b.position_m, d, d, v, s.dt_s)) for a, b in zip(wps, wps[1:])]
    m.cuts__task_legs = pyo.Constraint([(a, b) for a, b, _ in pairs], rule=lambda _, a, b: (
        theta(b) - theta(a) >= max(1, next(t for x, y, t in pairs if (x, y) == (a, b)))))  # (a)

    def visits(p, w):
        return sum(m.tasks__bwp[p, i, w] for i in steps)

    def when(p, w):
        return sum(i * m.tasks__bwp[p, i, w] for i in steps)

    W = [w.index for w in data.waypoints]
    start = {p: s.vehicles[p].initial_position_m for p in P}
    m.cuts__from_start = pyo.Constraint(P, W, rule=lambda _, p, w: (
        when(p, w) >= steps_between(start[p], data.waypoints[w].position_m, 0.0, d, data.v_max(p), s.dt_s) * visits(p, w)))  # (b)
    m.cuts__to_landing = pyo.Constraint(P, W, rule=lambda _, p, w: (
        m.tasks__theta_finish[p] >= when(p, w) + steps_between(data.waypoints[w].position_m, s.landing_m, d, d,
                                                               data.v_max(p), s.dt_s) * visits(p, w)))  # (c)
