"""Timing of constructed plans: visit and landing steps per vehicle, the reference positions through
them, and reading a plan's timing and links back from its positions."""

from __future__ import annotations

import itertools
import time

import numpy as np
from scipy.optimize import linprog

from planner.bounds.mission import EXACT_STATES, Legs, best_route, progress_states
from planner.model.clock import clock, lp_work_s
from planner.model.data import PlannerData
from planner.strategy.candidate import Candidate
from planner.strategy.geometry import base_in_range, detour_xy, link_need_m, pair_r_con_m
from planner.strategy.margins import (DETOUR_MARGIN_M, IN_RANGE_MARGIN_M, LP_CUBE_MARGIN_M, LP_SPEED_MARGIN,
                                      LP_TERRAIN_MARGIN_M)
from planner.strategy.trajectory import Link, TimedRoute, Visit


def spread(steps: list[int], need: list[float], extra: int, movable: list[bool]) -> list[int] | None:
    """Give ``extra`` steps, one at a time, to the movable leg nearest its speed limit (the largest
    least-steps fraction ``need`` per step); None when no leg may move."""
    steps = list(steps)
    choices = [k for k in range(len(steps)) if movable[k]]
    for _ in range(extra):
        if not choices:
            return None
        k = max(choices, key=lambda j: _load(need[j], steps[j]))
        steps[k] += 1
    return steps


def _load(need: float, steps: int) -> float:
    """A leg's least-steps fraction per step; a leg of no steps (two waypoints in one place, as adjacent
    spans' shared tower) is full where it needs any, and empty where it needs none."""
    if steps > 0:
        return need / steps
    return float("inf") if need > 0 else 0.0


def centre_m(data: PlannerData, point) -> np.ndarray:
    """The centre of a named itinerary point: a waypoint index or "land" [m]."""
    if point == "land":
        return np.asarray(data.scenario.landing_m, dtype=float)
    return np.asarray(data.waypoints[point].position_m, dtype=float)


#: the terrain's room [m] above the LP's own margin that a cube's centre must have to serve as its
#: reference position; where it has less, the cube's point farthest above the TIN does
CENTRE_ROOM_M = 2.0
#: points along each side of a cube's square searched for that point
REFERENCE_SAMPLES = 9


def reference_m(data: PlannerData, point) -> np.ndarray:
    """Where reference tracks pass through a named itinerary point: its cube's centre, or where the
    TIN leaves the centre too little room below the cube's top for the trajectory LP's terrain rows
    (conservative planes over a trust square around the reference: a landing site 1 m short of
    TIN + d_TIN at its centre made every timing of a generated scenario infeasible), the point of the
    cube's square, within the LP's cube margin, with the lowest TIN under it (the centre's height).
    Memoised per ``data``."""
    memo = data.derived.setdefault("reference_m", {})
    if point in memo:
        return memo[point]
    c = centre_m(data, point)
    s = data.scenario
    top = c[2] + s.waypoint_tolerance_m - LP_CUBE_MARGIN_M
    need = s.terrain_clearance_m + LP_TERRAIN_MARGIN_M + CENTRE_ROOM_M
    out = c
    if float(data.tin.height_at(np.array([c[0]]), np.array([c[1]]))[0]) + need > top:
        half = s.waypoint_tolerance_m - LP_CUBE_MARGIN_M
        side = np.linspace(-half, half, REFERENCE_SAMPLES)
        gx, gy = (g.ravel() for g in np.meshgrid(c[0] + side, c[1] + side))
        k = int(np.argmin(data.tin.height_at(gx, gy)))
        out = np.array([gx[k], gy[k], c[2]])
    memo[point] = out
    return out


def timed_visits(data: PlannerData, timed: list[tuple[object, int]]) -> TimedRoute:
    """The trajectory LP's route for a timed itinerary [(point, step)] ending with ("land", step);
    entries whose point is not a waypoint index (relay visits) are left out."""
    d = data.scenario.waypoint_tolerance_m
    visits = [Visit(i, tuple(centre_m(data, point)), d) for point, i in timed if isinstance(point, (int, np.integer))]
    return TimedRoute(visits, timed[-1][1])


