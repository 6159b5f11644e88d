"""Plans built on the mission bound's routes: timing first, then positions by linear programming.

For each assignment of tasks to vehicles, least mission first (planner.strategy.mission_bound), and
each mission time from the bound upwards:

1. every vehicle's route gets its least steps per leg, the slack spread over the legs nearest their
   speed limit, landing at the steps (40) allows;
2. the positions come from the trajectory LP (planner.strategy.trajectory), which also minimises the
   acceleration cost for that timing;
3. with communication, the data must reach a base station: at each sensing step the server is kept in
   range of a base where it already is; where it is not and the data cannot be ferried into range
   within t_delay (``ferry_deliverable``), another vehicle relays: its route gets fixed-time visits to
   points between the server and the base station, inserted wherever its timing allows, and the LP
   holds both links (57) at those steps.

Each plan is returned as a :class:`Candidate` whose binaries and flows HiGHS then completes.
"""

from __future__ import annotations

import itertools
import time

import numpy as np
from scipy.optimize import linprog

from ..data import PlannerData
from ..mission_bound import Legs, assignment_bounds, best_route, landing_steps
from .construct import Candidate, ferry_deliverable, polytope_range
from .trajectory import Link, TimedRoute, Visit, plan_trajectories, triangles_meeting_square

RANGE_MARGIN_M = 1.0    # inside R_con when deciding whether a server is in range
LENS_MARGIN_M = 2.0     # inside R_con for relay points (the trajectory LP keeps 1 m)
TRUST_M = 60.0          # half-side of the squares the relay points may move in on the terrain's account


def _spread(steps: list[int], need: list[float], extra: int, movable: list[bool]) -> list[int]:
    """Give ``extra`` steps, one at a time, to the movable leg nearest its speed limit."""
    steps = list(steps)
    choices = [k for k in range(len(steps)) if movable[k]]
    for _ in range(extra):
        if not choices:
            return None
        k = max(choices, key=lambda j: need[j] / steps[j])
        steps[k] += 1
    return steps


def _centre(data, point) -> np.ndarray:
    if point == "land":
        return np.asarray(data.scenario.landing_m, dtype=float)
    return np.asarray(data.waypoints[point].position_m, dtype=float)


def _route(data: PlannerData, p: int, timed: list[tuple[object, int]]) -> TimedRoute:
    d = data.scenario.waypoint_tolerance_m
    visits = [Visit(i, tuple(_centre(data, point)), d) for point, i in timed if point != "land"]
    return TimedRoute(visits, timed[-1][1])


def _reference(data: PlannerData, p: int, events: list[tuple[int, np.ndarray]]) -> np.ndarray:
    """Positions (N + 1, 3) through (step, point) events, held after the last. A leg too slow for the
    minimum speed zig-zags across its line (a step of at least 1.5 V_min dt), so that the trajectory
    LP's minimum-speed directions alternate."""
    N = data.n
    s = data.scenario
    hop = 1.5 * data.v_min(p) * s.dt_s
    pts = [(0, np.asarray(s.vehicles[p].initial_position_m, dtype=float))] + sorted(events, key=lambda e: e[0])
    out = np.empty((N + 1, 3))
    for (i0, a), (i1, b) in zip(pts, pts[1:]):
        n = max(i1 - i0, 1)
        line = b - a
        across = np.array([-line[1], line[0], 0.0])
        across = across / np.linalg.norm(across) if np.linalg.norm(across) > 1e-9 else np.array([1.0, 0.0, 0.0])
        slow = np.linalg.norm(line) / n < hop
        for i in range(i0, min(i1, N) + 1):
            out[i] = a + line * (i - i0) / n
            if slow and i0 < i < i1:
                out[i] += across * (hop / 2) * (1 if (i - i0) % 2 else -1)
    out[min(pts[-1][0], N):] = pts[-1][1]
    return out


