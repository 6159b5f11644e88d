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

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from planner.errors import SolverError
from planner.model.data import PlannerData

_TOL = 1e-6
#: progress vectors of one task set up to which its least route is the exact interleaving DP
EXACT_STATES = 4096
#: assignments up to which every one is evaluated (|P|^|T|; 4 UAVs x 10 tasks is 1 048 576)
MAX_ASSIGNMENTS = 2_000_000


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
        raise SolverError(f"gauge LP failed: {res.message}")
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
        self._gauge_m = data.derived.setdefault("gauge_m", {})  # shared by every vehicle of these data
        self._named: dict = {}

    def need(self, a_box, b_box) -> float:
        """Steps at V_max between the nearest points of two boxes ((lo, hi) each), as a fraction."""
        (a_lo, a_hi), (b_lo, b_hi) = a_box, b_box
        lo, hi = b_lo - a_hi, b_hi - a_lo
        key = tuple(np.concatenate([lo, hi]).round(6))
        if key not in self._gauge_m:
            self._gauge_m[key] = gauge_distance_m(self.xi, lo, hi)
        return self._gauge_m[key] / self.step_m

    def box_steps(self, a_box, b_box) -> int:
        """Least steps (L1) between two boxes."""
        return int(math.ceil(self.need(a_box, b_box) - _TOL))

    def steps(self, a, b, at_least: int = 0) -> int:
        """Least steps (L1) between two named points of the itinerary ("start", a waypoint, "land")."""
        key = (a, b)
        if key not in self._named:
            self._named[key] = self.box_steps(self.boxes[a], self.boxes[b])
        return max(self._named[key], at_least)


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


class RouteDP:
    """Vehicle p's least steps to landing from each state of an itinerary, memoised for every set of
    tasks at once. A state is (progress, last): progress counts the visited waypoints of every task of
    the scenario, and a task the vehicle does not serve counts as done, so the steps from a state to
    the landing depend on the state alone and every task set shares the states it reaches.

    Past the start, a state's steps to the landing depend on the vehicle only through its step at
    V_max (the legs join waypoint and landing cubes, the same for every vehicle): vehicles of one
    speed share those states' memo (``data.derived["route_memo"]``), and only the states at their
    own start are theirs. Six UAVs of one speed (``jacksboro-two-lines``) walk the DP once, not six
    times (33.8 s to 9.2 s), with the same values."""

    def __init__(self, data: PlannerData, p: int):
        self.legs = Legs(data, p)
        self.seqs = [[w.index for w in data.task_waypoints(t)] for t in range(len(data.scenario.tasks))]
        self._memo: dict = {}  # the states at this vehicle's start
        self._shared = data.derived.setdefault("route_memo", {}).setdefault(round(self.legs.step_m, 9), {})

    def _memo_of(self, last) -> dict:
        return self._memo if last == "start" else self._shared

    def start(self, tasks) -> tuple:
        own = set(tasks)
        return tuple(0 if t in own else len(seq) for t, seq in enumerate(self.seqs)), "start"

    def after(self, progress, last):
        return _next_visits(self.seqs, self.legs, progress, last)

    def to_land(self, progress, last) -> int:
        """Least steps from visiting ``last`` with ``progress`` done to the landing."""
        key, memo = (progress, last), self._memo_of(last)
        if key not in memo:
            best = None
            for state, step in self.after(progress, last):
                value = step + self.to_land(*state)
                if best is None or value < best[0]:
                    best = (value, state, step)
            memo[key] = best or (_landing_leg(self.legs, last), None, None)
        return memo[key][0]

    def route(self, tasks) -> tuple[int, list]:
        """(least landing step, [(waypoint index, least steps of the leg into it)] + [("land", steps)])."""
        state = self.start(tasks)
        total = self.to_land(*state)
        out = []
        while True:
            _, nxt, step = self._memo_of(state[1])[state]
            if nxt is None:
                out.append(("land", _landing_leg(self.legs, state[1])))
                return total, out
            out.append((nxt[1], step))
            state = nxt


def route_dp(data: PlannerData, p: int) -> RouteDP:
    """Vehicle p's :class:`RouteDP`, made once per ``data`` (kept in ``data.derived``)."""
    dps = data.derived.setdefault("route_dp", {})
    if p not in dps:
        dps[p] = RouteDP(data, p)
    return dps[p]


