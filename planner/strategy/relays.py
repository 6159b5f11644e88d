"""Relay geometry and timing of the constructed plans: which sensing steps reach a base directly,
a relay vehicle's route with fixed-time relay visits inserted (:func:`relay_route`), the points of a
relay chain, and the check that a plan's data have a way home at every sensing step. The search that
places relays, ferry visits and handovers run by run is planner.strategy.link_search.
"""

from __future__ import annotations

import itertools
import time

import numpy as np

from planner.model.clock import clock
from planner.model.data import PlannerData
from planner.strategy.geometry import bases_in_range, link_need_m, nearest_base
from planner.strategy.timing import MAX_CHAIN, path_home, runs, safe_legs, sensing_steps, spread, vehicle_route
from planner.strategy.trajectory import Link


def split_links(data: PlannerData, p: int, timed, positions_m, r_con_m=None) -> tuple[list[Link], list[int]]:
    """Vehicle p's sensing steps on ``timed``: the direct links (57) to a base in range at
    ``positions_m`` (N + 1, 3), and the steps with no base in range."""
    steps = sensing_steps(timed, data)
    direct, out = [], []
    if not steps:
        return direct, out
    for i, b in zip(steps, bases_in_range(data, p, positions_m, steps, r_con_m)):
        if b is None:
            out.append(i)
        else:
            direct.append(Link(i, p, b))
    return direct, out


#: insertions of relay visits into a route tried at most
MAX_INSERTIONS = 2000
#: work seconds of trying one insertion, and of measuring one leg the first time (deterministic mode,
#: planner.model.clock; measured on generated four-004, whose link search tries 10^5 insertions)
INSERTION_WORK_S = 2.0e-5
LEG_WORK_S = 2.0e-5


def relay_route(data: PlannerData, q: int, tasks, land_step: int, blocks, route=None, frozen=()):
    """Vehicle q's route for ``tasks`` (its least route, or ``route``) with fixed-time relay visits
    ``blocks`` ([(step, point)], step order) inserted wherever its timing allows, keeping the visits
    ``frozen`` ([(waypoint, step)], a prefix of its timed itinerary) as they are: (timed, events) with
    timed [(waypoint, step)] + [("land", land_step)] and events [(step, point)] through every visit,
    relay visits included; or None. At most MAX_INSERTIONS ways are tried."""
    legs = safe_legs(data, q)
    if route is None:
        _, route = vehicle_route(data, q, tasks)
    last_frozen = max((i for _, i in frozen), default=0)
    kept = {pt for pt, _ in frozen}
    points = [point for point, _ in route if point not in kept]
    prefix = sorted([(i, legs.boxes[pt]) for pt, i in frozen] + [(i, (w, w)) for i, w in blocks if i <= last_frozen],
                    key=lambda e: e[0])
    start_step, start_box = prefix[-1] if prefix else (0, legs.boxes["start"])
    late = [(i, w) for i, w in blocks if i > last_frozen]
    at = dict(late)  # consecutive relay steps are visited one after the other
    block_runs = [[(i, at[i]) for i in run] for run in runs([i for i, _ in late])]
    insertions = itertools.combinations_with_replacement(range(len(points)), len(block_runs))
    pairs: dict = {}  # (from, to) -> (least steps, fraction): the same legs recur in every insertion
    wall, evaluated = time.perf_counter(), 0

    def leg(key_a, box_a, key_b, box_b):
        if (key_a, key_b) not in pairs:
            pairs[key_a, key_b] = (legs.box_steps(box_a, box_b), legs.need(box_a, box_b))
        return pairs[key_a, key_b]
    try:
        for gaps in itertools.islice(insertions, MAX_INSERTIONS):
            evaluated += 1
            found = _insert(legs, points, block_runs, gaps, start_step, start_box, land_step, leg)
            if found is None:
                continue
            steps, out = found
            at_steps = start_step + np.cumsum(steps)
            timed = list(frozen) + [(item, int(i)) for (item, _), i in zip(out, at_steps) if not isinstance(item, tuple)]
            events = ([(i, (box[0] + box[1]) / 2) for i, box in prefix]
                      + [(int(i), (box[0] + box[1]) / 2) for (_, box), i in zip(out, at_steps)])
            return timed, events
        return None
    finally:  # work in deterministic mode, by the insertions tried and the legs measured
        clock().charge(evaluated * INSERTION_WORK_S + len(pairs) * LEG_WORK_S, "relay-search",
                       time.perf_counter() - wall, insertions=evaluated, legs=len(pairs))


