"""Link shadows (planner.loop.shadows, planner.model.link_shadows, planner.model.constraints.shadows):
a shadow taken from a base station's coverage map holds the violated link's end and not the base, the
model keeps a data-carrying link to the base out of it at every step, and the radio loop over a ridge
whose lee shadows the base converges with every data-carrying link within L_max."""

from __future__ import annotations

import numpy as np
import pytest

from planner import PlannerData, SolveOptions, build_model, plan_once
from planner.loop.plan_links import analyse_plan, node_positions, tighten_plan_links
from planner.loop.shadows import MAX_HULL_VERTICES, coverage_maps, shadow_at
from planner.loop.stopping import loop_status
from planner.model.constraints.shadows import shadow_index
from planner.model.data import initial_r_con_m, r_con_cap_m
from planner.model.link_shadows import LinkShadow
from planner.scenario.schema import free_space_range_m

from .tiny import GROUND_M, ridge_grid, scenario


def ridge_relay_scenario(**communication):
    """A task in the lee of a ridge, 600 m from the base on the other side: within R_con of the base,
    but in its radio shadow (sight to the base at the ridge, x 550: 50 + 100 * 450 / 600 < 220 m), so its
    data must go home through a relay above the ridge."""
    return scenario(
        landing_m=[150.0, 500.0, 200.0], horizon_s=120.0,
        vehicles=[dict(name="uav1", initial_position_m=[150.0, 500.0, 350.0]),
                  dict(name="uav2", initial_position_m=[150.0, 500.0, 450.0])],
        base_stations=[dict(name="base", position_m=[100.0, 500.0, GROUND_M + 30.0])],
        tasks=[dict(name="A", waypoints_m=[[700.0, 500.0, 150.0]])],
        communication=dict(t_delay_s=0.0, r_con_initial_m=750.0, l_max_db=98.0, **communication),
        tin=dict(max_triangles=16, cell_m=25.0),
    )


@pytest.fixture(scope="module")
def ridge():
    from terrain import build_tin

    grid = ridge_grid()
    return grid, build_tin(grid, max_error_m=1.0, max_triangles=16)


@pytest.fixture(scope="module")
def coverage(ridge):
    return coverage_maps(ridge_relay_scenario(), ridge[0])


def test_a_shadow_from_the_map_holds_the_lee_point_and_not_the_base(coverage):
    sc = ridge_relay_scenario()
    lee = np.array([700.0, 500.0, 160.0])  # sight to the base at the ridge (x 550): 50 + 110 * 450 / 600 < 220 m
    cov = coverage["base"]
    bands = shadow_at(cov, "base", lee, sc, found={"step": 3})
    assert bands and bands[0].contains(lee) and bands[0].z_min_m == sc.limits.z_min_m
    assert all(a.z_max_m == b.z_min_m for a, b in zip(bands, bands[1:]))  # stacked, band on band
    assert all(len(b.polygon_m) <= MAX_HULL_VERTICES and b.found == {"step": 3} for b in bands)
    for b in bands:
        assert not b.contains([100.0, 500.0, 60.0]) and not b.contains([300.0, 500.0, 160.0])
    # the line of sight over the ridge top (x 550, 220 m) from x 700 opens above 50 + 170 * 600 / 450 = 277 m:
    # the bands end by the first level above it, and a point well above is in none
    assert bands[-1].z_max_m <= 300.0 + 1e-9 or not bands[-1].contains([700.0, 500.0, 310.0])
    assert not any(b.contains([700.0, 500.0, 320.0]) for b in bands)
    assert shadow_at(cov, "base", np.array([600.0, 500.0, 450.0]), sc) == []  # above the ridge: in sight
    assert shadow_at(cov, "base", np.array([300.0, 500.0, 160.0]), sc) == []  # on the base's side


def test_r_con_stays_within_free_space_reach_unless_the_paper_polytope_is_asked_for(ridge):
    sc = ridge_relay_scenario()
    cap = r_con_cap_m(sc)
    data = PlannerData(sc, ridge[1])
    assert cap * data.con_factor == pytest.approx(free_space_range_m(98.0, 2400.0))
    assert cap < 750.0 and np.all(initial_r_con_m(sc) == cap)
    paper = ridge_relay_scenario(paper_polytope=True)
    assert r_con_cap_m(paper) is None and np.all(initial_r_con_m(paper) == 750.0)


def test_the_model_keeps_data_to_the_base_out_of_a_shadow_at_every_step(ridge):
    grid, tin = ridge
    sc = ridge_relay_scenario()
    # a shadow over the whole lee, up to 300 m: no data to the base from x 600-1000 below 300 m
    lee = LinkShadow(base="base", polygon_m=[(600.0, 0.0), (1000.0, 0.0), (1000.0, 1000.0), (600.0, 1000.0)],
                     z_min_m=0.0, z_max_m=300.0)
    data = PlannerData(sc, tin, link_shadows=(lee,))
    index = shadow_index(data)
    assert index and all(i >= 1 for _, i, _ in index)
    built = build_model(data)
    assert "shadows" in built.groups and len(built.model.shadows__outside) == len(index)
    result = plan_once(sc, tin, grid=grid, solve_options=SolveOptions(time_limit_s=40.0, progress=False),
                       link_shadows=(lee,))
    assert result.plan is not None and result.violations.empty
    positions = node_positions(sc, result.plan)
    to_base = result.plan.flows[(result.plan.flows.rx == "base") & (result.plan.flows.rate_mbps > 1e-6)]
    assert len(to_base)
    for row in to_base.itertuples():
        assert not lee.contains(positions[row.tx][int(row.step)], margin_m=-1e-3), row


def test_the_loop_over_the_ridge_converges_with_every_link_within_l_max(ridge, coverage):
    grid, tin = ridge
    sc = ridge_relay_scenario()
    r_con, shadows, history, previous = initial_r_con_m(sc), (), [], None
    for k in range(1, 7):
        result = plan_once(sc, tin, r_con_m=r_con, grid=grid, link_shadows=shadows, previous=previous,
                           solve_options=SolveOptions(time_limit_s=30.0, progress=False))
        assert result.plan is not None, result.solve.message
        links = analyse_plan(sc, result.plan, grid, r_con)
        for z in shadows:  # no data-carrying link to the base from inside a shadow found earlier
            positions = node_positions(sc, result.plan)
            inside = [r for r in links[links.carries_data & (links.rx == z.base)].itertuples()
                      if z.contains(positions[r.tx][int(r.step)], margin_m=-1e-3)]
            assert not inside
        r_con, changes, shadows = tighten_plan_links(sc, links, r_con, result.plan, grid, coverage, shadows)
        history.append(changes.to_dict("records"))
        decision = loop_status(history)
        if decision.stop:
            break
        previous = result.values()
    assert decision.status == "converged", (decision, history)
    assert shadows, "the first plan's link from the lee is in the base's shadow: the loop must have found it"
    assert history[0] and all(c["rule"] == "shadow" for c in history[0] if c["node_b"] == "base")
    assert k <= 5 and not links.violated.any()
