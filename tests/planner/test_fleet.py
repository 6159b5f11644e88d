"""Plans for fleets of more than two UAVs: the scalable mission bound and assignments, the relay search
for n vehicles (chains, several bases), no-fly zones in constructed plans, and the time budget."""

import io
import itertools
import time

import numpy as np
import pytest

from planner import PlannerData, SolveOptions, plan_once
from planner.bounds import mission as mb
from planner.model.constraints.nofly import zone_faces
from planner.strategy.bound_guided import bound_guided_plans
from planner.strategy.budget import Budget
from planner.strategy.geometry import base_in_range, detour_xy, segment_meets_polygon
from planner.strategy.routing import local_search_assignments
from planner.strategy.timing import candidate_timing, timed_reference, timed_route, timed_visits, vehicle_route
from planner.strategy.trajectory import plan_trajectories

from .tiny import completed, scenario


def fleet_scenario(vehicles=3, tasks=None, bases=None, horizon_s=200.0, t_delay_s=0.0, **extra):
    uavs = [dict(name=f"uav{k + 1}", initial_position_m=[150.0, 500.0, 150.0 + 60 * k]) for k in range(vehicles)]
    return scenario(landing_m=[150.0, 500.0, 200.0], horizon_s=horizon_s, vehicles=uavs,
                    base_stations=bases or [dict(name="base", position_m=[100.0, 500.0, 50.0])],
                    tasks=tasks or [dict(name="far", waypoints_m=[[1900.0, 500.0, 200.0]])],
                    communication=dict(t_delay_s=t_delay_s, r_con_initial_m=750.0), **extra)


SPREAD_TASKS = [dict(name="A", waypoints_m=[[600.0, 200.0, 200.0], [800.0, 200.0, 200.0]]),
                dict(name="B", waypoints_m=[[700.0, 800.0, 200.0]]),
                dict(name="C", waypoints_m=[[500.0, 500.0, 200.0], [650.0, 600.0, 200.0], [800.0, 700.0, 200.0]])]


# --- the mission bound and the assignments -------------------------------------------------------

def test_capped_route_bound_is_a_valid_lower_bound(tin, monkeypatch):
    # with the exact DP capped at one task, larger sets take the largest bound of their subsets:
    # never above the exact least route, and never below any of its subsets' exact values
    data = PlannerData(fleet_scenario(vehicles=1, tasks=SPREAD_TASKS, t_delay_s=30.0), tin)
    exact = {mask: mb.route_steps(data, 0, mb.tasks_of(mask)) for mask in range(8)}
    monkeypatch.setattr(mb, "EXACT_STATES", 4)  # one task of up to three waypoints
    table = mb.RouteTable(data, 0)
    for mask in range(8):
        assert table.lower(mask) <= exact[mask]
        for sub in range(8):
            if sub & mask == sub and bin(sub).count("1") <= 1:
                assert table.lower(mask) >= exact[sub]
    assert table.lower(7) < exact[7]  # the cap did weaken the full set (the test means something)


def test_assignment_ranking_matches_brute_force(tin):
    data = PlannerData(fleet_scenario(tasks=SPREAD_TASKS, t_delay_s=30.0), tin)
    ranking = mb.assignment_bounds(data)
    assert ranking.exhaustive and len(ranking) == 3 ** 3
    sep = data.scenario.t_separation_steps
    brute = {}
    for assign in itertools.product(range(3), repeat=3):
        per = tuple(tuple(t for t in range(3) if assign[t] == p) for p in range(3))
        brute[per] = mb.landing_spread([mb.route_steps(data, p, per[p]) for p in range(3)], sep)
    ranked = list(ranking)
    assert {b.assignment: b.eta_steps for b in ranked} == brute
    assert [b.eta_steps for b in ranked] == sorted(b.eta_steps for b in ranked)
    assert ranking.least_eta_steps == min(brute.values())


def _interleavings(seqs):
    """Every order of the waypoints of ``seqs`` that keeps each sequence's own order."""
    if not any(seqs):
        yield ()
        return
    for k, seq in enumerate(seqs):
        if seq:
            for rest in _interleavings(seqs[:k] + [seq[1:]] + seqs[k + 1:]):
                yield (seq[0],) + rest


