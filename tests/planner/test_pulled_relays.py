"""Relay points pulled toward the relays' own tracks (planner.strategy.relays.pulled_chain): every link
of the chain stays within its R_con (57), a relay already in range stays on its track, and a pulled
point is never farther from the relay's track than the point on the straight line."""

import numpy as np
import pytest

from planner import PlannerData
from planner.strategy import link_search
from planner.strategy.candidate import Candidate
from planner.strategy.geometry import link_need_m
from planner.strategy.relays import chain_points, pulled_chain, reach_toward

from .test_store_forward import _first_plan
from .tiny import completed, flat_grid, flat_tin, scenario

BASE_M = np.array([100.0, 500.0, 50.0])
R_CON_M = 750.0
TASK_A_M = np.array([1300.0, 500.0, 200.0])


@pytest.fixture(scope="module")
def data():
    sc = scenario(base_stations=[dict(name="base", position_m=BASE_M.tolist())],
                  communication=dict(t_delay_s=0.0, r_con_initial_m=R_CON_M))
    return PlannerData(sc, flat_tin(flat_grid()))


def _links_hold(data, server, points, ranges):
    nodes = [server, *points, BASE_M]
    return all(link_need_m(data, a, b) <= r + 1e-6 for (a, b), r in zip(zip(nodes, nodes[1:]), ranges))


def test_a_relay_whose_track_is_in_range_of_both_stays_on_it(data):
    server = np.array([1100.0, 500.0, 200.0])
    track = np.array([600.0, 650.0, 180.0])  # within 750 m of the server and of the base
    assert link_need_m(data, server, track) < R_CON_M and link_need_m(data, track, BASE_M) < R_CON_M
    (point,) = pulled_chain(data, server, data.bases[0], [track], [R_CON_M, R_CON_M])
    assert point == pytest.approx(track)


@pytest.mark.parametrize("track", [[1200.0, 950.0, 300.0], [150.0, 100.0, 150.0], [600.0, 20.0, 120.0]])
def test_one_relay_pulled_toward_its_track_keeps_both_links(data, track):
    track = np.array(track)
    server = np.array([1250.0, 500.0, 200.0])
    ranges = [R_CON_M - 2.0, R_CON_M - 2.0]
    (line,) = chain_points(data, server, data.bases[0], 1)
    (point,) = pulled_chain(data, server, data.bases[0], [track], ranges)
    assert _links_hold(data, server, [point], ranges)
    assert np.linalg.norm(point - track) < np.linalg.norm(line - track) - 1.0  # a shorter detour
    # as far toward the track as the links allow: a little further breaks one of them
    further = point + 0.01 * (track - point) / np.linalg.norm(track - point) * 100.0
    assert not _links_hold(data, server, [further], ranges)


def test_a_chain_of_two_keeps_all_three_links(data):
    server = np.array([1900.0, 500.0, 250.0])  # 1.8 km from the base: two relays
    tracks = [np.array([1500.0, 950.0, 300.0]), np.array([300.0, 50.0, 150.0])]
    ranges = [R_CON_M - 2.0] * 3
    line = chain_points(data, server, data.bases[0], 2)
    points = pulled_chain(data, server, data.bases[0], tracks, ranges)
    assert _links_hold(data, server, line, ranges)
    assert _links_hold(data, server, points, ranges)
    for p, l, t in zip(points, line, tracks):
        assert np.linalg.norm(p - t) <= np.linalg.norm(l - t) + 1e-9


def test_a_point_that_misses_a_range_is_not_moved(data):
    here = np.array([900.0, 500.0, 100.0])
    assert reach_toward(data, here, np.array([900.0, 900.0, 100.0]), [(BASE_M, 500.0)]) == 0.0
    assert reach_toward(data, here, np.array([900.0, 900.0, 100.0]), [(BASE_M, 5000.0)]) == 1.0


def _path_m(positions_m):
    return float(np.sum(np.linalg.norm(np.diff(positions_m, axis=0), axis=1)))


def test_a_relay_near_its_own_task_relays_from_there(monkeypatch, grid, tin):
    # task A 1200 m from the base needs a relay (t_delay 0, R_con 750 m); uav2's own task B lies in
    # range of both A and the base. On the straight line uav2 would fly to the midpoint at A's
    # sensing step; pulled toward its own track it relays from nearer where it flies anyway
    sc = scenario(landing_m=[150.0, 500.0, 200.0], horizon_s=150.0,
                  vehicles=[dict(name="uav1", initial_position_m=[150.0, 500.0, 150.0]),
                            dict(name="uav2", initial_position_m=[150.0, 500.0, 250.0])],
                  base_stations=[dict(name="base", position_m=BASE_M.tolist())],
                  tasks=[dict(name="A", waypoints_m=[TASK_A_M.tolist()]),
                         dict(name="B", waypoints_m=[[700.0, 850.0, 200.0]])],
                  communication=dict(t_delay_s=0.0, r_con_initial_m=R_CON_M))
    data = PlannerData(sc, tin)
    assignment = ((0,), (1,))
    timed, plan, lands = _first_plan(data, assignment)
    flown = {}
    for pull in (True, False):
        monkeypatch.setattr(link_search, "PULL_RELAY_POINTS", pull)
        linked = link_search.with_links(data, assignment, timed, plan, lands)
        assert linked is not None
        trajectories, got_lands = linked
        completed(data, Candidate(trajectories.positions_m, got_lands, max(got_lands), assignment), grid)
        pos = trajectories.positions_m
        sensed = int(np.argmin(np.linalg.norm(pos[0] - TASK_A_M, axis=1)))
        flown[pull] = (max(got_lands), _path_m(pos[1]), _off_line_m(pos[1, sensed], pos[0, sensed]))
    assert flown[True][0] <= flown[False][0]  # lands no later
    assert flown[True][1] <= flown[False][1] + 1.0, flown  # the relay flies no farther
    # the trajectory LP moves a relay within its trust square either way; pulled, it starts nearer its
    # own task and relays from farther off the straight line
    assert flown[True][2] > flown[False][2] + 25.0, flown


def _off_line_m(relay_m, server_m):
    """Distance [m] in plan view of ``relay_m`` from the line between the server and the base."""
    d = (BASE_M - server_m)[:2]
    r = (relay_m - server_m)[:2]
    return float(abs(d[0] * r[1] - d[1] * r[0]) / np.linalg.norm(d))