def timed_route(data: PlannerData, p: int, tasks: tuple[int, ...], land_step: int):
    """Vehicle p's least route for ``tasks``, landing at ``land_step``: [(point, step)] or None."""
    legs = Legs(data, p)
    least, route = best_route(data, p, tasks, legs)
    if least > land_step:
        return None
    prev = ["start"] + [point for point, _ in route[:-1]]
    need = [legs.need(legs.boxes[a], legs.boxes[b]) for a, (b, _) in zip(prev, route)]
    steps = _spread([k for _, k in route], need, land_step - least, [True] * len(route))
    return [(point, int(i)) for (point, _), i in zip(route, np.cumsum(steps))]


def sensing_steps(timed: list[tuple[object, int]], data: PlannerData) -> list[int]:
    """Steps at which a vehicle with this timed route senses (44): first to last waypoint of each task."""
    by_task: dict = {}
    for point, i in timed:
        if point != "land":
            by_task.setdefault(data.waypoints[point].task, []).append(i)
    return sorted({i for steps in by_task.values() for i in range(min(steps), max(steps) + 1)})


def _nearest_base_in_range(data, p, here, step, margin, r_con_m=None):
    r_con_m = data.r_con_m if r_con_m is None else r_con_m
    for b in data.bases:
        r = r_con_m[p, b, step]
        if polytope_range(here - data.base_position(b), data.con_directions)[0] <= r - margin:
            return b
    return None


def _closest_base(data, here) -> int:
    """The base station nearest to ``here`` (Euclidean)."""
    return min(data.bases, key=lambda b: np.linalg.norm(here - data.base_position(b)))


def split_links(data, p: int, timed, positions_m):
    """Vehicle p's sensing steps on ``timed``: the direct links (57) to a base in range at
    ``positions_m`` (N + 1, 3), and the steps with no base in range."""
    direct, out = [], []
    for i in sensing_steps(timed, data):
        b = _nearest_base_in_range(data, p, positions_m[i], i, RANGE_MARGIN_M)
        if b is None:
            out.append(i)
        else:
            direct.append(Link(i, p, b))
    return direct, out


def _relay_route(data, q, tasks, land_step, blocks):
    """Vehicle q's route for ``tasks`` with fixed-time relay visits ``blocks`` ([(step, point)], step
    order) inserted wherever its timing allows; returns ([(point or ('relay', step), step)], events)
    with q landing at ``land_step``, or None."""
    legs = Legs(data, q)
    _, route = best_route(data, q, tasks, legs)
    points = [point for point, _ in route]
    at = dict(blocks)  # consecutive relay steps are visited one after the other
    runs = [[(i, at[i]) for i in run] for run in _runs([i for i, _ in blocks])]
    for gaps in itertools.combinations_with_replacement(range(len(points)), len(runs)):
        seq = []
        k = 0
        for g, pt in enumerate(points):
            while k < len(runs) and gaps[k] == g:
                seq += [("relay", block) for block in runs[k]]
                k += 1
            seq.append(("point", pt))
        t = 0
        box_prev = legs.boxes["start"]
        out = []
        ok = True
        steps, need, movable = [], [], []
        for kind, item in seq:
            if kind == "relay":
                step, where = item
                box = (where, where)
                least, frac = legs.box_steps(box_prev, box), legs.need(box_prev, box)
                if t + least > step:
                    ok = False
                    break
                steps.append(step - t)
                movable.append(False)
                t = step
            else:
                box = legs.boxes[item]
                least, frac = max(legs.box_steps(box_prev, box), 1), legs.need(box_prev, box)
                steps.append(least)
                movable.append(True)
                t += least
            need.append(frac)
            out.append((item if kind == "point" else ("relay", item[0]), t, box))
            box_prev = box
        if not ok or t > land_step:
            continue
        last_fixed = max([j for j, m in enumerate(movable) if not m], default=-1)
        movable = [m and j > last_fixed for j, m in enumerate(movable)]
        steps = _spread(steps, need, land_step - t, movable)
        if steps is None:
            continue
        at = np.cumsum(steps)
        timed = [(item, int(i)) for (item, _, _), i in zip(out, at)]
        events = [(int(i), (box[0] + box[1]) / 2) for (_, _, box), i in zip(out, at)]
        return timed, events
    return None