def reference_track(data: PlannerData, p: int, events: list[tuple[int, np.ndarray]]) -> np.ndarray:
    """Positions (N + 1, 3) through (step, point) events, held after the last. A leg too slow for the
    minimum speed zig-zags across its line (a step of at least 1.5 V_min dt), so that the trajectory
    LP's minimum-speed directions alternate."""
    N = data.n
    s = data.scenario
    hop = 1.5 * data.v_min(p) * s.dt_s
    pts = [(0, np.asarray(s.vehicles[p].initial_position_m, dtype=float))] + sorted(events, key=lambda e: e[0])
    out = np.empty((N + 1, 3))
    for (i0, a), (i1, b) in zip(pts, pts[1:]):
        if i1 - i0 >= 2 and s.no_fly_zones:
            corners = _around_zones(data, a, b)
            if corners:  # around a no-fly zone: the steps spread over the way round by arc length
                out[i0:min(i1, N) + 1] = _along(np.vstack([a, *corners, b]), i1 - i0)[:min(i1, N) + 1 - i0]
                continue
        n = max(i1 - i0, 1)
        line = b - a
        length = float(np.sqrt(line @ line))
        across = np.array([-line[1], line[0], 0.0])
        width = float(np.sqrt(across @ across))
        across = across / width if width > 1e-9 else np.array([1.0, 0.0, 0.0])
        k = np.arange(i0, min(i1, N) + 1)
        out[k] = a + np.outer((k - i0) / n, line)
        if length / n < hop:  # slow: zig-zag across the line between the events
            inner = k[(k > i0) & (k < i1)]
            out[inner] += np.outer(np.where((inner - i0) % 2 == 1, 1.0, -1.0) * (hop / 2), across)
    out[min(pts[-1][0], N):] = pts[-1][1]
    return out


def _around_zones(data: PlannerData, a: np.ndarray, b: np.ndarray) -> list[np.ndarray]:
    """Corner points (3-D, heights interpolated) of the way from a to b around the no-fly zones whose
    height range the leg overlaps (the first zone met; the LP holds the rest)."""
    for zone in data.scenario.no_fly_zones:
        if max(a[2], b[2]) < zone.z_min_m or min(a[2], b[2]) > zone.z_max_m:
            continue
        corners = detour_xy(a[:2], b[:2], np.asarray(zone.polygon_m), DETOUR_MARGIN_M)
        if corners:
            xy = [a[:2], *corners, b[:2]]
            arc = np.cumsum([0.0] + [float(np.linalg.norm(q - p)) for p, q in zip(xy, xy[1:])])
            return [np.array([c[0], c[1], a[2] + (b[2] - a[2]) * t / arc[-1]]) for c, t in zip(corners, arc[1:-1])]
    return []


def _along(line: np.ndarray, steps: int) -> np.ndarray:
    """``steps`` + 1 points evenly spaced by arc length along a polyline (points, 3)."""
    seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    at = np.linspace(0.0, arc[-1], steps + 1)
    return np.stack([np.interp(at, arc, line[:, d]) for d in range(3)], axis=1)


def timed_reference(data: PlannerData, p: int, timed) -> np.ndarray:
    """:func:`reference_track` through a timed itinerary's named points (:func:`reference_m`)."""
    return reference_track(data, p, [(i, reference_m(data, pt)) for pt, i in timed])


