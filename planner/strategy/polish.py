"""A plan of the MILP made smoother: its timing and its data's links kept, its positions from the
trajectory LP, which minimises the acceleration cost (7)-(9) for that timing.

An assignment probe (planner.strategy.probes) asks HiGHS for any plan that lands by a step, so the
plan it finds flies wherever feasibility left it: on three-uav at its bound (24 steps) J_acc was
275.5, and 46 s of HiGHS with the timing binaries fixed lowered it by nothing. The trajectory LP over
the same visit and landing steps, holding every link the plan's data flowed over (57), took it to
91.5 in 0.2 s. The plan lies on the MILP's limits (its legs at their least steps, its visits on the
faces of their cubes), so the LP runs without margins (``EXACT_LP``); HiGHS's completion is the check.
"""

from __future__ import annotations

import numpy as np

from ..data import PlannerData
from .candidate import Candidate, candidate_from_values
from .margins import EXACT_LP
from .trajectory import Link, TimedRoute, Visit, plan_trajectories

#: re-linearisations of the trajectory LP at most (each a few hundredths of a second)
POLISH_PASSES = 10


def timing_of_values(data: PlannerData, values: dict) -> tuple[list[TimedRoute], list[Link]]:
    """The timed routes (visit and landing steps) of a plan given as the MILP's variable values
    (name -> value), and the links (57) its data flow over: every (step, sender, receiver) with a
    positive rate (47)."""
    s = data.scenario
    N = data.n
    routes = []
    for p in data.vehicles:
        landed = [i for i in range(1, N + 1) if (values.get(f"tasks__bland[{p},{i}]") or 0.0) > 0.5]
        visits = [Visit(i, tuple(w.position_m), s.waypoint_tolerance_m) for i in range(1, N + 1)
                  for w in data.waypoints if (values.get(f"tasks__bwp[{p},{i},{w.index}]") or 0.0) > 0.5]
        routes.append(TimedRoute(visits, min(landed) if landed else N))
    links = set()
    for name, value in values.items():
        if name.startswith("dataflow__c[") and value is not None and value > 1e-6:
            a, b, i = (int(k) for k in name[name.index("[") + 1:-1].split(",")[:3])
            links.add(Link(i, a, b))
    return routes, sorted(links, key=lambda lk: (lk.step, lk.a, lk.b))


def polish(data: PlannerData, values: dict) -> Candidate | None:
    """The plan given as the MILP's variable values with its positions re-planned by the trajectory LP
    for the same timing and links, around its own positions; None where the LP finds none."""
    plan = candidate_from_values(data, values)
    routes, links = timing_of_values(data, values)
    out = plan_trajectories(data, routes, plan.positions, links, passes=POLISH_PASSES, margins=EXACT_LP)
    if out is None:
        return None
    lands = [r.landing_step for r in routes]
    return Candidate(np.asarray(out.positions_m), lands, max(lands), plan.assignment)
