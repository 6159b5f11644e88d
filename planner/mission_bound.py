"""A lower bound on the mission time eta from a relaxation of the model, and the visit steps it implies.

Between the visits of two points at steps i < j a vehicle moves dt * (v_i + ... + v_{j-1}); by (2)
every v lies in the speed polytope P = {v : xi_kl . v <= V_max}, and P is convex, so the displacement
divided by (j - i) dt lies in P too:

    j - i >= max_kl xi_kl . (x_j - x_i) / (V_max dt)                                    (L1)

Minimised over the two waypoint cubes (25)-(30) this is a least number of steps per leg, a linear
programme in three variables. A vehicle's itinerary is the start, its tasks' waypoints in some
interleaving that keeps each task's order (35), then the landing cube (32); the least steps over all
interleavings is a shortest path over the tasks' progress counters (a small dynamic programme). Over
every assignment of tasks to vehicles (41)-(42), with landings spread t_separation apart (40), the
least mission is a valid lower bound on eta: terrain, minimum speed, collision and communication are
relaxed, never tightened. ``tasks__eta >= bound`` is then a valid inequality of the model.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.optimize import linprog

from .data import PlannerData

_TOL = 1e-6


def gauge_distance_m(directions: np.ndarray, delta_lo: np.ndarray, delta_hi: np.ndarray) -> float:
    """min over delta in the box [delta_lo, delta_hi] of max_kl xi_kl . delta [m]: the least polytope
    distance between two boxes whose difference set is that box."""
    k = len(directions)
    # variables: delta (3), s; minimise s subject to xi . delta - s <= 0
    cost = np.array([0.0, 0.0, 0.0, 1.0])
    a_ub = np.hstack([directions, -np.ones((k, 1))])
    res = linprog(cost, A_ub=a_ub, b_ub=np.zeros(k),
                  bounds=[*zip(delta_lo, delta_hi), (None, None)], method="highs")
    if res.status != 0:
        raise RuntimeError(f"gauge LP failed: {res.message}")
    return max(float(res.fun), 0.0)


@dataclass(frozen=True)
class MissionBound:
    eta_steps: int                            # least mission time [steps] over all assignments
    assignment: tuple[tuple[int, ...], ...]   # tasks per vehicle of an assignment that attains it
    route_steps: tuple[int, ...]              # least landing step per vehicle for that assignment


class Legs:
    """Least steps (L1) between the points of one vehicle's itinerary."""

    def __init__(self, data: PlannerData, p: int):
        s = data.scenario
        self.xi = data.speed_directions
        self.step_m = data.v_max(p) * s.dt_s
        d = s.waypoint_tolerance_m
        start = np.array(s.vehicles[p].initial_position_m, dtype=float)
        self.boxes = {"start": (start, start)}
        for w in data.waypoints:
            c = np.asarray(w.position_m, dtype=float)
            self.boxes[w.index] = (c - d, c + d)
        land = np.asarray(s.landing_m, dtype=float)
        self.boxes["land"] = (land - d, land + d)
        self._need: dict = {}

    def need(self, a_box, b_box) -> float:
        """Steps at V_max between the nearest points of two boxes ((lo, hi) each), as a fraction."""
        key = tuple(np.concatenate([*a_box, *b_box]).round(6))
        if key not in self._need:
            (a_lo, a_hi), (b_lo, b_hi) = a_box, b_box
            self._need[key] = gauge_distance_m(self.xi, b_lo - a_hi, b_hi - a_lo) / self.step_m
        return self._need[key]

    def box_steps(self, a_box, b_box) -> int:
        """Least steps (L1) between two boxes."""
        return int(math.ceil(self.need(a_box, b_box) - _TOL))

    def steps(self, a, b, at_least: int = 0) -> int:
        """Least steps (L1) between two named points of the itinerary ("start", a waypoint, "land")."""
        return max(self.box_steps(self.boxes[a], self.boxes[b]), at_least)


def _next_visits(seqs, legs: Legs, progress: tuple[int, ...], last):
    """The states an itinerary can move to from (``progress``, ``last``): ((progress, waypoint), least
    steps of the leg) for the next waypoint of each unfinished task; at least one step after the start
    and between waypoints of one task (35)."""
    first = last == "start"
    out = []
    for k, seq in enumerate(seqs):
        if progress[k] < len(seq):
            nxt = seq[progress[k]]
            same_task = progress[k] > 0 and last == seq[progress[k] - 1]
            out.append(((progress[:k] + (progress[k] + 1,) + progress[k + 1:], nxt),
                        legs.steps(last, nxt, at_least=1 if (same_task or first) else 0)))
    return out


def _landing_leg(legs: Legs, last) -> int:
    return legs.steps(last, "land", at_least=1 if last == "start" else 0)


