"""How the data of a constructed plan get home, for any number of vehicles and base stations.

At each sensing step (44) the server is kept in range of a base station where it already is (a
direct link, (57)). Where it is not, its data are stored and ferried into range when every message
then reaches a base within t_delay (52) (planner.strategy.ferry); otherwise the server flies into
range itself, another vehicle takes the data and carries them home (store and forward, (48)-(52)),
or other vehicles relay: one vehicle (or a chain of two) gets fixed-time visits to points between the
server and the base station that needs the least range, inserted into its route wherever its timing
allows (planner.strategy.relays.relay_route), and the trajectory LP holds every link of the chain at
those steps. One search (:func:`with_links`) serves every vehicle as server or relay;
planner.strategy.pair_relays also varies the timing of two vehicles that relay for each other.
"""

from __future__ import annotations

import copy
import itertools

import numpy as np

from planner.model.data import PlannerData
from planner.strategy.budget import Budget
from planner.strategy.ferry import ferry_plan, ferry_point, ferry_schedule
from planner.strategy.geometry import link_need_m, nearest_base, pair_r_con_m
from planner.strategy.margins import RELAY_POINT_MARGIN_M, SIMULATION_RANGE_MARGIN_M
from planner.strategy.relays import chain_points, pulled_chain, relay_route, split_links, toward_base
from planner.strategy.timing import MAX_CHAIN, reference_m, reference_track, runs, sensing_steps, timed_visits
from planner.strategy.trajectory import Link, plan_trajectories

#: runs of steps relayed in one plan at most
MAX_PLACEMENTS = 40
#: options tried per run of steps in the depth-first relay search, and placements tried in all
OPTIONS_PER_RUN = 3
MAX_NODES = 60
#: relay points pulled from the line between the server and the base station toward each relay's own
#: track, within range (planner.strategy.relays.pulled_chain), instead of evenly spaced on the line
PULL_RELAY_POINTS = True

def with_links(data: PlannerData, assignment, timed, plan, lands, budget: Budget | None = None,
               max_delay: int | None = None):
    """The plan ``plan`` (Trajectories for the timed itineraries ``timed``, landing at ``lands``) with a
    way home for every sensing step: direct where a base is in range, stored and ferried where
    t_delay allows, relayed otherwise by another vehicle or a chain of ``MAX_CHAIN``, run by run of
    steps, earliest first (for a ferrying server, the run of its first message that would be late).
    Where no vehicle can be at the relay points in time, the server waits: its itinerary from that run
    on comes up to ``max_delay`` steps later (to the horizon by default), and a relay may postpone
    its own tasks. A depth-first search over the placements (:func:`_search`) backs out of a choice
    that leaves a later run without a relay. The relay points are pulled toward the relays' own
    tracks (``PULL_RELAY_POINTS``); where the trajectory LP finds no trajectories through a placement
    with pulled points (they lie at the edge of range), the search runs again with the points on the
    straight line. Returns (Trajectories, landing steps) or None."""
    max_delay = data.n if max_delay is None else max_delay
    pulled = PULL_RELAY_POINTS and _placed(data, assignment, timed, plan, lands, budget, max_delay, pull=True)
    if pulled:
        return pulled
    if pulled is None:  # nothing placed, or no pulled chain in the placement: the line gives the same
        return None
    return _placed(data, assignment, timed, plan, lands, budget, max_delay, pull=False) or None


