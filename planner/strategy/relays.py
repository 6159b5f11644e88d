"""How the data of a constructed plan get home, for any number of vehicles and base stations.

At each sensing step (44) the server is kept in range of a base station where it already is (a
direct link, (57)). Where it is not, its data are stored and ferried into range when every message
then reaches a base within t_delay (52) (planner.strategy.ferry); otherwise other vehicles relay: one
vehicle (or a chain of two) gets fixed-time visits to points between the server and the base station
that needs the least range, inserted into its route wherever its timing allows
(:func:`relay_route`), and the trajectory LP holds every link of the chain at those steps. One search
(:func:`with_links`) serves every vehicle as server or relay; planner.strategy.pair_relays also
varies the timing of two vehicles that relay for each other.
"""

from __future__ import annotations

import copy
import itertools

import numpy as np

from ..data import PlannerData
from .budget import Budget
from .ferry import ferry_plan, ferry_schedule
from .geometry import bases_in_range, link_need_m, nearest_base
from .margins import RELAY_POINT_MARGIN_M
from .timing import (MAX_CHAIN, centre_m, path_home, reference_track, runs, safe_legs, sensing_steps, spread,
                     timed_visits, vehicle_route)
from .trajectory import Link, plan_trajectories

#: runs of steps relayed in one plan at most
MAX_PLACEMENTS = 40
#: options tried per run of steps in the depth-first relay search, and placements tried in all
OPTIONS_PER_RUN = 3
MAX_NODES = 60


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
    for gaps in itertools.islice(insertions, MAX_INSERTIONS):
        seq = []
        k = 0
        for g, pt in enumerate(points):
            while k < len(block_runs) and gaps[k] == g:
                seq += [("relay", block) for block in block_runs[k]]
                k += 1
            seq.append(("point", pt))
        t = start_step
        box_prev = start_box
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
            out.append((item if kind == "point" else ("relay", item[0]), box))
            box_prev = box
        if not ok or t > land_step:
            continue
        last_fixed = max([j for j, m in enumerate(movable) if not m], default=-1)
        movable = [m and j > last_fixed for j, m in enumerate(movable)]
        steps = spread(steps, need, land_step - t, movable)
        if steps is None:
            continue
        at_steps = start_step + np.cumsum(steps)
        timed = list(frozen) + [(item, int(i)) for (item, _), i in zip(out, at_steps) if not isinstance(item, tuple)]
        events = ([(i, (box[0] + box[1]) / 2) for i, box in prefix]
                  + [(int(i), (box[0] + box[1]) / 2) for (_, box), i in zip(out, at_steps)])
        return timed, events
    return None


def _chain_points(data: PlannerData, server_m: np.ndarray, base: int, hops: int) -> list[np.ndarray]:
    """Points evenly spaced on the line from the server to the base station, one per relay."""
    b = data.base_position(base)
    return [server_m + (b - server_m) * (k + 1) / (hops + 1) for k in range(hops)]


def with_links(data: PlannerData, assignment, timed, plan, lands, budget: Budget | None = None,
               max_delay: int | None = None):
    """The plan ``plan`` (Trajectories for the timed itineraries ``timed``, landing at ``lands``) with a
    way home for every sensing step: direct where a base is in range, stored and ferried where
    t_delay allows, relayed otherwise by another vehicle or a chain of ``MAX_CHAIN``, run by run of
    steps, earliest first (for a ferrying server, the run of its first message that would be late).
    Where no vehicle can be at the relay points in time, the server waits: its itinerary from that run
    on comes up to ``max_delay`` steps later (to the horizon by default), and a relay may postpone
    its own tasks. A depth-first search over the placements (:func:`_search`) backs out of a choice
    that leaves a later run without a relay. Returns (Trajectories, landing steps) or None."""
    s = data.scenario
    P = list(data.vehicles)
    max_delay = data.n if max_delay is None else max_delay
    state = _search(_LinkSearch(data, assignment, timed, plan.positions_m, lands), max_delay, budget, [MAX_NODES])
    if state is None:
        return None
    links = list(state.relay_links)
    for p in P:  # every vehicle's own data on the final itineraries: direct, relayed above, or ferried
        direct, out = split_links(data, p, state.timed[p], state.reference[p])
        links += direct
        missing = [i for i in out if i not in state.relayed[p]]
        if missing:
            sensing = [i for i in sensing_steps(state.timed[p], data) if i not in state.relayed[p]]
            ferried = ferry_schedule(data, state.reference, p, sensing) if s.t_delay_steps > 0 else None
            if ferried is None:
                return None
            links += ferried
    routes = [timed_visits(data, state.timed[p]) for p in P]
    out = plan_trajectories(data, routes, state.reference, list(dict.fromkeys(links)))
    return None if out is None else (out, state.lands)


