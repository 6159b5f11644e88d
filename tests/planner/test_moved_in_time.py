"""A violated link between two vehicles that comes back at another step in the same geometry has moved
in time, not away (issue 32): its pair's R_con then shrinks at every step, so the next plan cannot
just put it at a third step (planner.loop.plan_links.moved_in_time)."""

from __future__ import annotations

import numpy as np
import pytest

from planner import SolveOptions, plan_once
from planner.loop.plan_links import analyse_plan, node_positions, tighten_plan_links
from planner.model.data import initial_r_con_m

from .tiny import flat_grid, flat_tin, relay_scenario


@pytest.fixture(scope="module")
def planned():
    grid = flat_grid()
    sc = relay_scenario()
    result = plan_once(sc, flat_tin(grid), grid=grid,
                       solve_options=SolveOptions(time_limit_s=20.0, mip_gap=0.05, progress=False, deterministic=True))
    assert result.plan is not None
    r_con = initial_r_con_m(sc)
    return sc, grid, result.plan, analyse_plan(sc, result.plan, grid, r_con), r_con


def _violated_at(links, step):
    out = links.copy()
    out["violated"] = (out.step == step) & (out.tx == "uav1") & (out.rx == "uav2")
    return out


@pytest.mark.parametrize("offset_m, pair_wide", [(10.0, True), (400.0, False)])
def test_a_violation_in_an_earlier_geometry_shrinks_the_pair_at_every_step(planned, offset_m, pair_wide):
    sc, grid, plan, links, r_con = planned
    pos = node_positions(sc, plan)
    step = 5
    earlier = [[{"step": step + 3, "node_a": "uav2", "node_b": "uav1", "rule": "paper", "exhausted": False,
                 "position_a_m": [float(c) for c in pos["uav2"][step]],  # the same pair, the other way round
                 "position_b_m": [float(c) + d for c, d in zip(pos["uav1"][step], (offset_m, 0.0, 0.0))]}]]
    new, changes, _ = tighten_plan_links(sc, _violated_at(links, step), r_con, plan, grid, earlier=earlier)
    assert len(changes) == 1 and bool(changes.pair_wide.iloc[0]) is pair_wide
    a, b = sc.node_names.index("uav1"), sc.node_names.index("uav2")
    radius = float(changes.new_m.iloc[0])
    assert radius < r_con[a, b, step]
    if pair_wide:  # within one step's flight of the earlier ends: every step of the pair, both ways
        assert np.all(new[a, b] <= radius) and np.all(new[b, a] <= radius)
    else:  # another geometry: the paper's per-step rule alone
        assert new[a, b, step] == radius and np.all(np.delete(new[a, b], step) == np.delete(r_con[a, b], step))
    base = sc.node_names.index("base")
    assert np.array_equal(new[a, base], r_con[a, base])  # no other pair touched


def test_without_earlier_iterations_the_rule_is_per_step(planned):
    sc, grid, plan, links, r_con = planned
    new, changes, _ = tighten_plan_links(sc, _violated_at(links, 5), r_con, plan, grid)
    assert not changes.pair_wide.any() and int((new != r_con).sum()) == 2  # (a, b) and (b, a) at step 5
