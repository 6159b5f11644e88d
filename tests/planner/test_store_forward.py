"""Store and forward in the constructed plans (planner.strategy.link_search): a server that carries its
data into range itself, and a vehicle that takes another's data and carries them home, on flat
terrain where each is the only way the data reach the base station in time (52)."""

import numpy as np

from planner import PlannerData
from planner.bounds.mission import landing_steps
from planner.strategy.candidate import Candidate
from planner.strategy.geometry import link_need_m
from planner.strategy.link_search import with_links
from planner.strategy.timing import timed_reference, timed_route, timed_visits, vehicle_route
from planner.strategy.trajectory import plan_trajectories

from .tiny import completed, scenario

BASE_M = [100.0, 500.0, 50.0]


def _first_plan(data, assignment, extra_steps=0):
    """The bound-guided construction's steps for one assignment: least timing, trajectory LP, links."""
    least = [vehicle_route(data, p, assignment[p])[0] for p in data.vehicles]
    lands = landing_steps(least, max(least) + len(least) - 1 + extra_steps, data.scenario.t_separation_steps)
    timed = [timed_route(data, p, assignment[p], lands[p]) for p in data.vehicles]
    routes = [timed_visits(data, t) for t in timed]
    reference = np.stack([timed_reference(data, p, timed[p]) for p in data.vehicles])
    plan = plan_trajectories(data, routes, reference)
    assert plan is not None
    return timed, plan, lands


def _sensing_step(positions_m, waypoint_m, tolerance_m=10.0):
    inside = np.all(np.abs(positions_m - np.asarray(waypoint_m)) <= tolerance_m + 1e-6, axis=1)
    return int(np.flatnonzero(inside)[0])


def test_a_lone_server_flies_into_range_with_its_data_before_they_are_late(grid, tin):
    # the task is 900 m from the base and the landing site as far: R_con 750 m is never met on the
    # straight route, and no other vehicle can relay; within t_delay 30 s (6 steps) the UAV turns
    # towards the base until it is in range, uploads, and flies on to land
    task_m = [1000.0, 500.0, 200.0]
    sc = scenario(landing_m=[1000.0, 900.0, 200.0], horizon_s=150.0,
                  vehicles=[dict(name="uav1", initial_position_m=[1000.0, 150.0, 200.0])],
                  base_stations=[dict(name="base", position_m=BASE_M)],
                  tasks=[dict(name="A", waypoints_m=[task_m])],
                  communication=dict(t_delay_s=30.0, r_con_initial_m=750.0))
    data = PlannerData(sc, tin)
    timed, plan, lands = _first_plan(data, ((0,),))
    linked = with_links(data, ((0,),), timed, plan, lands)
    assert linked is not None, "the server can carry its data into range within t_delay"
    trajectories, lands = linked
    pos = trajectories.positions_m[0]
    sensed = _sensing_step(pos, task_m)
    need = [link_need_m(data, pos[i], BASE_M) for i in range(sensed, sensed + sc.t_delay_steps + 1)]
    assert min(need) <= 750.0 and link_need_m(data, pos[sensed], BASE_M) > 750.0
    done, plan_out = completed(data, Candidate(trajectories.positions_m, lands, max(lands), ((0,),)), grid)
    assert done.has_plan


def test_a_second_uav_takes_the_far_servers_data_and_carries_them_home(grid, tin):
    # the task is 1600 m from the base: a relay between the two would need hops of 800 m (> R_con 750),
    # and the server, flying on to land 1000 m from the base, cannot get into range within t_delay
    # 25 s (5 steps). The second UAV meets it at the sensing step (within R_con of it), stores what it
    # takes and uploads it when it is in range of the base, within t_delay
    task_m = [1700.0, 500.0, 200.0]
    sc = scenario(landing_m=[1000.0, 900.0, 200.0], horizon_s=150.0,
                  vehicles=[dict(name="uav1", initial_position_m=[1500.0, 300.0, 200.0]),
                            dict(name="uav2", initial_position_m=[600.0, 500.0, 250.0])],
                  base_stations=[dict(name="base", position_m=BASE_M)],
                  tasks=[dict(name="A", waypoints_m=[task_m])],
                  communication=dict(t_delay_s=25.0, r_con_initial_m=750.0))
    data = PlannerData(sc, tin)
    assignment = ((0,), ())
    timed, plan, lands = _first_plan(data, assignment)
    linked = with_links(data, assignment, timed, plan, lands)
    assert linked is not None, "the second UAV can take the data and carry them into range"
    trajectories, lands = linked
    pos = trajectories.positions_m
    sensed = _sensing_step(pos[0], task_m)
    assert link_need_m(data, pos[0, sensed], pos[1, sensed]) <= 750.0, "the carrier is in range of the server"
    assert link_need_m(data, pos[1, sensed], BASE_M) > 750.0, "a relay, not a handover, would need this"
    window = range(sensed, sensed + sc.t_delay_steps + 1)
    assert min(link_need_m(data, pos[1, i], BASE_M) for i in window) <= 750.0, "the carrier uploads in time"
    assert min(link_need_m(data, pos[0, i], BASE_M) for i in window) > 750.0, "the server alone cannot"
    completed(data, Candidate(pos, lands, max(lands), assignment), grid)