class _LinkSearch:
    """The itineraries of :func:`with_links` as relays are placed: timed routes, reference positions,
    landing steps, relay visits and links, and which steps each vehicle relays or is relayed at."""

    def __init__(self, data, assignment, timed, positions_m, lands):
        self.data = data
        self.assignment = assignment
        self.timed = [list(t) for t in timed]
        self.reference = positions_m.copy()
        self.lands = list(lands)
        P = list(data.vehicles)
        self.blocks = {q: [] for q in P}        # relay visits per vehicle: [(step, point)]
        self.busy = {q: set() for q in P}       # steps at which a vehicle relays
        self.relayed = {q: set() for q in P}    # steps at which a vehicle's own data are relayed
        self.relay_links: list[Link] = []

    def unserved_run(self, p):
        """The earliest run of steps at which p's data have no way home, or None."""
        data = self.data
        _, out = split_links(data, p, self.timed[p], self.reference[p])
        out = [i for i in out if i not in self.relayed[p]]
        if not out:
            return None
        if data.scenario.t_delay_steps > 0:
            sensing = [i for i in sensing_steps(self.timed[p], data) if i not in self.relayed[p]]
            _, late = ferry_plan(data, self.reference, p, sensing)
            if late is None:
                return None
            for run in runs(out):
                if run[0] <= late <= run[-1] or run[0] >= late:
                    return run
            return runs(out)[-1]
        return runs(out)[0]

    def copy(self) -> "_LinkSearch":
        out = copy.copy(self)
        out.timed = [list(t) for t in self.timed]
        out.reference = self.reference.copy()
        out.lands = list(self.lands)
        out.blocks = {q: list(b) for q, b in self.blocks.items()}
        out.busy = {q: set(b) for q, b in self.busy.items()}
        out.relayed = {q: set(b) for q, b in self.relayed.items()}
        out.relay_links = list(self.relay_links)
        return out

    def options(self, p, run, max_delay) -> list:
        """Ways to relay p over ``run``, earliest last landing first (the least delay on ties): for
        each delay of p from 0 to ``max_delay`` (none where p relays, or is relayed, later), the
        first chain that fits; [(last landing, delay, (chain, itineraries, base, landings))]."""
        later = [i for i in self.busy[p] | self.relayed[p] if i >= run[0]]
        delays = range(0, max_delay + 1) if not later else range(1)  # relays placed later keep their timing
        found = []
        for delay in delays:
            if delay and not self._can_delay(p, delay):
                continue
            if len(found) >= OPTIONS_PER_RUN and self.lands[p] + delay >= sorted(f[0] for f in found)[OPTIONS_PER_RUN - 1]:
                break  # p itself would land no earlier than the options found: later delays cannot do better
            got = self._chain(p, run, delay, max_delay)
            if got is not None:
                found.append((max(got[3]), delay, got))
        return sorted(found, key=lambda f: (f[0], f[1]))

    def apply(self, p, run, option) -> None:
        """Place one option of :meth:`options`: delay p, re-time the chain, add its links."""
        _, delay, (chain, trial, base, lands) = option
        if delay:
            self._delay(p, run[0], delay)
        for q in chain:
            self.lands[q] = lands[q]
        for q, (new_blocks, (timed_q, events)) in trial.items():
            self.blocks[q] = new_blocks
            self.timed[q] = timed_q
            self.reference[q] = reference_track(self.data, q, events)
            self.busy[q] |= {i + delay for i in run}
        nodes = [p, *chain]
        for i in run:
            j = i + delay
            self.relay_links += [Link(j, a, b) for a, b in zip(nodes, nodes[1:])] + [Link(j, nodes[-1], base)]
            self.relayed[p].add(j)

    def _can_delay(self, p, delay) -> bool:
        lands = list(self.lands)
        lands[p] += delay
        return _separated(lands, self.data.scenario.t_separation_steps) and lands[p] <= self.data.n

    def _delay(self, p, first, delay) -> None:
        """Vehicle p's itinerary from step ``first`` on comes ``delay`` steps later (it loiters)."""
        self.timed[p] = [(pt, i + delay if i >= first else i) for pt, i in self.timed[p]]
        self.lands[p] += delay
        self.relayed[p] = {i + delay if i >= first else i for i in self.relayed[p]}
        events = [(i, centre_m(self.data, pt)) for pt, i in self.timed[p]] + self.blocks[p]  # its relay visits too
        self.reference[p] = reference_track(self.data, p, events)

    def _chain(self, p, run, delay, max_delay):
        """The first chain (one vehicle, then two) that can be at the relay points at the run's steps
        shifted by ``delay``: (chain, {q: (relay visits, relay_route result)}, base, landing steps)
        or None."""
        data = self.data
        steps = [i + delay for i in run]
        where = {i + delay: self.reference[p, i] for i in run}  # p's positions, later by delay
        base = nearest_base(data, where[steps[0]])
        # a relay keeps its itinerary up to the last step its own data are relayed at (those relays
        # stay valid) and may re-time the rest: postpone its own tasks, land later
        frozen_to = {q: max(self.relayed[q], default=0) for q in data.vehicles}
        others = [q for q in data.vehicles if q != p and not (self.busy[q] & set(steps)) and steps[0] > frozen_to[q]]
        for hops in range(1, MAX_CHAIN + 1):
            points = {j: _chain_points(data, where[j], base, hops) for j in steps}
            hop_m = max(link_need_m(data, a, b) for j in steps
                        for a, b in zip([where[j], *points[j]], [*points[j], data.base_position(base)]))
            widest_m = float(np.min(np.max(data.r_con_m[:, :, steps], axis=(0, 1))))  # the best pair's, per step
            if hop_m > widest_m - RELAY_POINT_MARGIN_M:
                continue  # the hops of this chain are too long for any pair's R_con (57)
            mid = np.mean([points[j][0] for j in steps], axis=0)
            order = sorted(others, key=lambda q: float(np.min(np.linalg.norm(self.reference[q, steps] - mid, axis=1))))
            for chain in itertools.permutations(order, hops):
                trial = {}
                lands = list(self.lands)
                lands[p] += delay
                for k, q in enumerate(chain):
                    new_blocks = sorted(self.blocks[q] + [(j, points[j][k]) for j in steps], key=lambda b: b[0])
                    got = None
                    frozen = [(pt, i) for pt, i in self.timed[q] if i <= frozen_to[q] and pt != "land"]
                    for land in self._landings(q, lands, max_delay):  # the relay may land later too
                        got = relay_route(data, q, self.assignment[q], land, new_blocks,
                                          _route_of(self.timed[q]), frozen)
                        if got is not None:
                            lands[q] = land
                            break
                    if got is None:
                        break
                    trial[q] = (new_blocks, got)
                if len(trial) == hops:
                    return chain, trial, base, lands
        return None

    def _landings(self, q, lands, max_delay):
        """Landing steps for q from its own up to ``max_delay`` later, kept t_separation from the others'."""
        sep = self.data.scenario.t_separation_steps
        others = [l for k, l in enumerate(lands) if k != q]
        for land in range(lands[q], min(lands[q] + max_delay, self.data.n) + 1):
            if all(abs(land - l) >= sep for l in others):
                yield land