def best_route(data: PlannerData, p: int, tasks: tuple[int, ...]):
    """The least landing step of vehicle p serving ``tasks`` (over every interleaving that keeps each
    task's waypoint order), by (L1) leg by leg; visits come at step 1 at the earliest. Returns
    (landing step, route) where route lists (waypoint index, least steps of the leg into it), the
    landing last as ("land", steps)."""
    return route_dp(data, p).route(tasks)


def route_steps(data: PlannerData, p: int, tasks: tuple[int, ...]) -> int:
    """The least landing step of vehicle p serving ``tasks`` (see :func:`best_route`)."""
    return best_route(data, p, tasks)[0]


def progress_states(data: PlannerData, tasks) -> int:
    """How many progress vectors the interleaving DP of ``tasks`` has: prod (waypoints + 1)."""
    return math.prod(len(data.task_waypoints(t)) + 1 for t in tasks)


def landing_spread(route: list[int], separation_steps: int) -> int:
    """The least last landing step when vehicle k lands no earlier than route[k] and landings are
    ``separation_steps`` apart (40): landing in order of readiness is optimal."""
    last = None
    for ready in sorted(route):
        last = ready if last is None else max(ready, last + separation_steps)
    return int(last)


class RouteTable:
    """Vehicle p's least landing step (L1) for every set of tasks, memoised by bit mask.

    Up to ``EXACT_STATES`` progress vectors a set gets the exact interleaving DP (:func:`best_route`).
    A larger set gets the largest value over the sets with one task fewer: removing a task's visits
    from a plan leaves a plan for the rest (each remaining leg still joins points of the same boxes,
    so (L1) holds for it), hence that maximum is a valid lower bound too. The cost is then polynomial
    in the tasks a vehicle serves for each set: at most EXACT_STATES x tasks DP transitions.
    """

    def __init__(self, data: PlannerData, p: int):
        self.data = data
        self.p = p
        self._lower: dict[int, int] = {}

    def exact(self, tasks) -> bool:
        return progress_states(self.data, tasks) <= EXACT_STATES

    def lower(self, mask: int) -> int:
        if mask not in self._lower:
            tasks = tasks_of(mask)
            if self.exact(tasks):
                value = route_steps(self.data, self.p, tasks)
            else:
                value = max(self.lower(mask & ~(1 << t)) for t in tasks)
            self._lower[mask] = value
        return self._lower[mask]


def tasks_of(mask: int) -> tuple[int, ...]:
    return tuple(t for t in range(mask.bit_length()) if mask >> t & 1)


def _spread_rows(ready: np.ndarray, separation_steps: int) -> np.ndarray:
    """:func:`landing_spread` for each row of ``ready`` (assignments, vehicles)."""
    ready = np.sort(ready, axis=1)
    last = ready[:, 0].copy()
    for k in range(1, ready.shape[1]):
        last = np.maximum(ready[:, k], last + separation_steps)
    return last


class AssignmentRanking:
    """Every assignment of tasks to vehicles (41)-(42) with its least mission, least first (ties by
    the sum of the vehicles' least landing steps), evaluated vectorised over all |P|^|T| of them;
    MissionBound objects are made as they are iterated. Past ``MAX_ASSIGNMENTS`` only the coarse
    bound is kept (``exhaustive`` is False): every task needs some vehicle, every vehicle lands."""

    def __init__(self, data: PlannerData):
        P = len(data.vehicles)
        T = len(data.scenario.tasks)
        sep = data.scenario.t_separation_steps
        self.tables = [RouteTable(data, p) for p in data.vehicles]
        self.exhaustive = P ** T <= MAX_ASSIGNMENTS
        if not self.exhaustive:
            single = max((min(tb.lower(1 << t) for tb in self.tables) for t in range(T)), default=0)
            empty = landing_spread([tb.lower(0) for tb in self.tables], sep)
            self._eta = np.array([max(single, empty)])
            self._assign = None
            self._order = np.array([0])
            return
        table = np.array([[tb.lower(mask) for mask in range(1 << T)] for tb in self.tables], dtype=np.int64)
        codes = np.arange(P ** T, dtype=np.int64)
        assign = np.empty((P ** T, T), dtype=np.int8)
        for t in reversed(range(T)):  # the order of itertools.product: task 0 the slowest digit
            assign[:, t] = codes % P
            codes //= P
        bits = (1 << np.arange(T, dtype=np.int64))
        masks = np.stack([((assign == p) * bits).sum(axis=1) for p in range(P)], axis=1)
        ready = table[np.arange(P)[None, :], masks]
        self._masks = masks
        self._eta = _spread_rows(ready, sep)
        self._ready = ready
        self._assign = assign
        self._order = np.lexsort((ready.sum(axis=1), self._eta))

    def __len__(self) -> int:
        return len(self._order)

    def masks_up_to(self, eta_steps: int) -> np.ndarray:
        """The task bit masks per vehicle (assignments, vehicles) of every assignment whose least
        mission is at most ``eta_steps`` (exhaustive rankings only)."""
        return self._masks[self._eta <= eta_steps]

    def _bound(self, k: int) -> MissionBound:
        i = int(self._order[k])
        if self._assign is None:
            return MissionBound(int(self._eta[0]), (), ())
        row = self._assign[i]
        per = tuple(tuple(int(t) for t in np.flatnonzero(row == p)) for p in range(len(self.tables)))
        return MissionBound(int(self._eta[i]), per, tuple(int(r) for r in self._ready[i]))

    def __getitem__(self, k: int) -> MissionBound:
        return self._bound(k)

    def __iter__(self):
        if self._assign is None:
            return iter(())
        return (self._bound(k) for k in range(len(self._order)))

    @property
    def least_eta_steps(self) -> int:
        return int(self._eta[self._order[0]])