def bound_guided_plans(data: PlannerData, extra_steps: int = 3, time_budget_s: float = 10.0):
    """Candidates built on the mission bound's routes (module docstring), least mission first; a
    generator, so that the caller can stop at the first that completes."""
    t0 = time.perf_counter()
    s = data.scenario
    comm = s.communication is not None
    bounds = assignment_bounds(data)
    lowest = bounds[0].eta_steps
    for eta in range(lowest, min(lowest + extra_steps, data.n) + 1):
        for bound in bounds:
            if bound.eta_steps > eta:
                break
            if time.perf_counter() - t0 > time_budget_s:
                return
            lands = landing_steps(list(bound.route_steps), eta, s.t_separation_steps)
            if lands is None or max(lands) > data.n:
                continue
            timed = [timed_route(data, p, bound.assignment[p], lands[p]) for p in data.vehicles]
            if any(t is None for t in timed):
                continue
            routes = [_route(data, p, timed[p]) for p in data.vehicles]
            reference = np.stack([_reference(data, p, [(i, _centre(data, pt)) for pt, i in timed[p]])
                                  for p in data.vehicles])
            plan = plan_trajectories(data, routes, reference)
            if plan is None:
                continue
            if comm:
                linked = _with_links(data, bound, timed, routes, plan, lands)
                if linked is None and len(data.vehicles) == 2:
                    linked = mutual_relays(data, bound, lands, deadline=t0 + time_budget_s)
                if linked is None:
                    continue
                plan = linked
            yield Candidate(plan.positions_m, lands, max(lands), bound.assignment)


def _with_links(data, bound, timed, routes, plan, lands):
    """Keep servers in range of a base station where they are; ferry or relay where they are not."""
    s = data.scenario
    pos = plan.positions_m
    windows = []
    direct, out_of_range = [], {}
    for p in data.vehicles:
        links, out = split_links(data, p, timed[p], pos[p])
        direct += links
        if out:
            out_of_range[p] = out
        steps = sensing_steps(timed[p], data)
        if steps:
            windows.append((p, steps[0], steps[-1]))
    if not out_of_range:
        return plan_trajectories(data, routes, pos, direct)
    if s.t_delay_steps > 0 and ferry_deliverable(data, pos, windows):
        return plan  # HiGHS completes the flows (stored and carried into range)
    if len(out_of_range) > 1 or len(data.vehicles) < 2:
        return None
    (p, steps), = out_of_range.items()
    for q in data.vehicles:
        if q == p:
            continue
        blocks = [(i, (pos[p, i] + data.base_position(_closest_base(data, pos[p, i]))) / 2) for i in steps]
        got = _relay_route(data, q, bound.assignment[q], lands[q], blocks)
        if got is None:
            continue
        timed_q, events = got
        new_routes = list(routes)
        new_routes[q] = TimedRoute([Visit(i, tuple(_centre(data, pt)), s.waypoint_tolerance_m)
                                    for pt, i in timed_q if not isinstance(pt, tuple) and pt != "land"], lands[q])
        reference = pos.copy()
        reference[q] = _reference(data, q, events)
        own_links, own_out = split_links(data, q, [(pt, i) for pt, i in timed_q if not isinstance(pt, tuple)],
                                         reference[q])
        if own_out:
            continue  # the relay's own data would need a relay too
        links = [lk for lk in direct if lk.a != q] + own_links
        for i in steps:
            links += [Link(i, p, q), Link(i, q, _closest_base(data, pos[p, i]))]
        relayed = plan_trajectories(data, new_routes, reference, links)
        if relayed is not None:
            return relayed
    return None