def _brute_route_steps(data, p, tasks):
    """The least landing step over every interleaving, leg by leg (a second implementation of the DP)."""
    legs = mb.Legs(data, p)
    seqs = [[w.index for w in data.task_waypoints(t)] for t in tasks]
    task_of = {w: k for k, seq in enumerate(seqs) for w in seq}
    best = None
    for order in _interleavings(seqs):
        last, total = "start", 0
        for w in order:
            same_task = last != "start" and task_of[last] == task_of[w]
            total += legs.steps(last, w, at_least=1 if (same_task or last == "start") else 0)
            last = w
        total += legs.steps(last, "land", at_least=1 if last == "start" else 0)
        best = total if best is None else min(best, total)
    return best


@pytest.mark.parametrize("speeds", [(10.0, 10.0, 10.0), (10.0, 14.0, 10.0)])
def test_vehicles_of_one_speed_share_the_route_dp_and_it_stays_exact(tin, speeds):
    sc = fleet_scenario(tasks=SPREAD_TASKS, t_delay_s=30.0)
    sc = sc.model_copy(update={"vehicles": [v.model_copy(update={"v_max_mps": speed})
                                            for v, speed in zip(sc.vehicles, speeds)]})
    data = PlannerData(sc, tin)
    for p in range(3):
        for mask in range(8):
            tasks = mb.tasks_of(mask)
            assert mb.route_steps(data, p, tasks) == _brute_route_steps(data, p, tasks), (p, tasks)
    assert len(data.derived["route_memo"]) == len(set(speeds))  # one memo per speed, shared past the start
    assert all(len(mb.route_dp(data, p)._memo) > 0 for p in range(3))  # each its own start states


def test_local_search_assignments_serve_every_task_once(tin):
    data = PlannerData(fleet_scenario(tasks=SPREAD_TASKS, t_delay_s=30.0), tin)
    found = list(local_search_assignments(data, Budget(10.0)))
    assert found
    for bound in found:
        assert sorted(t for tasks in bound.assignment for t in tasks) == [0, 1, 2]
        assert bound.eta_steps >= mb.assignment_bounds(data).least_eta_steps
    assert found[0].eta_steps == mb.assignment_bounds(data).least_eta_steps  # the optimum, on this small case


# --- relays for n vehicles -------------------------------------------------------------------------

def test_a_task_beyond_two_radii_is_relayed_by_a_chain_of_two(grid, tin):
    # the task is 1800 m from the base and R_con is 750 m: one relay midway would need 900 m a hop,
    # a chain of two (600 m a hop) reaches; with t_delay 0 there is no other way home
    data = PlannerData(fleet_scenario(), tin)
    candidate = next(bound_guided_plans(data, budget=Budget(30.0)))
    _, links = candidate_timing(data, candidate)
    server = next(p for p, tasks in enumerate(candidate.assignment) if tasks)
    step = next(lk.step for lk in links if lk.a == server)
    hops = [lk for lk in links if lk.step == step]
    assert len(hops) == 3 and hops[0].a == server and not data.is_vehicle(hops[-1].b)
    assert {lk.a for lk in hops} == {0, 1, 2}  # every UAV is in the chain
    completed(data, candidate, grid)


def test_two_uavs_cannot_relay_a_task_beyond_two_radii(tin):
    data = PlannerData(fleet_scenario(vehicles=2), tin)
    assert next(bound_guided_plans(data, budget=Budget(10.0)), None) is None


def test_each_base_station_is_used_where_it_is_nearest(grid, tin):
    # a second base station beside the far task: the task's data go there directly, no relay
    bases = [dict(name="west", position_m=[100.0, 500.0, 50.0]), dict(name="east", position_m=[1800.0, 600.0, 50.0])]
    data = PlannerData(fleet_scenario(bases=bases), tin)
    assert base_in_range(data, 0, np.array([1900.0, 500.0, 200.0]), 5) == data.bases[1]
    assert base_in_range(data, 0, np.array([300.0, 500.0, 200.0]), 5) == data.bases[0]
    candidate = next(bound_guided_plans(data, budget=Budget(20.0)))
    _, links = candidate_timing(data, candidate)
    assert links and all(lk.b == data.bases[1] for lk in links)
    completed(data, candidate, grid)


