"""Plans built on the mission bound's routes: timing first, then positions by linear programming.

For each assignment of tasks to vehicles, least mission first (planner.strategy.routing), and each
mission time from the bound upwards:

1. every vehicle's route gets its least steps per leg, the slack spread over the legs nearest their
   speed limit, landing at the steps (40) allows (planner.strategy.timing);
2. the positions come from the trajectory LP (planner.strategy.trajectory), which also minimises the
   acceleration cost for that timing;
3. with communication, the data must reach a base station: direct, ferried within t_delay, or relayed
   by other vehicles (planner.strategy.link_search).

Each plan is returned as a :class:`Candidate` whose binaries and flows HiGHS then completes.
"""

from __future__ import annotations

import itertools

import numpy as np

from planner.bounds.mission import landing_steps
from planner.model.clock import now
from planner.model.data import PlannerData
from planner.strategy.budget import Budget
from planner.strategy.candidate import Candidate
from planner.strategy.link_search import with_links
from planner.strategy.pair_relays import pair_relays
from planner.strategy.routing import ranked_assignments
from planner.strategy.timing import timed_reference, timed_route, timed_visits, vehicle_route
from planner.strategy.trajectory import plan_trajectories

#: assignments tried at most, least mission first
RANKED_LIMIT = 2000
#: seconds for the timing search of two vehicles relaying for each other, per assignment and mission
PAIR_RELAYS_S = 3.0
#: share of the budget that pair_relays may take in all
PAIR_RELAYS_SHARE = 0.3
#: share of the budget after which plans longer than the mission being tried are offered anyway
HOLD_SHARE = 0.4


def bound_guided_plans(data: PlannerData, extra_steps: int = 3, budget: Budget | None = None, goal=None,
                       assignments=None, pair_relays_s: float = PAIR_RELAYS_S,
                       pair_relays_share: float = PAIR_RELAYS_SHARE, planned_s: float = 0.0,
                       beyond_without_plan: bool = False):
    """Candidates built on the mission bound's routes (module docstring), least mission first; a
    generator, so that the caller can stop at the first that completes: a plan longer than the mission
    being tried (relays may delay a server) is held back until that mission is tried, or until
    HOLD_SHARE of the budget is spent. ``goal`` (with ``shorter_than``, set by the caller once it has a
    plan) stops the search at missions that long. When ``budget`` is spent the generator yields None
    once: extended, it goes on from where it was. ``assignments`` (each vehicle's tasks, in any order)
    restricts the search to those; ``pair_relays_s`` is the time of each pair-relay timing search,
    ``pair_relays_share`` the share of the budget for all of them, or of ``planned_s`` where that is
    more: the seconds the caller means to give the whole search when ``budget`` is only its first
    part (else a first part spent on pair relays at missions that have none would leave the missions
    that do without any). Missions are tried up to ``extra_steps`` above the least one; with
    ``beyond_without_plan``, up to the horizon while the caller has no plan (``goal.shorter_than``
    unset): where t_delay forces relays, a plan may need many steps more than the bound.
    Stops when ``budget`` (10 s by default) is spent."""
    budget = budget or Budget(10.0)
    s = data.scenario
    comm = s.communication is not None
    ranked = list(ranked_assignments(data, budget, limit=RANKED_LIMIT))
    if assignments is not None:
        wanted = {tuple(tuple(sorted(tasks)) for tasks in a) for a in assignments}
        ranked = [b for b in ranked if tuple(tuple(sorted(tasks)) for tasks in b.assignment) in wanted]
    if not ranked:
        return
    lowest = ranked[0].eta_steps
    later: list[Candidate] = []  # plans longer than the mission being tried, offered when it is
    paired_s = 0.0  # seconds spent in pair_relays
    for eta in range(lowest, data.n + 1):
        if goal is not None and goal.shorter_than is not None and eta >= goal.shorter_than:
            return  # the caller has a plan this short already
        if eta > lowest + extra_steps and not (beyond_without_plan and (goal is None or goal.shorter_than is None)):
            break
        yield from _due(later, eta)
        for bound in ranked:
            if bound.eta_steps > eta:
                break
            if budget.expired() or (goal is not None and goal.over()):
                yield from _due(later, data.n)
                if goal is not None and goal.over():
                    return
                yield None  # paused: the caller may give ``budget`` more time (Budget.extend) and go on
                if budget.expired():
                    return
            if later and budget.elapsed_share() > HOLD_SHARE:
                yield from _due(later, data.n)  # held long enough: a plan now beats a shorter one later
            budget.tick(f"timing assignment {bound.assignment} for {eta} steps")
            least = [vehicle_route(data, p, bound.assignment[p])[0] for p in data.vehicles]
            lands = landing_steps(least, eta, s.t_separation_steps)
            if lands is None or max(lands) > data.n:
                continue
            timed = [timed_route(data, p, bound.assignment[p], lands[p]) for p in data.vehicles]
            if any(t is None for t in timed):
                continue
            routes = [timed_visits(data, t) for t in timed]
            reference = np.stack([timed_reference(data, p, timed[p]) for p in data.vehicles])
            plan = plan_trajectories(data, routes, reference)
            if plan is None:
                continue
            if comm:
                linked = with_links(data, bound.assignment, timed, plan, lands, budget)
                if linked is None and len(data.vehicles) == 2:  # more: with_links delays servers instead
                    for order in landing_orders(least, lands):
                        allowed = pair_relays_allowance(budget, planned_s, pair_relays_share, pair_relays_s, paired_s)
                        if allowed <= 0:
                            break
                        t_pair = now()
                        paired = pair_relays(data, bound.assignment, order, budget.sub(allowed))
                        paired_s += now() - t_pair
                        if paired is not None:
                            linked = (paired, order)
                            break
                if linked is None:
                    continue
                plan, lands = linked
            candidate = Candidate(plan.positions_m, lands, max(lands), bound.assignment)
            if candidate.mission_steps <= eta:
                yield candidate
            else:
                later.append(candidate)
    yield from _due(later, data.n)


def landing_orders(least: list[int], lands: list[int]) -> list[list[int]]:
    """``lands`` (the landing steps the bound gives, the vehicle with the longest least route last),
    then the same steps in every other order that each vehicle can reach by its least route
    ``least``: a vehicle that relays for another needs the slack more than its own route says."""
    out = [list(lands)]
    for perm in itertools.permutations(lands):
        if list(perm) not in out and all(step >= need for step, need in zip(perm, least)):
            out.append(list(perm))
    return out


def pair_relays_allowance(budget: Budget, planned_s: float, share: float, cap_s: float, spent_s: float) -> float:
    """Seconds for the next pair-relay timing search: at most ``cap_s``, and at most what is left of
    ``share`` of the search's time (``budget``'s, or ``planned_s`` where that is more) after the
    ``spent_s`` seconds the earlier ones took, within what ``budget`` has left."""
    planned = max(budget.deadline - budget.created, planned_s)
    return min(cap_s, share * planned - spent_s, budget.left())


def _due(later: list[Candidate], eta: int):
    """Take the plans of ``later`` with a mission of at most ``eta`` steps out of it, shortest first."""
    due = sorted((c for c in later if c.mission_steps <= eta), key=lambda c: (c.mission_steps, sum(c.landing_steps)))
    later[:] = [c for c in later if c.mission_steps > eta]
    yield from due