def candidate_timing(data: PlannerData, candidate: Candidate, r_con_m=None):
    """The timed routes of a plan and the links (57) its data use at each sensing step, judged with
    ``r_con_m`` (the data's by default): (routes, links) or None where a visit is not found or a
    sensing step has no link."""
    s = data.scenario
    r_con_m = data.r_con_m if r_con_m is None else r_con_m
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
        routes.append(_route(data, p, timed))
        if s.communication is None:
            continue
        for i in sensing_steps(timed, data):
            b = _nearest_base_in_range(data, p, pos[p, i], i, 1.0, r_con_m)
            if b is not None:
                links.append(Link(i, p, b))
                continue
            relay = None
            for q in data.vehicles:
                if q == p:
                    continue
                r = min(r_con_m[p, q, i], r_con_m[q, p, i])
                bq = _nearest_base_in_range(data, q, pos[q, i], i, 1.0, r_con_m)
                if bq is not None and polytope_range(pos[p, i] - pos[q, i], data.con_directions)[0] <= r - 1.0:
                    relay = (q, bq)
                    break
            if relay is None:
                if s.t_delay_steps > 0:
                    continue  # stored and ferried; ferry_deliverable checked the construction
                return None
            links += [Link(i, p, relay[0]), Link(i, relay[0], relay[1])]
    return routes, links


def _drop_step(data, routes, links, k, only=None):
    """Routes and links with step k removed: every event from step k on comes one step earlier, for
    every vehicle or ``only`` one (then no link of it with another vehicle may lie from k on)."""
    def moves(p):
        return only is None or p == only

    def shift(i, p=None):
        return i - 1 if i >= k and (p is None or moves(p)) else i
    if only is not None and any(lk.step >= k and data.is_vehicle(lk.b) and only in (lk.a, lk.b) for lk in links):
        return None
    out = []
    for p, r in enumerate(routes):
        steps = [shift(v.step, p) for v in r.visits] + [shift(r.landing_step, p)]
        if len(set(steps)) < len(steps) or min(steps) < 1:
            return None
        out.append(TimedRoute([Visit(shift(v.step, p), v.centre_m, v.half_m) for v in r.visits],
                              shift(r.landing_step, p)))
    kept = [Link(shift(lk.step, lk.a), lk.a, lk.b) for lk in links if not (lk.step == k and moves(lk.a))]
    return out, kept


def compress(data: PlannerData, candidate: Candidate, time_budget_s: float = 10.0) -> Candidate | None:
    """A constructed plan made shorter step by step: remove one step of the schedule (every later
    event one step earlier) wherever the trajectory LP still finds positions, then re-optimise the
    acceleration cost. None if even the plan's own timing fails the LP."""
    t0 = time.perf_counter()
    timing = candidate_timing(data, candidate)
    if timing is None:
        return None
    routes, links = timing
    plan = plan_trajectories(data, routes, candidate.positions, links)
    if plan is None:
        return None
    sep = data.scenario.t_separation_steps
    for only in [None, *data.vehicles]:
        k = 1
        while k < max(r.landing_step for r in routes) and time.perf_counter() - t0 < time_budget_s:
            dropped = _drop_step(data, routes, links, k, only)
            lands = None if dropped is None else sorted(r.landing_step for r in dropped[0])
            if dropped is None or any(b - a < sep for a, b in zip(lands, lands[1:])):
                k += 1
                continue
            reference = plan.positions_m.copy()
            for p in data.vehicles:
                if only is None or p == only:
                    reference[p, k:-1] = plan.positions_m[p, k + 1:]
            shorter = plan_trajectories(data, dropped[0], reference, dropped[1], passes=1)
            if shorter is None:
                k += 1
                continue
            routes, links, plan = dropped[0], dropped[1], shorter
    plan = plan_trajectories(data, routes, plan.positions_m, links) or plan
    lands = [r.landing_step for r in routes]
    return Candidate(plan.positions_m, lands, max(lands), candidate.assignment)


