"""The R_con tightening rule of Section 4.1: symmetric, once per pair and step, never below zero."""

import numpy as np
import pandas as pd
import pytest

from planner.loop.tightening import reintroduced_violations, tighten_r_con
from planner.model.directions import polytope_factor, unit_directions

from .tiny import relay_scenario


def links(rows):
    return pd.DataFrame(rows, columns=["step", "tx", "rx", "violated"])


def test_violated_links_shrink_both_directions_once():
    sc = relay_scenario(0.0)  # nodes uav1, uav2, base; r_con step 150 m
    r = np.full((3, 3, sc.n_steps + 1), 750.0)
    table = links([(4, "uav1", "base", True), (4, "base", "uav1", True), (5, "uav2", "uav1", True),
                   (6, "uav1", "uav2", False)])
    new, changes = tighten_r_con(sc, table, r)
    assert new[0, 2, 4] == new[2, 0, 4] == 600.0
    assert new[1, 0, 5] == new[0, 1, 5] == 600.0
    assert new[0, 1, 6] == 750.0 and np.count_nonzero(new != r) == 4
    assert len(changes) == 2 and not changes.exhausted.any()


def test_a_radius_that_would_vanish_is_exhausted_not_negative():
    sc = relay_scenario(0.0)
    r = np.full((3, 3, sc.n_steps + 1), 100.0)
    new, changes = tighten_r_con(sc, links([(3, "uav2", "base", True)]), r)
    assert changes.exhausted.tolist() == [True] and (new == r).all()


def test_itm_informed_radius_is_where_the_loss_meets_l_max(grid):
    # over flat ground the loss along the link first exceeds L_max at the distance returned
    from propagation import RadioConfig, analyse_links
    from propagation.itm import free_space_loss_db
    from propagation.links import distance_meeting_limit_m

    tx, rx = np.array([100.0, 500.0, 150.0]), np.array([1100.0, 500.0, 250.0])
    config, limit = RadioConfig(), 94.0
    d = distance_meeting_limit_m(tx, rx, grid, config, limit)
    assert 0.0 < d < np.linalg.norm(rx - tx)
    unit = (rx - tx) / np.linalg.norm(rx - tx)
    near = analyse_links({"a": tx, "b": tx + (d - 1.0) * unit}, grid, config)
    far = analyse_links({"a": tx, "b": tx + (d + 5.0) * unit}, grid, config)
    assert near[near.tx == "a"].loss_db.iloc[0] <= limit < far[far.tx == "a"].loss_db.iloc[0]
    assert free_space_loss_db(d, config.f_mhz) <= limit  # the loss is never below free space
    assert distance_meeting_limit_m(tx, tx + 50.0 * unit, grid, config, limit) == pytest.approx(50.0)


def test_itm_rule_shrinks_as_far_as_the_link_needs_within_two_steps():
    sc = relay_scenario(0.0)
    r = np.full((3, 3, sc.n_steps + 1), 750.0)
    table = links([(4, "uav1", "base", True), (5, "uav2", "uav1", True), (6, "uav1", "uav2", True)])
    corner = polytope_factor(unit_directions(sc.communication.d_con))  # (57)'s polytope: links to corner x R
    meets = {4: 700.0 * corner, 5: 10.0, 6: 749.9 * corner}
    new, changes = tighten_r_con(sc, table, r, meet_m=lambda row: meets[row.step])
    assert new[0, 2, 4] == new[2, 0, 4] == pytest.approx(700.0)  # less than the paper's 150 m step
    assert new[0, 1, 5] == 450.0                      # never below the paper's result minus a step
    assert new[0, 1, 6] == 749.0                      # and always at least 1 m
    assert set(changes.rule) == {"itm"}


def test_a_violation_that_comes_back_is_reported_with_its_iterations():
    def changes(*keys):
        return pd.DataFrame([{"node_a": a, "node_b": b, "step": s} for a, b, s in keys],
                            columns=["node_a", "node_b", "step"])

    again = [changes(("uav1", "uav2", 6)), changes(("uav1", "base", 4)), changes(("uav1", "uav2", 6))]
    assert reintroduced_violations(again) == [{"node_a": "uav1", "node_b": "uav2", "step": 6, "tightened_in": 1,
                                               "fixed_in": 2, "back_in": 3}]
    # a link violated in consecutive iterations is still being tightened, not coming back
    crawling = [changes(("uav1", "uav2", 6)), changes(("uav1", "uav2", 6), ("uav2", "base", 6)), changes()]
    assert reintroduced_violations(crawling) == []


def test_itm_informed_radius_stops_at_a_hill_the_link_passes_through(grid):
    # a hill between the nodes: the line from tx to rx runs through it, and the radius ends before it
    from dataclasses import replace

    from propagation import RadioConfig
    from propagation.links import distance_meeting_limit_m

    z = grid.z_m.copy()
    hill = (np.abs(grid.x_m[None, :] - 600.0) <= 60.0) & (np.abs(grid.y_m[:, None] - 500.0) <= 200.0)
    z[hill] += 400.0
    hilly = replace(grid, z_m=z, elevation_m=z)
    tx, rx = np.array([100.0, 500.0, 150.0]), np.array([1100.0, 500.0, 250.0])
    d = distance_meeting_limit_m(tx, rx, hilly, RadioConfig(), 200.0)  # a limit no LOS link reaches here
    # the hill's grid nodes start at x = 550 m (50 m cells), so the line meets it before 450 m of
    # ground distance, 452.3 m along the rising line
    assert 0.0 < d <= 450.0 * np.linalg.norm(rx - tx) / 1000.0 + 1e-6
