"""A plan's links over the terrain and the tightening rule they are given (planner.loop.plan_links)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from planner import SolveOptions, plan_once
from planner.loop.plan_links import analyse_plan, node_positions, tighten_plan_links

from .tiny import relay_scenario


@pytest.fixture(scope="module")
def planned(grid, tin):
    sc = relay_scenario(0.0)
    result = plan_once(sc, tin, grid=grid, solve_options=SolveOptions(time_limit_s=20.0, progress=False))
    assert result.checker_ok
    return sc, result.plan


def test_links_cover_every_ordered_pair_at_every_step_with_free_space_at_least(planned, grid):
    sc, plan = planned
    r_con = np.full((3, 3, sc.n_steps + 1), sc.communication.r_con_initial_m)
    links = analyse_plan(sc, plan, grid, r_con)
    assert len(links) == 3 * 2 * sc.n_steps and links.step.min() == 1
    assert (links.loss_db >= links.fspl_db - 1e-9).all()
    pos = node_positions(sc, plan)
    row = links[(links.tx == "uav1") & (links.rx == "base") & (links.step == 4)].iloc[0]
    assert row.distance_m == pytest.approx(np.linalg.norm(pos["uav1"][4] - pos["base"]), rel=1e-6)


def test_the_itm_rule_needs_the_plan_and_the_grid(planned):
    sc, _ = planned
    itm = sc.model_copy(update={"communication": sc.communication.model_copy(update={"tightening": "itm"})})
    with pytest.raises(ValueError, match="needs the plan and the terrain grid"):
        tighten_plan_links(itm, pd.DataFrame(), np.zeros((3, 3, 2)))