class SafeLegs(Legs):
    """Least steps (L1) between the points of one vehicle's itinerary as the trajectory LP holds them:
    waypoint and landing cubes shrunk by its cube margin, V_max lowered by its speed margin. A timing
    with these steps leaves the LP room; the mission bound keeps the exact :class:`Legs`."""

    def __init__(self, data: PlannerData, p: int):
        super().__init__(data, p)
        self.step_m *= 1 - LP_SPEED_MARGIN
        for key, (lo, hi) in self.boxes.items():
            if key != "start":
                self.boxes[key] = (lo + LP_CUBE_MARGIN_M, hi - LP_CUBE_MARGIN_M)
        #: the zig-zag's hop [m] (reference_track): a leg of one step must fly at least this far
        self.hop_m = 1.5 * data.v_min(p) * data.scenario.dt_s

    def steps(self, a, b, at_least: int = 0) -> int:
        """As :meth:`Legs.steps`, but a leg of one step whose boxes' farthest points are closer than
        the zig-zag's hop takes two: flown at the minimum speed, one step leaves the box it must
        reach (the same tower twice, two waypoints a few metres apart), and the LP's minimum-speed
        direction along a leg of no length is none; over two steps the reference goes out and back."""
        least = super().steps(a, b, at_least)
        if least != 1 or self.hop_m <= 0:
            return least
        (a_lo, a_hi), (b_lo, b_hi) = self.boxes[a], self.boxes[b]
        farthest = np.maximum(np.abs(b_hi - a_lo), np.abs(a_hi - b_lo))
        return 2 if float(np.sqrt(farthest @ farthest)) < self.hop_m else 1


def safe_legs(data: PlannerData, p: int) -> SafeLegs:
    """Vehicle p's :class:`SafeLegs`, made once per ``data``."""
    legs = data.derived.setdefault("safe_legs", {})
    if p not in legs:
        legs[p] = SafeLegs(data, p)
    return legs[p]


def safe_route(data: PlannerData, p: int, route) -> list[tuple[object, int]]:
    """A route [(point, least steps)] with each leg's steps raised to what the LP needs (SafeLegs)."""
    legs = safe_legs(data, p)
    prev = ["start"] + [point for point, _ in route[:-1]]
    return [(b, max(k, legs.steps(a, b))) for a, (b, k) in zip(prev, route)]


def _chain_feasible(legs: Legs, points: list, steps: list[int]) -> bool:
    """Whether one point in each of ``points``' boxes (after the start) is reached within ``steps``
    steps of the one before at the legs' speed, all at once (a linear programme: a leg's far end is
    its next leg's near end, which the least steps per leg, each between whole boxes, leave free)."""
    xi, m = legs.xi, len(points)
    start = legs.boxes["start"][0]
    rows, rhs = [], []
    for i in range(m):
        for k in range(len(xi)):
            row = np.zeros(3 * m)
            row[3 * i:3 * i + 3] = xi[k]
            if i > 0:
                row[3 * i - 3:3 * i] = -xi[k]
            rows.append(row)
            rhs.append(legs.step_m * steps[i] + (float(xi[k] @ start) if i == 0 else 0.0))
    bounds = [(float(lo[d]), float(hi[d])) for pt in points for lo, hi in [legs.boxes[pt]] for d in range(3)]
    a = np.array(rows)
    wall = time.perf_counter()
    res = linprog(np.zeros(3 * m), A_ub=a, b_ub=np.array(rhs) + 1e-7, bounds=bounds, method="highs")
    clock().charge(lp_work_s(int(np.count_nonzero(a)), int(getattr(res, "nit", 0) or 0)), "lp", time.perf_counter() - wall,
                   nonzero_iterations=float(np.count_nonzero(a)) * float(getattr(res, "nit", 0) or 0),
                   nonzeros=float(np.count_nonzero(a)))
    return res.status == 0


#: steps a leg may be raised by to make its route's chain feasible (beyond: the route as it was)
MAX_CHAIN_RAISE = 8