def assignment_bounds(data: PlannerData) -> AssignmentRanking:
    """Every assignment's least mission, least first (:class:`AssignmentRanking`), computed once per
    ``data`` (kept in ``data.derived``)."""
    if "assignment_ranking" not in data.derived:
        data.derived["assignment_ranking"] = AssignmentRanking(data)
    return data.derived["assignment_ranking"]


def bounds_hold(data: PlannerData) -> bool:
    """Whether the itineraries above cover every plan of the model: they visit every waypoint before
    the landing, but a landed vehicle still "visits" a waypoint whose cube (25)-(30) holds its parked
    position, at any later step. Where a waypoint cube meets the landing cube that can land a plan
    earlier than every itinerary (two waypoints of one task at the landing site, one step apart, the
    second after the landing), so the bounds on eta and J (planner.bounds.turns), and the
    assignment probes that skip assignments by them, are not used there."""
    reach = 2.0 * data.scenario.waypoint_tolerance_m
    land = np.asarray(data.scenario.landing_m, dtype=float)
    return all(np.max(np.abs(np.asarray(w.position_m, dtype=float) - land)) > reach for w in data.waypoints)


def mission_lower_bound(data: PlannerData) -> MissionBound:
    """The least eta over every assignment of tasks to vehicles (see the module docstring)."""
    ranking = assignment_bounds(data)
    return ranking[0]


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


def visit_windows(data: PlannerData, p: int, tasks: tuple[int, ...], land_by: int):
    """Steps at which vehicle p can visit each waypoint of ``tasks`` in a plan where it serves exactly
    these tasks and lands by step ``land_by``: {waypoint index or "land": (earliest, latest)}, or None
    when no interleaving fits. By (L1) over every interleaving (a state is the tasks' progress and the
    last point): a visit of w at step i needs a state ending in w with least steps from the start
    f <= i <= land_by - g, g the least steps from that state to landing. Past EXACT_STATES progress
    vectors only the landing is bounded (by :class:`RouteTable`): every visit by ``land_by``."""
    seqs = [[w.index for w in data.task_waypoints(t)] for t in tasks]
    if progress_states(data, tasks) > EXACT_STATES:  # too many states: only the landing deadline
        least = RouteTable(data, p).lower(sum(1 << t for t in tasks))
        if least > land_by:
            return None
        return {**{w: (1, land_by) for seq in seqs for w in seq}, "land": (least, land_by)}
    dp = route_dp(data, p)
    start = dp.start(tasks)
    if dp.to_land(*start) > land_by:
        return None
    reach = {start: 0}  # least steps from the start to each state, in order of total progress
    frontier = [start]
    while frontier:
        nxt_frontier = {}
        for state in frontier:
            for nxt, k in dp.after(*state):
                f = reach[state] + k
                if f < reach.get(nxt, 10 ** 9):
                    reach[nxt] = f
                    nxt_frontier[nxt] = True
        frontier = list(nxt_frontier)
    windows: dict = {}
    for (progress, last), f in reach.items():
        if last == "start":
            continue
        g = dp.to_land(progress, last)
        if f + g > land_by:
            continue
        lo, hi = windows.get(last, (10 ** 9, -1))
        windows[last] = (min(lo, f), max(hi, land_by - g))
    done = tuple(len(seq) for seq in dp.seqs)
    finals = [f + dp.to_land(prog, last) for (prog, last), f in reach.items() if prog == done]
    windows["land"] = (min(finals), land_by)
    return windows
