"""Two vehicles that relay for each other, found by trying every spread of their slack: the timing
search that complements planner.strategy.link_search for a pair of vehicles."""

from __future__ import annotations

import itertools

import numpy as np
from scipy.optimize import linprog

from planner.bounds.mission import Legs
from planner.model.data import PlannerData
from planner.strategy.budget import Budget
from planner.strategy.geometry import box_bounds, floor_near_m, nearest_base, pair_r_con_m
from planner.strategy.margins import RELAY_POINT_MARGIN_M, TRUST_SQUARE_M
from planner.strategy.relays import split_links
from planner.strategy.timing import (
    reference_m,
    reference_track,
    runs,
    safe_legs,
    task_route,
    timed_reference,
    timed_route,
    timed_visits,
)
from planner.strategy.trajectory import Link, plan_trajectories


def _compositions(total: int, parts: int):
    """Every way to split ``total`` extra steps over ``parts`` legs."""
    if parts == 1:
        yield (total,)
        return
    for first in range(total + 1):
        for rest in _compositions(total - first, parts - 1):
            yield (first,) + rest


def pair_relays(data: PlannerData, assignment, lands, budget: Budget):
    """Two vehicles that relay for each other, the others flying their least routes with direct
    links: for each pair, every order of each one's tasks and every way of spreading its slack over
    its legs is tried; where one senses out of range, the other must reach a point between it and a
    base station at that step between its own visits (:func:`relay_points`). The first timing whose
    LP, with every link (57) at those steps, has a solution is returned (Trajectories) or None."""
    P = list(data.vehicles)
    legs = [safe_legs(data, p) for p in P]  # the trajectory LP's speed and cubes: timings it can fly
    fixed = {}
    for p in P:
        t = timed_route(data, p, assignment[p], lands[p])
        if t is None:
            return None
        fixed[p] = t
    for pair in itertools.combinations(P, 2):
        orders = [list(itertools.permutations(assignment[p])) for p in pair]
        for order_a, order_b in itertools.product(*orders):
            plan = _pair_in_order(data, legs, pair, (order_a, order_b), lands, fixed, budget)
            if plan is not None or budget.expired():
                return plan
    return None


def _pair_in_order(data, legs, pair, orders, lands, fixed, budget):
    routes0 = [task_route(data, legs[p], order) for p, order in zip(pair, orders)]
    least = [[k for _, k in r] for r in routes0]
    slack = [lands[p] - sum(least[k]) for k, p in enumerate(pair)]
    if min(slack) < 0:
        return None
    choices = [list(_compositions(slack[k], len(least[k]))) for k in range(2)]
    cache: dict = {}
    # each vehicle's timing, reference track and direct links depend on its own spread of slack
    # only: computed once per spread, not once per combination of the pair's spreads
    alone = {p: _timed_alone(data, p, fixed[p]) for p in data.vehicles if p not in pair}
    if any(outs for _, _, _, outs in alone.values()):
        return None  # a vehicle outside the pair senses out of range: no spread of the pair's slack helps
    spreads = [{} for _ in pair]

    def spread(k, extra):
        if extra not in spreads[k]:
            at = np.cumsum([a + b for a, b in zip(least[k], extra)])
            spreads[k][extra] = _timed_alone(data, pair[k], [(point, int(i)) for (point, _), i in zip(routes0[k], at)])
        return spreads[k][extra]

    for extra_a in choices[0]:
        for extra_b in choices[1]:
            if budget.expired():
                return None
            budget.tick("relay timings of a vehicle pair")
            own = dict(alone)
            own[pair[0]], own[pair[1]] = spread(0, extra_a), spread(1, extra_b)
            timed = {p: own[p][0] for p in data.vehicles}
            reference = np.stack([own[p][1] for p in data.vehicles])
            links, relays, ok = [], {p: [] for p in pair}, True
            outs = {p: own[p][3] for p in data.vehicles}
            for p in data.vehicles:
                links += own[p][2]
            for k, p in enumerate(pair):
                if not ok:
                    break
                q = pair[1 - k]
                for block in runs(outs[p]):
                    base = nearest_base(data, reference[p, block[0]])
                    points = relay_points(data, legs[q], timed[q], block, reference[p], base, cache, p, q)
                    if points is None:
                        ok = False
                        break
                    relays[q] += list(zip(block, points))
                    links += [lk for i in block for lk in (Link(i, p, q), Link(i, q, base))]
            if not ok:
                continue
            busy = {q: {i for i, _ in relays[q]} for q in pair}
            if any(i in busy[p] for p in pair for i in outs[p]):
                continue  # a vehicle out of range cannot relay
            for q in pair:
                if relays[q]:
                    events = [(i, reference_m(data, pt)) for pt, i in timed[q]] + relays[q]
                    reference[q] = reference_track(data, q, events)
            routes = [timed_visits(data, timed[p]) for p in data.vehicles]
            plan = plan_trajectories(data, routes, reference, links)
            if plan is not None:
                return plan
    return None


