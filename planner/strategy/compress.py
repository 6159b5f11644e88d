"""Shorter plans from longer ones: remove steps of a plan's schedule while the trajectory LP still
finds positions for it."""

from __future__ import annotations

from planner.model.data import PlannerData
from planner.strategy.budget import Budget
from planner.strategy.candidate import Candidate
from planner.strategy.timing import candidate_timing
from planner.strategy.trajectory import Link, TimedRoute, Visit, plan_trajectories


def drop_step(data: PlannerData, routes, links, k: int, only: int | None = None):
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


def compress(data: PlannerData, candidate: Candidate, budget: Budget | None = None) -> Candidate | None:
    """A constructed plan made shorter step by step: remove one step of the schedule (every later
    event one step earlier) wherever the trajectory LP still finds positions, then re-optimise the
    acceleration cost. None if even the plan's own timing fails the LP. Stops when ``budget``
    (10 s by default) is spent."""
    budget = budget or Budget(10.0)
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
        while k < max(r.landing_step for r in routes) and not budget.expired():
            budget.tick(f"shortening a plan of {max(r.landing_step for r in routes)} steps")
            dropped = drop_step(data, routes, links, k, only)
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