def _placed(data, assignment, timed, plan, lands, budget, max_delay, pull: bool):
    """:func:`with_links` with the relay points pulled toward the relays' tracks or on the straight
    line (``pull``): (Trajectories, landing steps); None where the search places nothing, False
    where it placed pulled chain points and the trajectory LP then found no trajectories."""
    s = data.scenario
    P = list(data.vehicles)
    search = _LinkSearch(data, assignment, timed, plan.positions_m, lands, pull=pull)
    state = _search(search, max_delay, budget, [MAX_NODES])
    if state is None:
        return None
    links = list(state.relay_links)
    for p in P:  # every vehicle's own data on the final itineraries: direct, relayed above, or ferried
        direct, out = split_links(data, p, state.timed[p], state.reference[p])
        links += direct
        missing = [i for i in out if i not in state.relayed[p]]
        if missing or state.carried[p]:
            sensing = [i for i in sensing_steps(state.timed[p], data) if i not in state.relayed[p]]
            ferried = (ferry_schedule(data, state.reference, p, sensing, carried=state.carried[p])
                       if s.t_delay_steps > 0 else None)
            if ferried is None:
                return None
            links += ferried
    routes = [timed_visits(data, state.timed[p]) for p in P]
    out = plan_trajectories(data, routes, state.reference, list(dict.fromkeys(links)))
    if out is None:
        return False if pull and state.pulled else None
    return out, state.lands