def best_route(data: PlannerData, p: int, tasks: tuple[int, ...], legs: Legs | None = None):
    """The least landing step of vehicle p serving ``tasks`` (over every interleaving that keeps each
    task's waypoint order), by (L1) leg by leg; visits come at step 1 at the earliest. Returns
    (landing step, route) where route lists (waypoint index, least steps of the leg into it), the
    landing last as ("land", steps)."""
    legs = legs or Legs(data, p)
    seqs = [[w.index for w in data.task_waypoints(t)] for t in tasks]

    @lru_cache(maxsize=None)
    def best(progress: tuple[int, ...], last) -> tuple[int, tuple]:
        # least steps from visiting ``last`` (with ``progress`` done) to landing, and the rest of the route
        options = []
        for state, step in _next_visits(seqs, legs, progress, last):
            rest, tail = best(*state)
            options.append((step + rest, ((state[1], step),) + tail))
        if not options:
            step = _landing_leg(legs, last)
            return step, (("land", step),)
        return min(options, key=lambda o: o[0])

    steps, route = best(tuple(0 for _ in seqs), "start")
    return steps, list(route)


def route_steps(data: PlannerData, p: int, tasks: tuple[int, ...], legs: Legs | None = None) -> int:
    """The least landing step of vehicle p serving ``tasks`` (see :func:`best_route`)."""
    return best_route(data, p, tasks, legs)[0]


def landing_spread(route: list[int], separation_steps: int) -> int:
    """The least last landing step when vehicle k lands no earlier than route[k] and landings are
    ``separation_steps`` apart (40): landing in order of readiness is optimal."""
    last = None
    for ready in sorted(route):
        last = ready if last is None else max(ready, last + separation_steps)
    return int(last)


def assignment_bounds(data: PlannerData) -> list[MissionBound]:
    """For every assignment of tasks to vehicles (41)-(42), its least mission; least first."""
    P = list(data.vehicles)
    n_tasks = len(data.scenario.tasks)
    sep = data.scenario.t_separation_steps
    legs = [Legs(data, p) for p in P]
    memo: dict = {}

    def route(p, tasks):
        if (p, tasks) not in memo:
            memo[(p, tasks)] = route_steps(data, p, tasks, legs[p])
        return memo[(p, tasks)]

    out = []
    for assign in itertools.product(P, repeat=n_tasks):
        per = tuple(tuple(t for t in range(n_tasks) if assign[t] == p) for p in P)
        steps = [route(p, per[p]) for p in P]
        out.append(MissionBound(landing_spread(steps, sep), per, tuple(steps)))
    out.sort(key=lambda b: (b.eta_steps, sum(b.route_steps)))
    return out


def mission_lower_bound(data: PlannerData) -> MissionBound:
    """The least eta over every assignment of tasks to vehicles (see the module docstring)."""
    return assignment_bounds(data)[0]


def landing_steps(route: list[int], eta_steps: int, separation_steps: int) -> list[int]:
    """Landing steps, ``separation_steps`` apart (40), the last at ``eta_steps``, each as late as the
    order of readiness allows (vehicle k is ready at ``route[k]``); None if ``eta_steps`` is too short."""
    order = sorted(range(len(route)), key=lambda k: route[k])
    out = [0] * len(route)
    nxt = eta_steps + separation_steps
    for k in reversed(order):
        nxt = nxt - separation_steps
        if nxt < route[k]:
            return None
        out[k] = nxt
    return out


def visit_windows(data: PlannerData, p: int, tasks: tuple[int, ...], land_by: int, legs: Legs | None = None):
    """Steps at which vehicle p can visit each waypoint of ``tasks`` in a plan where it serves exactly
    these tasks and lands by step ``land_by``: {waypoint index or "land": (earliest, latest)}, or None
    when no interleaving fits. By (L1) over every interleaving (a state is the tasks' progress and the
    last point): a visit of w at step i needs a state ending in w with least steps from the start
    f <= i <= land_by - g, g the least steps from that state to landing."""
    legs = legs or Legs(data, p)
    seqs = [[w.index for w in data.task_waypoints(t)] for t in tasks]

    def after(progress, last):
        return _next_visits(seqs, legs, progress, last)

    @lru_cache(maxsize=None)
    def to_land(progress, last) -> int:
        nxt = after(progress, last)
        if not nxt:
            return _landing_leg(legs, last)
        return min(k + to_land(*state) for state, k in nxt)

    start = (tuple(0 for _ in seqs), "start")
    if to_land(*start) > land_by:
        return None
    reach = {start: 0}  # least steps from the start to each state, in order of total progress
    frontier = [start]
    while frontier:
        nxt_frontier = {}
        for state in frontier:
            for nxt, k in after(*state):
                f = reach[state] + k
                if f < reach.get(nxt, 10 ** 9):
                    reach[nxt] = f
                    nxt_frontier[nxt] = True
        frontier = list(nxt_frontier)
    windows: dict = {}
    for (progress, last), f in reach.items():
        if last == "start":
            continue
        g = to_land(progress, last)
        if f + g > land_by:
            continue
        lo, hi = windows.get(last, (10 ** 9, -1))
        windows[last] = (min(lo, f), max(hi, land_by - g))
    done = tuple(len(s) for s in seqs)
    finals = [reach[(done, last)] + to_land(done, last) for (prog, last) in reach if prog == done]
    windows["land"] = (min(finals), land_by)
    return windows