def _compositions(total: int, parts: int):
    """Every way to split ``total`` extra steps over ``parts`` legs."""
    if parts == 1:
        yield (total,)
        return
    for first in range(total + 1):
        for rest in _compositions(total - first, parts - 1):
            yield (first,) + rest


def mutual_relays(data: PlannerData, bound, lands, deadline: float):
    """Two vehicles that relay for each other: every way of spreading each vehicle's slack over its
    legs is tried; where one senses out of range, the other must reach a point between it and a base
    station at that step between its own visits (least steps (L1), ``_relay_points``), with every
    order of each vehicle's tasks; the first timing whose LP, with
    both links (57) at those steps, has a solution is returned (Trajectories) or None."""
    P = list(data.vehicles)
    legs = [Legs(data, p) for p in P]
    orders = [list(itertools.permutations(bound.assignment[p])) for p in P]
    for order0, order1 in itertools.product(*orders):
        plan = _mutual_relays_in_order(data, legs, (order0, order1), lands, deadline)
        if plan is not None or time.perf_counter() > deadline:
            return plan
    return None


def _task_route(data, legs: Legs, order) -> list[tuple[object, int]]:
    """The route through ``order``'s tasks one after the other: [(point, least steps of the leg)]."""
    out, last = [], "start"
    for t in order:
        for k, w in enumerate(data.task_waypoints(t)):
            out.append((w.index, legs.steps(last, w.index, at_least=1 if (k > 0 or last == "start") else 0)))
            last = w.index
    out.append(("land", legs.steps(last, "land", at_least=1 if last == "start" else 0)))
    return out


def _mutual_relays_in_order(data, legs, orders, lands, deadline):
    P = list(data.vehicles)
    routes0 = [_task_route(data, legs[p], orders[p]) for p in P]
    least = [[k for _, k in r] for r in routes0]
    slack = [lands[p] - sum(least[p]) for p in P]
    if min(slack) < 0:
        return None
    choices = [list(_compositions(slack[p], len(least[p]))) for p in P]
    cache: dict = {}
    for extra0 in choices[0]:
        for extra1 in choices[1]:
            if time.perf_counter() > deadline:
                return None
            timed = []
            for p, extra in zip(P, (extra0, extra1)):
                at = np.cumsum([a + b for a, b in zip(least[p], extra)])
                timed.append([(point, int(i)) for (point, _), i in zip(routes0[p], at)])
            reference = np.stack([_reference(data, p, [(i, _centre(data, pt)) for pt, i in timed[p]]) for p in P])
            links, relays, ok = [], {p: [] for p in P}, True
            outs = {}
            for p in P:
                q = 1 - p
                direct, outs[p] = split_links(data, p, timed[p], reference[p])
                links += direct
                for block in _runs(outs[p]):
                    base = _closest_base(data, reference[p, block[0]])
                    points = _relay_points(data, legs[q], timed[q], block, reference[p], base, cache)
                    if points is None:
                        ok = False
                        break
                    relays[q] += list(zip(block, points))
                    links += [lk for i in block for lk in (Link(i, p, q), Link(i, q, base))]
                if not ok:
                    break
            if not ok:
                continue
            busy = {q: {i for i, _ in relays[q]} for q in P}
            if any(i in busy[p] for p in P for i in outs[p]):
                continue  # a vehicle out of range cannot relay
            for q in P:
                if relays[q]:
                    events = [(i, _centre(data, pt)) for pt, i in timed[q]] + relays[q]
                    reference[q] = _reference(data, q, events)
            routes = [_route(data, p, timed[p]) for p in P]
            plan = plan_trajectories(data, routes, reference, links)
            if plan is not None:
                return plan
    return None


def _runs(steps: list[int]) -> list[list[int]]:
    """Consecutive runs of sorted steps."""
    runs: list[list[int]] = []
    for i in steps:
        if runs and runs[-1][-1] == i - 1:
            runs[-1].append(i)
        else:
            runs.append([i])
    return runs


