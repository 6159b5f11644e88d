"""The terrain floor under a leg (planner.bounds.leg_floor), checked against bounds worked out independently
of its polygon clipping, and the turns' bound with legs split by it, below HiGHS's proven optimum."""

from __future__ import annotations

import numpy as np
import pytest

from planner import FormulationOptions, PlannerData, SolveOptions, build_model
from planner.bounds.leg_floor import LegFloor
from planner.bounds.mission import route_dp
from planner.bounds.turns import TurnSearch, objective_lower_bound
from terrain import build_tin

from .tiny import GROUND_M, ridge_grid, ridge_height_m, scenario

CLEARANCE_M = 100.0  # the tiny scenarios' terrain clearance


@pytest.fixture(scope="module")
def ridge_tin():
    return build_tin(ridge_grid(), max_error_m=1.0, max_triangles=16)


def _boxes(data):
    return route_dp(data, 0).legs.boxes


def test_flat_terrain_gives_ground_plus_clearance_at_every_step(tin):
    data = PlannerData(scenario(), tin)
    boxes = _boxes(data)
    floor = LegFloor(data, 0).floors_m(boxes["start"], boxes[0], 9)
    assert floor.shape == (8,)
    assert np.allclose(floor, GROUND_M + CLEARANCE_M)


def test_ridge_floor_lies_between_the_inscribed_and_the_circumscribed_reach(ridge_tin):
    """At step j of a leg of tau steps the vehicle is within j dt V_max of A's box and (tau - j) dt
    V_max of B's if it flies the inscribed ball of the speed polytope (a subset of what it can reach),
    and within the polytope's corner radius (speed_factor) times that otherwise (a superset). The
    ridge's height depends on x alone and has one peak, so over the superset it is least at an end of
    its x range; over the subset no sampled point may lie below the floor."""
    data = PlannerData(scenario(), ridge_tin)
    boxes = _boxes(data)
    a, b = boxes["start"], boxes[0]
    v, dt = data.v_max(0), data.scenario.dt_s
    forced = 0.0
    for tau in (7, 8, 10):
        floor = LegFloor(data, 0).floors_m(a, b, tau)
        for j, f in zip(range(1, tau), floor):
            r1, r2 = j * dt * v * data.speed_factor, (tau - j) * dt * v * data.speed_factor
            x_lo, x_hi = max(a[0][0] - r1, b[0][0] - r2), min(a[1][0] + r1, b[1][0] + r2)
            assert f >= min(ridge_height_m(x_lo), ridge_height_m(x_hi)) + CLEARANCE_M - 1e-6
            centre_a, centre_b = (a[0] + a[1]) / 2, (b[0] + b[1]) / 2
            xs, ys = np.meshgrid(np.linspace(0.0, 2000.0, 801), np.linspace(0.0, 1000.0, 401))
            inside = (np.hypot(xs - centre_a[0], ys - centre_a[1]) <= j * dt * v) & \
                (np.hypot(xs - centre_b[0], ys - centre_b[1]) <= (tau - j) * dt * v)
            if inside.any():
                assert f <= ridge_height_m(xs[inside]).min() + CLEARANCE_M + 1e-6
            forced = max(forced, f - GROUND_M - CLEARANCE_M)
    assert forced > 50.0  # the ridge forces a climb at some step


def test_unreachable_steps_have_no_floor(tin):
    """Too few steps for the distance: no reachable set, so no floor (-inf), never a false one."""
    data = PlannerData(scenario(), tin)
    boxes = _boxes(data)
    assert np.all(np.isneginf(LegFloor(data, 0).floors_m(boxes["start"], boxes[0], 2)))


def test_split_legs_raise_the_bound_and_stay_below_highs_optimum(ridge_tin):
    """Out over the ridge and back: the legs split at the forced climb bound J_acc higher than the
    one-block legs, and no higher than HiGHS's proven optimum of the model without the turns' cut."""
    sc = scenario(horizon_s=80.0)
    data = PlannerData(sc, ridge_tin, options=FormulationOptions(turn_bound_cut=False))
    plain, split = TurnSearch(data, 0, terrain=False), TurnSearch(data, 0)
    assert split.bound(1, 14) > plain.bound(1, 14) + 0.2
    assert all(split.bound(1, L) >= plain.bound(1, L) - 1e-9 for L in range(14, 17))
    bound = objective_lower_bound(data)
    result = build_model(data).session().solve(SolveOptions(time_limit_s=90.0, mip_gap=1e-6, threads=1, seed=0))
    assert result.status == "optimal"
    assert bound.exact
    assert bound.objective <= result.objective + 1e-6
    assert bound.acceleration > plain.bound(1, bound.eta_steps)