def _insert(legs, points, block_runs, gaps, start_step, start_box, land_step, leg):
    """One way of inserting the relay runs before the route's points (``gaps``: the point index each
    run comes before): (leg steps, [(item, box)]) with the slack spread, or None where a relay
    visit cannot be reached in time or the route cannot land by ``land_step``."""
    seq = []
    k = 0
    for g, pt in enumerate(points):
        while k < len(block_runs) and gaps[k] == g:
            seq += [("relay", block) for block in block_runs[k]]
            k += 1
        seq.append(("point", pt))
    t = start_step
    key_prev, box_prev = "start", start_box
    out = []
    steps, need, movable = [], [], []
    for kind, item in seq:
        if kind == "relay":
            step, where = item
            box, key = (where, where), ("relay", step)
            least, frac = leg(key_prev, box_prev, key, box)
            if t + least > step:
                return None
            steps.append(step - t)
            movable.append(False)
            t = step
        else:
            box, key = legs.boxes[item], item
            least, frac = leg(key_prev, box_prev, key, box)
            least = max(least, 1)
            steps.append(least)
            movable.append(True)
            t += least
        need.append(frac)
        out.append((item if kind == "point" else ("relay", item[0]), box))
        key_prev, box_prev = key, box
    if t > land_step:
        return None
    last_fixed = max([j for j, m in enumerate(movable) if not m], default=-1)
    movable = [m and j > last_fixed for j, m in enumerate(movable)]
    steps = spread(steps, need, land_step - t, movable)
    return None if steps is None else (steps, out)


def toward_base(data: PlannerData, server_m: np.ndarray, reach_m: float) -> np.ndarray:
    """The point of the line from the server towards its nearest base station whose link to the server
    needs ``reach_m`` (57) (the base station's position where that is nearer): the polytope range is
    a norm, so the point is the server's plus reach / range of the whole difference of it."""
    b = data.base_position(nearest_base(data, server_m))
    need = link_need_m(data, server_m, b)
    return b if need <= reach_m else server_m + (b - server_m) * (reach_m / need)


def chain_points(data: PlannerData, server_m: np.ndarray, base: int, hops: int) -> list[np.ndarray]:
    """Points evenly spaced on the line from the server to the base station, one per relay."""
    b = data.base_position(base)
    return [server_m + (b - server_m) * (k + 1) / (hops + 1) for k in range(hops)]


def relay_deliverable(data: PlannerData, pos: np.ndarray, windows, margin_m: float = 1.0) -> bool:
    """Whether at every sensing step the serving vehicle reaches a base directly, or through other
    vehicles (up to MAX_CHAIN) each in range of the next (57) with the initial R_con."""
    for p, first, last in windows:
        for i in range(first, last + 1):
            if path_home(data, pos, p, i, margin_m=margin_m, max_relays=MAX_CHAIN) is None:
                return False
    return True


def pulled_chain(data: PlannerData, server_m: np.ndarray, base: int, toward_m, ranges_m,
                 line_m=None) -> list[np.ndarray]:
    """The points of :func:`chain_points` (``line_m`` where the caller has them), each moved along
    the segment toward ``toward_m[k]`` (where relay k would be at that step without the relay: its own
    track) as far as its links allow: ``ranges_m[k]`` is the R_con [m] of the link from chain node k
    to node k + 1 (the server first, the base station last). A relay whose own track passes within
    range needs no detour at all; on the straight line every relay had to come to the line from the
    server to the base station, wherever its own route ran. Each point keeps its links to the nodes on
    either side within range ((57), the polytope norm) because the feasible set of one point with its
    neighbours held is convex and holds the point on the line; the relays are moved one after
    another, so each move keeps the last one's links. A point on the line that misses a range
    already stays where it is."""
    hops = len(toward_m)
    line_m = chain_points(data, server_m, base, hops) if line_m is None else line_m
    nodes = [np.asarray(server_m, dtype=float), *line_m, data.base_position(base)]
    for k in range(1, hops + 1):
        here = nodes[k]
        share = reach_toward(data, here, np.asarray(toward_m[k - 1], dtype=float),
                             [(nodes[k - 1], ranges_m[k - 1]), (nodes[k + 1], ranges_m[k])])
        nodes[k] = here + share * (np.asarray(toward_m[k - 1], dtype=float) - here)
    return nodes[1:-1]


def reach_toward(data: PlannerData, here_m: np.ndarray, target_m: np.ndarray, links) -> float:
    """The largest share s in [0, 1] for which here + s (target - here) keeps every link of ``links``
    ([(other node's position, R_con)]) within range (57): each direction xi of the polytope gives
    xi . (here - other) + s xi . (target - here) <= R_con, linear in s. 0 where ``here`` misses one."""
    xi = data.con_directions
    step = xi @ (np.asarray(target_m, dtype=float) - here_m)
    share = 1.0
    for other_m, r_con_m in links:
        slack = float(r_con_m) - xi @ (here_m - np.asarray(other_m, dtype=float))
        if np.any(slack < 0.0):
            return 0.0
        rising = step > 1e-12
        if np.any(rising):
            share = min(share, float(np.min(slack[rising] / step[rising])))
    return max(0.0, share)