def chained(data: PlannerData, p: int, route) -> list[tuple[object, int]]:
    """A route [(point, least steps)] whose legs, each least between whole boxes (SafeLegs), cannot
    all be flown at once: each leg, first to last, raised by the fewest steps that let the route up
    to it be flown (:func:`_chain_feasible`; the trajectory LP is infeasible for a timing that is
    not). Seen on a generated scenario: every timing at the routes' least steps, and one step above,
    infeasible, so that no start came at all."""
    legs = safe_legs(data, p)
    points = [point for point, _ in route]
    steps = [k for _, k in route]
    if _chain_feasible(legs, points, steps):
        return list(route)
    for j in range(len(route)):
        raised = 0
        while not _chain_feasible(legs, points[:j + 1], steps[:j + 1]):
            if raised == MAX_CHAIN_RAISE:
                return list(route)
            steps[j] += 1
            raised += 1
    return list(zip(points, steps))


def route_legs(data: PlannerData, p: int, route) -> tuple[list[int], list[float]]:
    """Least steps and least-steps fractions (at the LP's speed, SafeLegs) of each leg of a route
    [(point, least steps)]."""
    legs = safe_legs(data, p)
    prev = ["start"] + [point for point, _ in route[:-1]]
    need = [legs.need(legs.boxes[a], legs.boxes[b]) for a, (b, _) in zip(prev, route)]
    return [k for _, k in route], need


def task_route(data: PlannerData, legs: Legs, order) -> list[tuple[object, int]]:
    """The route through ``order``'s tasks one after the other: [(point, least steps of the leg)].

    A leg between two tasks may take no step (adjacent spans' shared tower) without communication;
    with it, one task's sensing window ends at its last visit and the next one's begins at its first,
    and a vehicle serves one task at a time (44)-(45): the next task's first visit comes a step later."""
    between_tasks = 1 if data.scenario.communication is not None else 0
    out, last = [], "start"
    for t in order:
        for k, w in enumerate(data.task_waypoints(t)):
            least = 1 if (k > 0 or last == "start") else between_tasks
            out.append((w.index, legs.steps(last, w.index, at_least=least)))
            last = w.index
    out.append(("land", legs.steps(last, "land", at_least=1 if last == "start" else 0)))
    return out


#: tasks of one vehicle up to which every order of them is tried (6! = 720 orders)
ALL_ORDERS_UP_TO = 6


def vehicle_route(data: PlannerData, p: int, tasks: tuple[int, ...]) -> tuple[int, list]:
    """Vehicle p's route for ``tasks``: (least landing step, [(point, least steps of the leg)]), the
    steps those the trajectory LP needs (:class:`SafeLegs`, raised where the legs cannot all be
    flown at once: :func:`chained`), memoised per ``data``.

    Without communication, the least route over every interleaving (planner.bounds.mission) where its
    DP is small enough. With communication, or where the DP is too large, the tasks one after the
    other (every order up to ALL_ORDERS_UP_TO tasks, else nearest next): a vehicle senses from a
    task's first waypoint to its last (44), so an interleaved route senses, and needs a way home for
    its data, all the way through the tasks it interleaves."""
    memo = data.derived.setdefault("vehicle_route", {})
    key = (p, tuple(tasks))
    if key not in memo:
        _, route = _vehicle_route(data, p, tuple(tasks))
        route = chained(data, p, route)
        memo[key] = sum(k for _, k in route), route
    return memo[key]


def _vehicle_route(data, p, tasks):
    if data.scenario.communication is None and progress_states(data, tasks) <= EXACT_STATES:
        route = safe_route(data, p, best_route(data, p, tasks)[1])
        return sum(k for _, k in route), route
    legs = safe_legs(data, p)
    if len(tasks) <= ALL_ORDERS_UP_TO:
        routes = (task_route(data, legs, order) for order in itertools.permutations(tasks))
        route = min(routes, key=lambda r: sum(k for _, k in r))
        return sum(k for _, k in route), route
    order, last, left = [], "start", list(tasks)
    while left:
        t = min(left, key=lambda t: legs.steps(last, data.task_waypoints(t)[0].index))
        order.append(t)
        left.remove(t)
        last = data.task_waypoints(t)[-1].index
    route = task_route(data, legs, order)
    return sum(k for _, k in route), route