def test_two_far_tasks_are_each_relayed_by_a_vehicle_not_sensing_then(grid, tin):
    # two tasks 1250 m from the base, t_delay 0: every sensing step needs a relay midway, and a UAV
    # at its own task cannot be that relay at the same step
    tasks = [dict(name="north", waypoints_m=[[1300.0, 850.0, 200.0]]),
             dict(name="south", waypoints_m=[[1300.0, 150.0, 200.0]])]
    data = PlannerData(fleet_scenario(tasks=tasks), tin)
    candidate = next(bound_guided_plans(data, budget=Budget(30.0)))
    routes, links = candidate_timing(data, candidate)
    sensing = {(p, v.step) for p, r in enumerate(routes) for v in r.visits}
    assert len(sensing) == 2
    for p, i in sensing:
        hops = [lk for lk in links if lk.step == i]
        first = next(lk for lk in hops if lk.a == p)
        assert data.is_vehicle(first.b) and (first.b, i) not in sensing
        node, seen = first.b, {p}
        while data.is_vehicle(node) and node not in seen:  # along the chain to a base station
            seen.add(node)
            node = next(lk.b for lk in hops if lk.a == node)
        assert not data.is_vehicle(node)
    completed(data, candidate, grid)


# --- no-fly zones ----------------------------------------------------------------------------------

SQUARE = [[900.0, 300.0], [1100.0, 300.0], [1100.0, 700.0], [900.0, 700.0]]


def test_detour_goes_round_a_zone_the_straight_way_crosses():
    assert segment_meets_polygon([150.0, 500.0], [1900.0, 500.0], np.array(SQUARE))
    assert not segment_meets_polygon([150.0, 900.0], [1900.0, 900.0], np.array(SQUARE))
    corners = detour_xy([150.0, 500.0], [1900.0, 500.0], np.array(SQUARE), 30.0)
    assert len(corners) == 2
    assert all(c[1] < 300.0 for c in corners) or all(c[1] > 700.0 for c in corners)
    assert detour_xy([150.0, 900.0], [1900.0, 900.0], np.array(SQUARE), 30.0) == []


def test_constructed_plan_keeps_out_of_a_no_fly_zone(grid, tin):
    zone = dict(name="zone", polygon_m=SQUARE, z_min_m=0.0, z_max_m=500.0)
    sc = scenario(tasks=[dict(name="A", waypoints_m=[[1700.0, 500.0, 150.0]])], horizon_s=160.0, no_fly_zones=[zone])
    data = PlannerData(sc, tin)
    least, _ = vehicle_route(data, 0, (0,))
    timed = timed_route(data, 0, (0,), least + 3)  # the detour round the zone takes longer
    plan = plan_trajectories(data, [timed_visits(data, timed)], timed_reference(data, 0, timed)[None])
    assert plan is not None
    faces = zone_faces(sc.no_fly_zones[0])
    for x in plan.positions_m[0, 1:]:
        assert max(float(a @ x) - b for a, b in faces) >= 0.99  # outside some face, with the LP's margin
    candidate = next(bound_guided_plans(data, budget=Budget(20.0)))
    completed(data, candidate, grid)


# --- the time budget -------------------------------------------------------------------------------

def test_budget_allows_no_more_than_is_left():
    budget = Budget(10.0)
    assert budget.allow(3.0) == pytest.approx(3.0)
    assert 0.0 < budget.allow(30.0) <= 10.0
    assert budget.allow(5.0, reserve_s=8.0) <= 2.0
    sub = budget.sub(1.0)
    assert sub.left() <= 1.0 and sub.t0 == budget.t0
    assert Budget(5.0, started_at=time.perf_counter() - 6.0).expired()
    with budget.phase("starts"):
        pass
    assert "starts" in budget.phases


def test_budget_prints_a_line_when_a_phase_runs_long():
    out = io.StringIO()
    budget = Budget(10.0, progress=True, every_s=0.0, out=out)
    with budget.phase("starts"):
        budget.best = "objective 12.00"
        budget.tick("simulating")
    line = out.getvalue()
    assert "starts" in line and "simulating" in line and "objective 12.00" in line


def test_a_solve_keeps_its_time_limit_and_returns_its_best_checked_plan(grid, tin):
    # three UAVs: the starts, completions, probes and the final solve all fit in the limit, counted
    # from before the build; what comes back is a checked plan (or, honestly, none)
    limit = 8.0
    t0 = time.perf_counter()
    result = plan_once(fleet_scenario(), tin, grid=grid, solve_options=SolveOptions(time_limit_s=limit, progress=False))
    elapsed = time.perf_counter() - t0
    assert elapsed <= limit + 3.0
    assert result.solve.solve_s <= limit + 3.0
    if result.solve.has_plan:
        assert result.checker_ok, result.violations
        assert result.solve.bound is not None and result.solve.gap is not None
    else:
        assert result.solve.status == "no_plan" and result.solve.message