def _timed_alone(data: PlannerData, p: int, timed):
    """Vehicle p's timed itinerary, its reference track, its direct links and its steps out of range."""
    reference = timed_reference(data, p, timed)
    direct, out = split_links(data, p, timed, reference)
    return timed, reference, direct, out


def relay_points(data: PlannerData, legs: Legs, timed, block, server_m, base: int, cache: dict,
                 server: int, relay: int, r_con_m=None):
    """Where vehicle ``relay`` on ``timed`` can relay at the consecutive steps ``block`` for vehicle
    ``server`` at ``server_m`` (N + 1, 3): points within R_con of both the server and base station
    ``base`` (57), each link held to its own pair's R_con at each step, reachable between the relay's
    own visits by (L1). One LP; None if there are none."""
    before = [("start", 0)] + [(pt, i) for pt, i in timed if i <= block[0]]
    after = [(pt, i) for pt, i in timed if i >= block[-1]]
    prev, t_prev = before[-1]
    nxt, t_next = after[0] if after else (None, None)
    if any(block[0] < i < block[-1] for _, i in timed):
        return None  # an own visit in the middle of the block: split blocks are not tried
    key = (prev, t_prev, nxt, t_next, tuple(block), tuple(server_m[block].round(3).ravel()), base, server, relay)
    if key in cache:
        return cache[key]
    xi, chi = legs.xi, data.con_directions
    r_con_m = data.r_con_m if r_con_m is None else r_con_m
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
    for j, i in enumerate(block):  # (57) to the server and to the base, each at its pair's R_con
        reach = ((server_m[i], pair_r_con_m(data, server, relay, i, r_con_m) - RELAY_POINT_MARGIN_M),
                 (basepos, pair_r_con_m(data, relay, base, i, r_con_m) - RELAY_POINT_MARGIN_M))
        for k in range(len(chi)):
            for other, r in reach:
                row = np.zeros(nv)
                row[3 * (j + 1):3 * (j + 1) + 3] = chi[k]
                rows.append(row)
                rhs.append(r + float(chi[k] @ other))
    lo, hi = box_bounds(data)
    box = list(zip(lo, hi))
    bounds = list(zip(*legs.boxes[prev])) + box * n
    bounds += list(zip(*legs.boxes[nxt])) if nxt is not None else box
    res = linprog(np.zeros(nv), A_ub=np.array(rows), b_ub=np.array(rhs), bounds=bounds, method="highs")
    out = None if res.status != 0 else [res.x[3 * (j + 1):3 * (j + 1) + 3] for j in range(n)]
    if out is not None:  # terrain: above the highest TIN vertex near each point, or a second try
        floors = [floor_near_m(data, x[:2]) for x in out]
        if any(x[2] < f for x, f in zip(out, floors)):
            for j, (x, f) in enumerate(zip(out, floors)):
                k = 3 * (j + 1)
                bounds[k:k + 3] = [(x[0] - TRUST_SQUARE_M, x[0] + TRUST_SQUARE_M),
                                   (x[1] - TRUST_SQUARE_M, x[1] + TRUST_SQUARE_M), (f, box[2][1])]
            res = linprog(np.zeros(nv), A_ub=np.array(rows), b_ub=np.array(rhs), bounds=bounds, method="highs")
            out = None if res.status != 0 else [res.x[3 * (j + 1):3 * (j + 1) + 3] for j in range(n)]
    cache[key] = out
    return out
