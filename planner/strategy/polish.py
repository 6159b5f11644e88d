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

import itertools

import numpy as np

from planner.bounds.turns import TurnSearch
from planner.model.clock import now
from planner.model.data import PlannerData
from planner.strategy.candidate import Candidate, candidate_from_values
from planner.strategy.margins import EXACT_LP
from planner.strategy.trajectory import Link, TimedRoute, Visit, plan_trajectories

#: re-linearisations of the trajectory LP at most (each a few hundredths of a second)
POLISH_PASSES = 10
#: re-linearisations per trial of the visit-step descent (the move kept is solved with POLISH_PASSES)
DESCENT_PASSES = 2
#: seconds the visit-step descent may take at most
DESCENT_S = 10.0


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


def _smoothed_candidate(data: PlannerData, routes: list[TimedRoute], reference_m: np.ndarray, links: list[Link],
                        assignment) -> Candidate | None:
    """The trajectory LP for ``routes`` around ``reference_m`` without margins (POLISH_PASSES passes) as
    a candidate of the same assignment; None where the LP finds none."""
    out = plan_trajectories(data, routes, reference_m, links, passes=POLISH_PASSES, margins=EXACT_LP)
    if out is None:
        return None
    lands = [r.landing_step for r in routes]
    return Candidate(np.asarray(out.positions_m), lands, max(lands), assignment)


def polish(data: PlannerData, values: dict, hold_links: bool = True) -> Candidate | None:
    """The plan given as the MILP's variable values with its positions re-planned by the trajectory LP
    for the same timing and (with ``hold_links``) links, around its own positions; None where the LP
    finds none. Without the links HiGHS's completion finds the data's way home or rejects the plan
    (paper-s1's plan: J_acc 57.1 with its links held, 47.6 for the same timing without)."""
    plan = candidate_from_values(data, values)
    routes, links = timing_of_values(data, values)
    return _smoothed_candidate(data, routes, plan.positions, links if hold_links else [], plan.assignment)


def least_turn_routes(data: PlannerData, routes: list[TimedRoute]) -> list[TimedRoute] | None:
    """The same visits in the same order and the same landing steps, at the visit steps that turn
    least by the turns' bound (planner.bounds.turns.TurnSearch.timing); None where a vehicle's
    visits cannot be re-timed so (e.g. two at one step with no room for a step between)."""
    index = {tuple(w.position_m): w.index for w in data.waypoints}
    out = []
    for p, route in enumerate(routes):
        found = TurnSearch(data, p).timing([index[tuple(v.centre_m)] for v in route.visits], route.landing_step)
        if found is None:
            return None
        steps = found[1]
        out.append(TimedRoute([Visit(i, v.centre_m, v.half_m) for i, v in zip(steps, route.visits)], steps[-1]))
    return out


def warped(data: PlannerData, positions_m: np.ndarray, old: list[TimedRoute], new: list[TimedRoute]) -> np.ndarray:
    """The plan's positions (vehicles, N + 1, 3) [m] flown to the new timing: each vehicle's path kept,
    the time between its visits stretched or shrunk piecewise linearly (a reference for the LP)."""
    out = np.array(positions_m, dtype=float)
    steps = np.arange(data.n + 1)
    for p, (a, b) in enumerate(zip(old, new)):
        src = np.interp(steps, [0, *(v.step for v in b.visits), b.landing_step, data.n],
                        [0, *(v.step for v in a.visits), a.landing_step, data.n])
        for d in range(3):
            out[p, :, d] = np.interp(src, steps, positions_m[p, :, d])
    return out


def retimed(data: PlannerData, values: dict) -> Candidate | None:
    """The plan given as the MILP's variable values with each vehicle's visits moved to the steps
    that turn least (:func:`least_turn_routes`, same order and landing steps) and its positions from
    the trajectory LP over its own path so re-timed. The links its data flowed over are not held (they
    belonged to the old timing); HiGHS's completion finds the data's way home or rejects the plan.
    None where the timing or the LP finds nothing. On three-uav's probe plan at its bound: J_acc 87.2
    -> 67.8, and the completion found the data's links."""
    plan = candidate_from_values(data, values)
    routes, _ = timing_of_values(data, values)
    new = least_turn_routes(data, routes)
    if new is None or all([v.step for v in a.visits] == [v.step for v in b.visits] for a, b in zip(routes, new)):
        return None
    return _smoothed_candidate(data, new, warped(data, plan.positions, routes, new), [], plan.assignment)


def unlinked(data: PlannerData, values: dict) -> Candidate | None:
    """:func:`polish` without the links held."""
    return polish(data, values, hold_links=False)


def _moved(route: TimedRoute, first: int, last: int, delta: int) -> TimedRoute | None:
    """``route`` with its visits ``first`` to ``last`` ``delta`` steps later; None where that breaks the
    step order."""
    steps = [v.step for v in route.visits]
    for j in range(first, last + 1):
        steps[j] += delta
    if any(b <= a for a, b in zip([0, *steps], [*steps, route.landing_step])):
        return None
    return TimedRoute([Visit(i, v.centre_m, v.half_m) for i, v in zip(steps, route.visits)], route.landing_step)


def descended(data: PlannerData, values: dict, seconds: float = DESCENT_S, hold_links: bool = False) -> Candidate | None:
    """The plan given as the MILP's variable values with its visit steps moved, one visit or one visit
    and all after or before it, a step earlier or later, while the trajectory LP (no links held, over the path
    re-timed) costs less; each vehicle's landing step stays. Stops after ``seconds``. None where no
    move lowers the cost. With ``hold_links`` the links its data flowed over are held at their steps
    (where the data cannot get home otherwise). On three-uav's re-timed probe plan: J_acc 67.83 ->
    67.19."""
    t0 = now()
    plan = candidate_from_values(data, values)
    routes, links = timing_of_values(data, values)
    links = links if hold_links else []
    first = plan_trajectories(data, routes, plan.positions, links, passes=DESCENT_PASSES, margins=EXACT_LP)
    if first is None:
        return None
    current, reference, cost = routes, np.asarray(first.positions_m), first.acceleration_cost
    improved = True
    while improved and now() - t0 < seconds:
        improved = False
        for p, route in enumerate(current):
            n = len(route.visits)
            # one visit, it and every later one, or it and every earlier one
            spans = [(k, k) for k in range(n)] + [(k, n - 1) for k in range(n - 1)] + [(0, k) for k in range(1, n - 1)]
            for (first, last), delta in itertools.product(spans, (-1, 1)):
                trial_route = _moved(current[p], first, last, delta)
                if trial_route is None or now() - t0 > seconds:
                    continue
                trial = [*current[:p], trial_route, *current[p + 1:]]
                ref = warped(data, reference, current, trial)
                out = plan_trajectories(data, trial, ref, links, passes=DESCENT_PASSES, margins=EXACT_LP)
                if out is not None and out.acceleration_cost < cost - 1e-3:
                    current, reference, cost = trial, np.asarray(out.positions_m), out.acceleration_cost
                    improved = True
    if current is routes:  # no move lowered the cost
        return None
    return _smoothed_candidate(data, current, reference, links, plan.assignment)