def timed_route(data: PlannerData, p: int, tasks: tuple[int, ...], land_step: int, route=None):
    """Vehicle p's route for ``tasks`` (:func:`vehicle_route` by default, or ``route`` [(point, least
    steps)]), landing at ``land_step``: [(point, step)] or None when it cannot land that early."""
    if route is None:
        _, route = vehicle_route(data, p, tasks)
    least, need = route_legs(data, p, route)
    if sum(least) > land_step:
        return None
    steps = spread(least, need, land_step - sum(least), [True] * len(route))
    return [(point, int(i)) for (point, _), i in zip(route, np.cumsum(steps))]


def sensing_steps(timed: list[tuple[object, int]], data: PlannerData) -> list[int]:
    """Steps at which a vehicle with this timed route senses (44): first to last waypoint of each task."""
    by_task: dict = {}
    for point, i in timed:
        if isinstance(point, (int, np.integer)):
            by_task.setdefault(data.waypoints[point].task, []).append(i)
    return sorted({i for steps in by_task.values() for i in range(min(steps), max(steps) + 1)})


def runs(steps: list[int]) -> list[list[int]]:
    """Consecutive runs of sorted steps."""
    out: list[list[int]] = []
    for i in steps:
        if out and out[-1][-1] == i - 1:
            out[-1].append(i)
        else:
            out.append([i])
    return out


#: most vehicles in a relay chain between a server and a base station
MAX_CHAIN = 2


def path_home(data: PlannerData, positions_m: np.ndarray, p: int, step: int, r_con_m=None,
              margin_m: float = IN_RANGE_MARGIN_M, max_relays: int = MAX_CHAIN) -> list[Link] | None:
    """The links (57) of the shortest way from vehicle p to a base station at ``step``: direct, or
    through up to ``max_relays`` other vehicles each in range of the next (breadth first; positions
    (vehicles, N + 1, 3)); None where there is none within R_con - margin."""
    frontier = [(p, [])]
    seen = {p}
    for _ in range(max_relays + 1):
        nxt = []
        for a, path in frontier:
            b = base_in_range(data, a, positions_m[a, step], step, r_con_m, margin_m)
            if b is not None:
                return path + [Link(step, a, b)]
            for q in data.vehicles:
                if q in seen:
                    continue
                r = pair_r_con_m(data, a, q, step, r_con_m)
                if link_need_m(data, positions_m[a, step], positions_m[q, step]) <= r - margin_m:
                    seen.add(q)
                    nxt.append((q, path + [Link(step, a, q)]))
        frontier = nxt
    return None


def candidate_timing(data: PlannerData, candidate: Candidate, r_con_m=None):
    """The timed routes of a plan and the links (57) its data use at each sensing step, judged with
    ``r_con_m`` (the data's by default): (routes, links) or None where a visit is not found or a
    sensing step has no way home (direct or relayed) and the data cannot be stored (t_delay 0)."""
    s = data.scenario
    pos = candidate.positions
    d = s.waypoint_tolerance_m
    routes, links = [], []
    for p, tasks in enumerate(candidate.assignment):
        timed, after = [], 0
        for t in tasks:
            for w in data.task_waypoints(t):
                inside = [i for i in range(after + 1, data.n + 1)
                          if np.all(np.abs(pos[p, i] - np.asarray(w.position_m)) <= d + 1e-6)]
                if not inside:
                    return None
                timed.append((w.index, inside[0]))
                after = inside[0]
        timed.append(("land", candidate.landing_steps[p]))
        routes.append(timed_visits(data, timed))
        if s.communication is None:
            continue
        for i in sensing_steps(timed, data):
            path = path_home(data, pos, p, i, r_con_m)
            if path is None:
                if s.t_delay_steps > 0:
                    continue  # stored and ferried; the construction checked that it arrives in time
                return None
            links += path
    return routes, list(dict.fromkeys(links))