class _LinkSearch:
    """The itineraries of :func:`with_links` as relays are placed: timed routes, reference positions,
    landing steps, relay visits and links, and which steps each vehicle relays or is relayed at."""

    def __init__(self, data, assignment, timed, positions_m, lands, pull: bool = PULL_RELAY_POINTS):
        self.data = data
        self.pull = pull                        # chain points pulled toward the relays' tracks
        self.pulled = False                     # whether a placed chain's points were pulled
        self.assignment = assignment
        self.timed = [list(t) for t in timed]
        self.reference = positions_m.copy()
        self.lands = list(lands)
        P = list(data.vehicles)
        self.blocks = {q: [] for q in P}        # relay visits per vehicle: [(step, point)]
        self.busy = {q: set() for q in P}       # steps at which a vehicle relays
        self.relayed = {q: set() for q in P}    # steps at which a vehicle's own data are relayed
        self.carried = {q: [] for q in P}       # steps of the messages a vehicle took from others
        self.holds_to = {q: 0 for q in P}       # the last step by which it must deliver them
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
            _, late = ferry_plan(data, self.reference, p, sensing, carried=self.carried[p])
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
        out.carried = {q: list(b) for q, b in self.carried.items()}
        out.holds_to = dict(self.holds_to)
        out.relay_links = list(self.relay_links)
        return out

    def options(self, p, run, max_delay) -> list:
        """Ways to get p's data of ``run`` home, earliest last landing first (the least delay on ties):
        p carries them into range itself (:meth:`_ferries`); another vehicle takes them and carries
        them (:meth:`_handovers`); or, for each delay of p from 0 to ``max_delay`` (none where p
        relays, is relayed, or carries data for others later), the first relay chain that fits.
        [(last landing, delay, kind, payload)], kind "ferry", "handover" or "chain"."""
        later = [i for i in self.busy[p] | self.relayed[p] | {self.holds_to[p]} if i >= run[0]]
        delays = range(0, max_delay + 1) if not later else range(1)  # relays placed later keep their timing
        found = self._ferries(p, run, max_delay) + self._handovers(p, run, max_delay)
        for delay in delays:
            if delay and not self._can_delay(p, delay):
                continue
            if len(found) >= OPTIONS_PER_RUN and self.lands[p] + delay >= sorted(f[0] for f in found)[OPTIONS_PER_RUN - 1]:
                break  # p itself would land no earlier than the options found: later delays cannot do better
            got = self._chain(p, run, delay, max_delay)
            if got is not None:
                found.append((max(got[3]), delay, "chain", got))
        return sorted(found, key=lambda f: (f[0], f[1]))

    def apply(self, p, run, option) -> None:
        """Place one option of :meth:`options`."""
        _, delay, kind, payload = option
        if kind == "ferry":  # p's own visit into range; its uploads are found on the final itineraries
            blocks, got, lands = payload
            self._retime(p, blocks, got)
            self.lands[p] = lands[p]
            return
        if kind == "handover":  # q takes the run's messages from p and uploads them itself (48)-(52)
            q, blocks, got, lands = payload
            self._retime(q, blocks, got)
            self.lands[q] = lands[q]
            self.busy[q] |= set(run)
            self.carried[q] += list(run)
            self.holds_to[q] = max(self.holds_to[q], min(run[-1] + self.data.scenario.t_delay_steps, self.data.n))
            self.relay_links += [Link(i, p, q) for i in run]
            self.relayed[p] |= set(run)
            return
        chain, trial, base, lands = payload
        self.pulled = self.pulled or self.pull
        if delay:
            self._delay(p, run[0], delay)
        for q in chain:
            self.lands[q] = lands[q]
        for q, (new_blocks, got) in trial.items():
            self._retime(q, new_blocks, got)
            self.busy[q] |= {i + delay for i in run}
        nodes = [p, *chain]
        for i in run:
            j = i + delay
            self.relay_links += [Link(j, a, b) for a, b in zip(nodes, nodes[1:])] + [Link(j, nodes[-1], base)]
            self.relayed[p].add(j)

    def _retime(self, q, blocks, got) -> None:
        """Vehicle q's new itinerary: its fixed-time visits ``blocks`` and relay_route's result ``got``."""
        timed_q, events = got
        self.blocks[q] = blocks
        self.timed[q] = timed_q
        self.reference[q] = reference_track(self.data, q, events)

    def _frozen_to(self, q) -> int:
        """The last step up to which q's itinerary must stay as it is: its data relayed then, or the
        data it carries for others to deliver by then."""
        return max([0, *self.relayed[q], self.holds_to[q]])

    def _visits(self, q, blocks, max_delay, frozen_to):
        """relay_route for q with the fixed-time visits ``blocks``, its visits up to ``frozen_to`` kept,
        landing as early as it can from its own landing step on: (relay_route's result, landings) or None."""
        frozen = [(pt, i) for pt, i in self.timed[q] if i <= frozen_to and pt != "land"]
        for land in self._landings(q, self.lands, max_delay):
            got = relay_route(self.data, q, self.assignment[q], land, blocks, _route_of(self.timed[q]), frozen)
            if got is not None:
                lands = list(self.lands)
                lands[q] = land
                return got, lands
        return None

    def _deadline_steps(self, run, after: int) -> range:
        """The steps after ``after`` at which the first message of ``run`` can still be uploaded (52)."""
        return range(after + 1, min(run[0] + self.data.scenario.t_delay_steps, self.data.n) + 1)

    def _ferries(self, p, run, max_delay) -> list:
        """Ways for p to carry the data of ``run`` into range itself (52): a fixed-time visit to a point
        in range of the nearest base station (:func:`ferry_point`, at two depths) at a step after the
        run and before its first message is late, inserted into p's route after its visits up to the
        run (and up to any step its data are relayed at, or it carries data to deliver by: those stay
        valid), earliest step first; kept where the run's data then arrive in time."""
        data = self.data
        if data.scenario.t_delay_steps <= 0:
            return []
        frozen_to = max(run[-1], self._frozen_to(p))
        found = []
        for blocks, got in self._upload_visits(p, self.blocks[p], run, frozen_to, max_delay, frozen_to):
            found.append((max(got[1]), 0, "ferry", (blocks, got[0], got[1])))
            if len(found) >= OPTIONS_PER_RUN:
                break
        return found

    def _upload_visits(self, q, blocks, run, after: int, max_delay, frozen_to: int, carried=()):
        """q's itineraries with one more fixed-time visit into range (:meth:`_upload_points`) at a step
        after ``after`` and before the run's first message is late, besides ``blocks``, that deliver
        the run's data (and ``carried``) in time: (blocks, :meth:`_visits` result), earliest step first."""
        for step in self._deadline_steps(run, after):
            for point in self._upload_points(q, self.reference[q, step], step):
                more = sorted(blocks + [(step, point)], key=lambda b: b[0])
                got = self._visits(q, more, max_delay, frozen_to)
                if got is not None and self._delivered(q, run, got[0], carried=carried):
                    yield more, got

    def _upload_points(self, q, here_m, step) -> list[np.ndarray]:
        """Points in range of the base station nearest ``here_m`` for q to upload at ``step``: half a
        step and a whole step deep inside R_con less the simulation's margin (uploads take steps)."""
        hop_m = self.data.v_max(q) * self.data.scenario.dt_s
        base = nearest_base(self.data, here_m)
        return [ferry_point(self.data, q, here_m, base, step, SIMULATION_RANGE_MARGIN_M + depth * hop_m)
                for depth in (0.5, 1.0)]

    def _handovers(self, p, run, max_delay) -> list:
        """Ways for another vehicle q to take p's data of ``run`` and deliver them itself (store and
        forward, (48)-(52)): at each step of the run q visits the point of the line from p towards the
        base station that is just in range of p (57), and then, where its route does not pass in
        range before the run's first message is late, a point in range (:meth:`_upload_points`)."""
        data = self.data
        s = data.scenario
        if s.t_delay_steps <= 0:
            return []
        where = {i: self.reference[p, i] for i in run}
        found = []
        others = [q for q in data.vehicles if q != p and not (self.busy[q] & set(run)) and run[0] > self._frozen_to(q)]
        mid = np.mean(list(where.values()), axis=0)
        for q in sorted(others, key=lambda q: float(np.min(np.linalg.norm(self.reference[q, run] - mid, axis=1)))):
            reach_m = min(pair_r_con_m(data, p, q, i) for i in run) - RELAY_POINT_MARGIN_M
            points = [(i, toward_base(data, where[i], reach_m)) for i in run]
            blocks = sorted(self.blocks[q] + points, key=lambda b: b[0])
            got = self._visits(q, blocks, max_delay, self._frozen_to(q))
            if got is not None and not self._delivered(q, run, got[0], carried=run):
                blocks, got = next(self._upload_visits(q, blocks, run, run[-1], max_delay, self._frozen_to(q),
                                                       carried=run), (blocks, None))
            if got is not None:
                found.append((max(got[1]), 0, "handover", (q, blocks, got[0], got[1])))
                if len(found) >= OPTIONS_PER_RUN:
                    return found
        return found

    def _delivered(self, q, run, got, carried=()) -> bool:
        """Whether on q's itinerary ``got`` (relay_route's) what q stores (its own data not relayed,
        what it carries for others, and ``carried``) reaches a base in time (52) up to the run."""
        timed_q, events = got
        pos = self.reference.copy()
        pos[q] = reference_track(self.data, q, events)
        sensing = [i for i in sensing_steps(timed_q, self.data) if i not in self.relayed[q]]
        _, late = ferry_plan(self.data, pos, q, sensing, carried=[*self.carried[q], *carried])
        return late is None or late > run[-1]

    def _can_delay(self, p, delay) -> bool:
        lands = list(self.lands)
        lands[p] += delay
        return _separated(lands, self.data.scenario.t_separation_steps) and lands[p] <= self.data.n

    def _delay(self, p, first, delay) -> None:
        """Vehicle p's itinerary from step ``first`` on comes ``delay`` steps later (it loiters)."""
        self.timed[p] = [(pt, i + delay if i >= first else i) for pt, i in self.timed[p]]
        self.lands[p] += delay
        self.relayed[p] = {i + delay if i >= first else i for i in self.relayed[p]}
        events = [(i, reference_m(self.data, pt)) for pt, i in self.timed[p]] + self.blocks[p]  # its relay visits too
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
        frozen_to = {q: self._frozen_to(q) for q in data.vehicles}
        others = [q for q in data.vehicles if q != p and not (self.busy[q] & set(steps)) and steps[0] > frozen_to[q]]
        for hops in range(1, MAX_CHAIN + 1):
            points = {j: chain_points(data, where[j], base, hops) for j in steps}
            hop_m = max(link_need_m(data, a, b) for j in steps
                        for a, b in zip([where[j], *points[j]], [*points[j], data.base_position(base)]))
            widest_m = float(np.min(np.max(data.r_con_m[:, :, steps], axis=(0, 1))))  # the best pair's, per step
            if hop_m > widest_m - RELAY_POINT_MARGIN_M:
                continue  # the hops of this chain are too long for any pair's R_con (57)
            mid = np.mean([points[j][0] for j in steps], axis=0)
            order = sorted(others, key=lambda q: float(np.min(np.linalg.norm(self.reference[q, steps] - mid, axis=1))))
            for chain in itertools.permutations(order, hops):
                at = self._pulled(p, chain, steps, where, base, points) if self.pull else points
                trial = {}
                lands = list(self.lands)
                lands[p] += delay
                for k, q in enumerate(chain):
                    new_blocks = sorted(self.blocks[q] + [(j, at[j][k]) for j in steps], key=lambda b: b[0])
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

    def _pulled(self, p, chain, steps, where, base, line) -> dict:
        """The chain's relay points at ``steps`` for the vehicles ``chain`` (nearest the server first):
        its points on the straight line (``line``, per step) each pulled toward that vehicle's own
        track (planner.strategy.relays.pulled_chain) within its links' R_con less RELAY_POINT_MARGIN_M."""
        nodes = [p, *chain, base]
        out = {}
        for j in steps:
            ranges = [pair_r_con_m(self.data, a, b, j) - RELAY_POINT_MARGIN_M for a, b in zip(nodes, nodes[1:])]
            out[j] = pulled_chain(self.data, where[j], base, [self.reference[q, j] for q in chain], ranges, line[j])
        return out

    def _landings(self, q, lands, max_delay):
        """Landing steps for q from its own up to ``max_delay`` later, kept t_separation from the others'."""
        sep = self.data.scenario.t_separation_steps
        others = [l for k, l in enumerate(lands) if k != q]
        for land in range(lands[q], min(lands[q] + max_delay, self.data.n) + 1):
            if all(abs(land - l) >= sep for l in others):
                yield land


