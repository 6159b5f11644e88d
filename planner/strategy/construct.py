"""A constructed, communication-aware plan to start the MILP from, by simulating the flight.

Assignments come least mission first from planner.strategy.routing, each with its least route's task
order and then the other orders of each vehicle's tasks (at most ORDERS_PER_ASSIGNMENT in all); for
each, the vehicles' itineraries are simulated step by step: straight legs at 0.95 V_max, lifted over the TIN with a bounded climb gradient, every waypoint
reached exactly at a step, slow legs or zig-zag loiters (at least V_min) where a vehicle must wait.
A task out of the base station's range (R_con) is served while another vehicle loiters at a relay
point within range of both; the data then flow through it within the step (valid for any t_delay).
With t_delay > 0 plans without relays are tried too: the data are stored and ferried into range,
kept when every message can reach a base within t_delay (``ferry_deliverable``).
Landings are spread t_separation apart. Candidates are checked for box, terrain, speed and collision
and returned best first; the MILP then completes the binaries with the positions fixed.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from planner.model.data import PlannerData
from planner.strategy.budget import Budget
from planner.strategy.candidate import Candidate
from planner.strategy.ferry import ferry_deliverable
from planner.strategy.geometry import box_bounds, polytope_range
from planner.strategy.margins import SIMULATION_RANGE_MARGIN_M
from planner.strategy.relays import relay_deliverable
from planner.strategy.routing import ranked_assignments
from planner.strategy.timing import vehicle_route

SPEED_FRACTION = 0.99     # of the speed polytope (2) on transit legs
TERRAIN_MARGIN_M = 5.0    # above TIN + d_TIN
CLIMB_GRADIENT = 0.6      # largest |dz / dxy| of the lifted legs
LOITER_HALF_M = 20.0      # zig-zag half-width: 40 m a step = 8 m/s at dt = 5 s
#: task orders simulated per assignment at most (the least route's first)
ORDERS_PER_ASSIGNMENT = 24


class _Mover:
    """One vehicle's positions, step by step."""

    def __init__(self, data: PlannerData, p: int):
        self.data = data
        self.p = p
        s = data.scenario
        self.dt = s.dt_s
        self.u = SPEED_FRACTION * data.v_max(p)
        self.v_slow = max(1.15 * data.v_min(p) / s.alpha_vel, 0.5)
        self.track = [np.array(s.vehicles[p].initial_position_m, dtype=float)]
        self.lo, self.hi = box_bounds(data)

    @property
    def step(self) -> int:
        return len(self.track) - 1

    @property
    def here(self) -> np.ndarray:
        return self.track[-1]

    def floor(self, xy: np.ndarray) -> np.ndarray:
        tin = self.data.tin
        h = tin.height_at(np.clip(xy[:, 0], self.lo[0], self.hi[0]), np.clip(xy[:, 1], self.lo[1], self.hi[1]))
        return h + self.data.scenario.terrain_clearance_m + TERRAIN_MARGIN_M

    def _polyline(self, a, b):
        """Fine points from a to b, lifted over the floor with a bounded gradient."""
        horiz = float(np.hypot(*(b[:2] - a[:2])))
        k = max(2, int(math.ceil(horiz / 10.0)) + 1)
        t = np.linspace(0, 1, k)
        pts = a[None] + t[:, None] * (b - a)[None]
        floor = self.floor(pts[:, :2])
        s_h = t * horiz
        env = np.max(floor[None, :] - CLIMB_GRADIENT * np.abs(s_h[:, None] - s_h[None, :]), axis=1)
        pts[1:-1, 2] = np.maximum(pts[1:-1, 2], env[1:-1])
        return pts

    def go(self, target, min_steps: int = 0) -> bool:
        """Fly to ``target`` arriving exactly at a step; at least ``min_steps`` steps (slower)."""
        target = np.asarray(target, dtype=float)
        pts = self._polyline(self.here, target)
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        length = float(arc[-1])
        if length < 1e-6:
            return True
        n = self._fastest_steps(pts, arc, seg, length)
        n_slow = int(math.floor(length / (self.v_slow * self.dt)))
        if min_steps > n:
            if min_steps <= n_slow:
                n = min_steps
            else:  # too short to stretch: loiter first, then fly at the slowest speed
                self.loiter(min_steps - max(n_slow, n))
                n = max(n_slow, n)
                pts = self._polyline(self.here, target)
                seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
                arc = np.concatenate([[0.0], np.cumsum(seg)])
                length = float(arc[-1])
        self.track += self._sample(pts, arc, seg, length, n)[1:]
        self.track[-1] = target.copy()
        return True

    @staticmethod
    def _sample(pts, arc, seg, length, n):
        out = []
        for k in range(0, n + 1):
            s = length * k / n
            j = min(int(np.searchsorted(arc, s, side="right")) - 1, len(seg) - 1)
            f = (s - arc[j]) / seg[j] if seg[j] > 0 else 0.0
            out.append(pts[j] + f * (pts[j + 1] - pts[j]))
        return out

    def _fastest_steps(self, pts, arc, seg, length) -> int:
        """Fewest steps whose every step stays inside SPEED_FRACTION of the speed polytope (2)."""
        xi = self.data.speed_directions
        limit = SPEED_FRACTION * self.data.v_max(self.p) * self.dt
        n = max(1, int(math.ceil(length / (self.data.speed_factor * limit))))
        while True:
            steps = np.diff(np.array(self._sample(pts, arc, seg, length, n)), axis=0)
            if np.max(steps @ xi.T) <= limit:
                return n
            n += 1

    def loiter(self, steps: int) -> None:
        """Zig-zag near the current position for ``steps`` steps, never slower than V_min: back and
        forth over 2 x LOITER_HALF_M, a triangle for an odd count, one hop aside for a single step."""
        centre = self.here.copy()
        side = 2 * LOITER_HALF_M
        sx = 1.0 if centre[0] + side <= self.hi[0] else -1.0
        sy = 1.0 if centre[1] + side <= self.hi[1] else -1.0
        hop = np.array([sx * side, 0.0, 0.0])
        apex = np.array([sx * side / 2, sy * side * math.sqrt(3) / 2, 0.0])
        if steps == 1:
            self.track.append(centre + hop)
            return
        if steps % 2:
            self.track += [centre + hop, centre + apex, centre.copy()]
            steps -= 3
        for _ in range(steps // 2):
            self.track += [centre + hop, centre.copy()]

    def steps_to(self, target) -> int:
        """How many steps ``go(target)`` would take from here (nothing is flown)."""
        probe = _Mover(self.data, self.p)
        probe.track = [self.here.copy()]
        probe.go(target)
        return probe.step

    def wait_until(self, step: int) -> None:
        if step > self.step:
            self.loiter(step - self.step)


def _service_points(data, t):
    return np.array([w.position_m for w in data.task_waypoints(t)], dtype=float)


def _toward(point, other, half_m):
    """The point of the cube around ``point`` moved toward ``other`` (per axis, up to ``half_m``)."""
    return point + np.clip(other - point, -half_m, half_m)


def _service_targets(data, t):
    """Where to visit each waypoint of task t: the end waypoints' cubes are entered at their corner
    toward the task's inside, which shortens the task's first and last legs."""
    pts = _service_points(data, t)
    if len(pts) < 2:
        return pts
    half = data.scenario.waypoint_tolerance_m - 0.5
    out = pts.copy()
    out[0] = _toward(pts[0], pts[1], half)
    out[-1] = _toward(pts[-1], pts[-2], half)
    return out


def _task_base(data, points) -> int:
    """The base station that the whole service ``points`` of a task needs the least R_con for."""
    return min(data.bases, key=lambda b: float(np.max(polytope_range(points - data.base_position(b), data.con_directions))))


def simulation_range_m(data, a: int, b: int) -> float:
    """The range [m] the step simulation holds between nodes a and b: their least R_con (57) over the
    horizon, either direction, less SIMULATION_RANGE_MARGIN_M. The simulation does not know at which
    steps a link will be needed, so a radius the R_con loop tightened at some steps holds at all."""
    r = data.r_con_m
    return float(min(r[a, b].min(), r[b, a].min())) - SIMULATION_RANGE_MARGIN_M


def relay_point(data, t, mover: _Mover, server: int, then=None):
    """A point within range (:func:`simulation_range_m`) of the base and of the whole service of task t
    by ``server`` (None if there is none), the one nearest to the relaying vehicle's way (from where it
    is to ``then``, its next goal)."""
    pts = _service_points(data, t)
    path = np.concatenate([pts, (pts[:-1] + pts[1:]) / 2]) if len(pts) > 1 else pts
    base_node = _task_base(data, pts)
    base = data.base_position(base_node)
    to_base, to_server = simulation_range_m(data, mover.p, base_node), simulation_range_m(data, server, mover.p)
    lim = data.scenario.limits
    xs = np.arange(lim.x_min_m + 50, lim.x_max_m - 49, 50.0)
    ys = np.arange(lim.y_min_m + 50, lim.y_max_m - 49, 50.0)
    gx, gy = np.meshgrid(xs, ys)
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    z = np.maximum(mover.floor(xy) + 2 * LOITER_HALF_M, np.mean(path[:, 2]))
    cand = np.column_stack([xy, np.minimum(z, lim.z_max_m - 5)])
    need = polytope_range(cand - base, data.con_directions) - to_base
    for q in path:
        need = np.maximum(need, polytope_range(cand - q, data.con_directions) - to_server)
    ok = (need <= 0.0) & (cand[:, 2] >= mover.floor(xy) - 1e-6)
    if not ok.any():
        return None
    detour = np.linalg.norm(cand - mover.here, axis=1)
    if then is not None:
        detour = detour + np.linalg.norm(cand - np.asarray(then), axis=1)
    return cand[np.argmin(np.where(ok, detour, np.inf))]


def needs_relay(data, t, server: int) -> bool:
    """Whether ``server``'s service of task t leaves the range of the task's base station."""
    pts = _service_points(data, t)
    base_node = _task_base(data, pts)
    reach = np.max(polytope_range(pts - data.base_position(base_node), data.con_directions))
    return bool(reach > simulation_range_m(data, server, base_node))


def _simulate(data: PlannerData, orders: tuple[tuple[int, ...], ...], relay_mode: bool = True):
    """Simulate the vehicles' task lists ``orders``, the vehicle whose itinerary ends earliest
    planning its next task first. Returns (positions, landing steps, sensing windows) or None (no
    relay point, or beyond the horizon)."""
    s = data.scenario
    comm = s.communication is not None
    movers = [_Mover(data, p) for p in data.vehicles]
    heads = [0] * len(movers)
    windows = []  # (vehicle, first sensing step, last sensing step)
    while any(h < len(o) for h, o in zip(heads, orders)):
        p = min((p for p in data.vehicles if heads[p] < len(orders[p])), key=lambda p: movers[p].step)
        t = orders[p][heads[p]]
        heads[p] += 1
        pts = _service_targets(data, t)
        a = movers[p]
        relay = None
        if comm and relay_mode and needs_relay(data, t, p):
            others = [q for q in data.vehicles if q != p]
            if not others:
                return None
            q = min(others, key=lambda q: movers[q].step)
            nxt = _service_points(data, orders[q][heads[q]])[0] if heads[q] < len(orders[q]) else s.landing_m
            point = relay_point(data, t, movers[q], p, nxt)
            if point is None:
                return None
            relay = (q, point)
        if relay is None:
            a.go(pts[0])
        else:
            q, point = relay
            b = movers[q]
            b.go(point)
            start = max(a.step + a.steps_to(pts[0]), b.step)
            a.go(pts[0], min_steps=start - a.step)
            b.wait_until(start)
        first = a.step
        for w in pts[1:]:
            a.go(w)
        windows.append((p, first, a.step))
        if relay is not None:
            movers[relay[0]].wait_until(a.step)
    landing_centre = np.array(s.landing_m, dtype=float)
    half = s.waypoint_tolerance_m - 0.5
    arrivals = [movers[p].step + movers[p].steps_to(_toward(landing_centre, movers[p].here, half))
                for p in data.vehicles]
    order = sorted(data.vehicles, key=lambda p: arrivals[p])
    sep = s.t_separation_steps
    landing_steps = []
    last = -10 ** 9
    for p in order:
        target = max(arrivals[p], last + sep)
        movers[p].go(_toward(landing_centre, movers[p].here, half), min_steps=target - movers[p].step)
        landing_steps.append((p, movers[p].step))
        last = movers[p].step
    N = data.n
    if max(st for _, st in landing_steps) > N:  # beyond the horizon
        return None
    pos = np.empty((len(movers), N + 1, 3))
    for p, mv in enumerate(movers):
        track = np.array(mv.track)
        pos[p, :len(track)] = track[:N + 1]
        pos[p, len(track):] = track[-1]
    steps = [0] * len(movers)
    for p, st in landing_steps:
        steps[p] = st
    return pos, steps, windows


def _feasible(data: PlannerData, pos: np.ndarray, landing_steps: list[int]) -> bool:
    s = data.scenario
    lo, hi = box_bounds(data)
    if (pos < lo - 1e-6).any() or (pos > hi + 1e-6).any():
        return False
    for p in data.vehicles:
        ground = data.tin.height_at(pos[p, 1:, 0], pos[p, 1:, 1])
        if np.any(pos[p, 1:, 2] < ground + s.terrain_clearance_m + 1e-6):
            return False
        vel = np.diff(pos[p], axis=0) / s.dt_s
        if np.max(vel @ data.speed_directions.T) > data.v_max(p) * 0.999:
            return False
        speed = np.max(vel @ data.speed_directions.T, axis=1)
        if np.any(speed[:landing_steps[p]] < data.v_min(p) / s.alpha_vel * 1.01):
            return False
    dist = np.asarray(s.safety_distance_m)
    for p, q in itertools.combinations(data.vehicles, 2):
        for i in range(1, data.n + 1):
            if i >= landing_steps[p] or i >= landing_steps[q]:
                continue
            if np.all(np.abs(pos[p, i] - pos[q, i]) < dist + 1.0):
                return False
    return True


def _orders(data: PlannerData, assignment) -> list[tuple[tuple[int, ...], ...]]:
    """Task orders to simulate for ``assignment``: the least routes' orders first, then the other
    permutations of each vehicle's tasks, at most ORDERS_PER_ASSIGNMENT."""
    first = []
    for p, tasks in enumerate(assignment):
        _, route = vehicle_route(data, p, tasks)
        seen = dict.fromkeys(data.waypoints[pt].task for pt, _ in route if pt != "land")
        first.append(tuple(seen))
    out = [tuple(first)]
    for orders in itertools.product(*[itertools.permutations(tasks) for tasks in assignment]):
        if len(out) >= ORDERS_PER_ASSIGNMENT:
            break
        if orders != out[0]:
            out.append(orders)
    return out


def constructed_search(data: PlannerData, budget: Budget | None = None):
    """Feasible constructed plans (positions) in the order they are found: assignments least mission
    first (planner.strategy.routing), each with its orders (:func:`_orders`) and relay modes, until
    ``budget`` (20 s by default) is spent. A generator, so that a caller without any plan can take the
    first at once."""
    budget = budget or Budget(20.0)
    comm = data.scenario.communication is not None
    # relays always work; with t_delay > 0 a plan without relays may ferry the data instead
    modes = (True, False) if comm and data.scenario.t_delay_steps > 0 else (True,)
    for bound in ranked_assignments(data, budget):
        if budget.expired():
            return
        for orders in _orders(data, bound.assignment):
            if budget.expired():
                return
            budget.tick(f"simulating assignment {bound.assignment}")
            for relay_mode in modes:
                out = _simulate(data, orders, relay_mode)
                if out is None:
                    continue
                pos, steps, windows = out
                if comm and not (relay_deliverable(data, pos, windows) if relay_mode
                                 else ferry_deliverable(data, pos, windows)):
                    continue
                if _feasible(data, pos, steps):
                    yield Candidate(pos, steps, max(steps), orders)


def best_first(candidates) -> list[Candidate]:
    """Candidates shortest mission first, then least sum of landing steps (ties keep their order)."""
    return sorted(candidates, key=lambda c: (c.mission_steps, sum(c.landing_steps)))


def constructed_plans(data: PlannerData, limit: int = 6, budget: Budget | None = None) -> list[Candidate]:
    """The first ``limit`` plans of :func:`constructed_search` (within ``budget``), shortest mission first."""
    return best_first(itertools.islice(constructed_search(data, budget), limit))
