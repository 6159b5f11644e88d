"""A previous plan made feasible again for a tighter R_con (the radio loop's next iteration)."""

from __future__ import annotations

import numpy as np

from planner.bounds.mission import Legs
from planner.model.data import PlannerData, initial_r_con_m
from planner.strategy.candidate import Candidate
from planner.strategy.geometry import base_in_range
from planner.strategy.pair_relays import relay_points
from planner.strategy.timing import candidate_timing, runs
from planner.strategy.trajectory import Link, TimedRoute, plan_trajectories


def repair(data: PlannerData, candidate: Candidate, previous_r_con_m=None) -> Candidate | None:
    """A plan made feasible again for the data's (tighter) R_con: its timing, and the links its data
    used under ``previous_r_con_m`` (the initial R_con everywhere by default), kept; the trajectory
    LP moves the positions until every such link fits the new R_con (57). None if it cannot."""
    if previous_r_con_m is None and data.r_con_m is not None:
        previous_r_con_m = initial_r_con_m(data.scenario)
    timing = candidate_timing(data, candidate, previous_r_con_m)
    if timing is None:
        return None
    routes, links = timing
    plan = plan_trajectories(data, routes, candidate.positions, links)
    if plan is None and len(data.vehicles) >= 2:
        plan = relay_where_out_of_range(data, candidate, routes, links)
    if plan is None:
        return None
    lands = [r.landing_step for r in routes]
    return Candidate(plan.positions_m, lands, max(lands), candidate.assignment)


def relay_where_out_of_range(data: PlannerData, candidate: Candidate, routes, links):
    """The repair's second try: a direct link (server to base) that no longer fits is replaced by a
    relay through another vehicle not itself out of range then, at points within the new R_con of
    both (one LP per run of steps, planner.strategy.relays.relay_points)."""
    pos = candidate.positions
    legs = [Legs(data, p) for p in data.vehicles]
    timed = [[(point, v.step) for point, v in zip(visit_points(data, r), r.visits)] + [("land", r.landing_step)]
             for r in routes]
    kept, out = [], {}
    for lk in links:
        if not data.is_vehicle(lk.b) and base_in_range(data, lk.a, pos[lk.a, lk.step], lk.step) is None:
            out.setdefault(lk.a, []).append((lk.step, lk.b))
        else:
            kept.append(lk)
    if not out:
        return None
    reference = pos.copy()
    cache: dict = {}
    busy: dict = {q: set(i for i, _ in out.get(q, ())) for q in data.vehicles}
    for p, items in out.items():
        for block in runs(sorted(i for i, _ in items)):
            base = dict(items)[block[0]]
            for q in data.vehicles:
                if q == p or busy[q] & set(block):
                    continue
                points = relay_points(data, legs[q], timed[q], block, pos[p], base, cache, p, q)
                if points is not None:
                    break
            else:
                return None
            busy[q] |= set(block)
            for i, point in zip(block, points):
                reference[q, i] = point
                kept += [Link(i, p, q), Link(i, q, base)]
    return plan_trajectories(data, routes, reference, kept)


def visit_points(data: PlannerData, route: TimedRoute) -> list[int]:
    """The waypoint index of each visit of a timed route (by its cube's centre)."""
    by_centre = {tuple(np.round(w.position_m, 6)): w.index for w in data.waypoints}
    return [by_centre[tuple(np.round(v.centre_m, 6))] for v in route.visits]