def _search(state, max_delay, budget, nodes_left, depth=0, best=None):
    """Depth-first over the placements: the earliest run of any vehicle without a way home first
    (relays may re-time others), its OPTIONS_PER_RUN best options (earliest last landing) in turn;
    MAX_NODES placements tried at most. Returns the state with every run placed that lands earliest
    (last landing, then the sum of the landings) among those met, or None. No placement lands any
    vehicle earlier, so a branch that lands no earlier than the best so far is cut."""
    best = [None] if best is None else best
    key = (max(state.lands), sum(state.lands))
    if best[0] is not None and key >= (max(best[0].lands), sum(best[0].lands)):
        return best[0]
    if depth > MAX_PLACEMENTS or nodes_left[0] <= 0 or (budget is not None and budget.expired()):
        return best[0]
    pending = [(run, p) for p in state.data.vehicles for run in [state.unserved_run(p)] if run is not None]
    if not pending:
        best[0] = state
        return state
    run, p = min(pending)
    for option in state.options(p, run, max_delay)[:OPTIONS_PER_RUN]:
        nodes_left[0] -= 1
        nxt = state.copy()
        nxt.apply(p, run, option)
        _search(nxt, max_delay, budget, nodes_left, depth + 1, best)
    return best[0]


def _separated(lands, separation_steps) -> bool:
    ordered = sorted(lands)
    return all(b - a >= separation_steps for a, b in zip(ordered, ordered[1:]))


def _route_of(timed_q):
    """The order of vehicle q's timed itinerary as a route [(point, 0)] for :func:`relay_route`, which
    computes the steps of every leg itself."""
    return [(point, 0) for point, _ in timed_q]