def _relay_points(data, legs: Legs, timed, block, server_m, base: int, cache: dict):
    """Where a vehicle on ``timed`` can relay at the consecutive steps ``block`` for a server at
    ``server_m`` (N + 1, 3): points within R_con of both the server and base station ``base`` (57),
    reachable between the vehicle's own visits by (L1). One LP; None if there are none."""
    before = [("start", 0)] + [(pt, i) for pt, i in timed if i <= block[0]]
    after = [(pt, i) for pt, i in timed if i >= block[-1]]
    prev, t_prev = before[-1]
    nxt, t_next = after[0] if after else (None, None)
    if any(block[0] < i < block[-1] for _, i in timed):
        return None  # an own visit in the middle of the block: split blocks are not tried
    key = (prev, t_prev, nxt, t_next, tuple(block), tuple(server_m[block].round(3).ravel()), base)
    if key in cache:
        return cache[key]
    s = data.scenario
    xi, chi = legs.xi, data.con_directions
    r = float(np.min(data.r_con_m[:, :, block])) - LENS_MARGIN_M
    n = len(block)
    nv = 3 * (n + 2)  # a, x_1..x_n, b
    rows, rhs = [], []

    def diff(i_to, i_from, coef):
        row = np.zeros(nv)
        row[3 * i_to:3 * i_to + 3] += coef
        row[3 * i_from:3 * i_from + 3] -= coef
        return row

    gaps = [block[0] - t_prev] + [1] * (n - 1) + ([t_next - block[-1]] if nxt is not None else [])
    for j, gap in enumerate(gaps):  # (L1) between consecutive positions
        for k in range(len(xi)):
            rows.append(diff(j + 1, j, xi[k]))
            rhs.append(gap * legs.step_m)
    basepos = data.base_position(base)
    for j, i in enumerate(block):  # (57) to the server and to the base
        for k in range(len(chi)):
            for other in (server_m[i], basepos):
                row = np.zeros(nv)
                row[3 * (j + 1):3 * (j + 1) + 3] = chi[k]
                rows.append(row)
                rhs.append(r + float(chi[k] @ other))
    lim = s.limits
    box = list(zip([lim.x_min_m, lim.y_min_m, lim.z_min_m], [lim.x_max_m, lim.y_max_m, lim.z_max_m]))
    bounds = list(zip(*legs.boxes[prev])) + box * n
    bounds += list(zip(*legs.boxes[nxt])) if nxt is not None else box
    res = linprog(np.zeros(nv), A_ub=np.array(rows), b_ub=np.array(rhs), bounds=bounds, method="highs")
    out = None if res.status != 0 else [res.x[3 * (j + 1):3 * (j + 1) + 3] for j in range(n)]
    if out is not None:  # terrain: above the highest TIN vertex near each point, or a second try
        floors = [_floor_near(data, x[:2]) for x in out]
        if any(x[2] < f for x, f in zip(out, floors)):
            for j, (x, f) in enumerate(zip(out, floors)):
                k = 3 * (j + 1)
                bounds[k:k + 3] = [(x[0] - TRUST_M, x[0] + TRUST_M), (x[1] - TRUST_M, x[1] + TRUST_M), (f, box[2][1])]
            res = linprog(np.zeros(nv), A_ub=np.array(rows), b_ub=np.array(rhs), bounds=bounds, method="highs")
            out = None if res.status != 0 else [res.x[3 * (j + 1):3 * (j + 1) + 3] for j in range(n)]
    cache[key] = out
    return out


def _floor_near(data, xy) -> float:
    """The highest TIN vertex of the triangles within TRUST_M of ``xy``, plus the clearance [m]."""
    tin = data.tin
    corners = tin.vertices_m[tin.triangles]
    meets = triangles_meeting_square(corners[:, :, :2], np.asarray(xy) - TRUST_M, np.asarray(xy) + TRUST_M)
    top = corners[meets][:, :, 2].max() if meets.any() else tin.vertices_m[:, 2].max()
    return float(top) + data.scenario.terrain_clearance_m + 2.0


