"""The R_con tightening rule of Section 4.1: symmetric, once per pair and step, never below zero."""

import numpy as np
import pandas as pd

from planner.rcon import tighten_r_con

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