def _search(state, max_delay, budget, nodes_left, depth=0):
    """Depth-first over the placements: the earliest run of any vehicle without a way home first
    (relays may re-time others), its OPTIONS_PER_RUN best options (earliest last landing) in turn;
    MAX_NODES placements tried at most. Returns the state with every run placed, or None."""
    if depth > MAX_PLACEMENTS or nodes_left[0] <= 0 or (budget is not None and budget.expired()):
        return None
    pending = [(run, p) for p in state.data.vehicles for run in [state.unserved_run(p)] if run is not None]
    if not pending:
        return state
    run, p = min(pending)
    for option in state.options(p, run, max_delay)[:OPTIONS_PER_RUN]:
        nodes_left[0] -= 1
        nxt = state.copy()
        nxt.apply(p, run, option)
        done = _search(nxt, max_delay, budget, nodes_left, depth + 1)
        if done is not None:
            return done
    return None


def _separated(lands, separation_steps) -> bool:
    ordered = sorted(lands)
    return all(b - a >= separation_steps for a, b in zip(ordered, ordered[1:]))


def _route_of(timed_q):
    """The order of vehicle q's timed itinerary as a route [(point, 0)] for :func:`relay_route`, which
    computes the steps of every leg itself."""
    return [(point, 0) for point, _ in timed_q]


def relay_deliverable(data: PlannerData, pos: np.ndarray, windows, margin_m: float = 1.0) -> bool:
    """Whether at every sensing step the serving vehicle reaches a base directly, or through other
    vehicles (up to MAX_CHAIN) each in range of the next (57) with the initial R_con."""
    for p, first, last in windows:
        for i in range(first, last + 1):
            if path_home(data, pos, p, i, margin_m=margin_m, max_relays=MAX_CHAIN) is None:
                return False
    return True