def repair(data: PlannerData, candidate: Candidate, previous_r_con_m=None) -> Candidate | None:
    """A plan made feasible again for the data's (tighter) R_con: its timing, and the links its data
    used under ``previous_r_con_m`` (the initial R_con everywhere by default), kept; the trajectory
    LP moves the positions until every such link fits the new R_con (57). None if it cannot."""
    if previous_r_con_m is None and data.r_con_m is not None:
        previous_r_con_m = np.full_like(data.r_con_m, data.scenario.communication.r_con_initial_m)
    timing = candidate_timing(data, candidate, previous_r_con_m)
    if timing is None:
        return None
    routes, links = timing
    plan = plan_trajectories(data, routes, candidate.positions, links)
    if plan is None and len(data.vehicles) == 2:
        plan = _relay_where_out_of_range(data, candidate, routes, links)
    if plan is None:
        return None
    lands = [r.landing_step for r in routes]
    return Candidate(plan.positions_m, lands, max(lands), candidate.assignment)


def _relay_where_out_of_range(data, candidate, routes, links):
    """The repair's second try: a direct link (server to base) that no longer fits is replaced by a
    relay through the other vehicle, at points within the new R_con of both (one LP per run)."""
    pos = candidate.positions
    legs = [Legs(data, p) for p in data.vehicles]
    timed = [[(v_point, v.step) for v_point, v in zip(_visit_points(data, r), r.visits)] + [("land", r.landing_step)]
             for r in routes]
    kept, out = [], {}
    for lk in links:
        if not data.is_vehicle(lk.b) and _nearest_base_in_range(data, lk.a, pos[lk.a, lk.step], lk.step, 1.0) is None:
            out.setdefault(lk.a, []).append((lk.step, lk.b))
        else:
            kept.append(lk)
    if not out:
        return None
    reference = pos.copy()
    cache: dict = {}
    for p, items in out.items():
        q = 1 - p
        for block in _runs(sorted(i for i, _ in items)):
            base = dict(items)[block[0]]
            points = _relay_points(data, legs[q], timed[q], block, pos[p], base, cache)
            if points is None:
                return None
            for i, point in zip(block, points):
                reference[q, i] = point
                kept += [Link(i, p, q), Link(i, q, base)]
    return plan_trajectories(data, routes, reference, kept)


def _visit_points(data, route: TimedRoute) -> list[int]:
    """The waypoint index of each visit of a timed route (by its cube's centre)."""
    by_centre = {tuple(np.round(w.position_m, 6)): w.index for w in data.waypoints}
    return [by_centre[tuple(np.round(v.centre_m, 6))] for v in route.visits]


def candidate_from_values(data: PlannerData, values: dict) -> Candidate:
    """A plan's Candidate from the MILP's variable values (name -> value): positions, landing steps,
    and each vehicle's tasks in the order of their first visits."""
    N = data.n
    pos = np.array([[[values.get(f"vehicle__pos[{p},{i},{d}]", 0.0) for d in range(3)] for i in range(N + 1)]
                    for p in data.vehicles])
    lands, orders = [], []
    for p in data.vehicles:
        landed = [i for i in range(1, N + 1) if values.get(f"tasks__bland[{p},{i}]", 0.0) > 0.5]
        lands.append(min(landed) if landed else N)
        first = {}
        for w in data.waypoints:
            for i in range(1, N + 1):
                if values.get(f"tasks__bwp[{p},{i},{w.index}]", 0.0) > 0.5:
                    first[w.task] = min(first.get(w.task, N + 1), i)
        orders.append(tuple(sorted(first, key=first.get)))
    return Candidate(pos, lands, max(lands), tuple(orders))
