"""Figures for any fleet: every vehicle gets a path of its own colour."""

from types import SimpleNamespace

import numpy as np
import pandas as pd

from planner.reporting.figures import VEHICLE_COLOURS, top_view

from .tiny import scenario


def test_top_view_draws_every_vehicle_of_a_four_uav_fleet(grid):
    names = ["uav1", "uav2", "uav3", "uav4"]
    rows = [{"vehicle": v, "step": i, "x_m": 100.0 + 50 * i, "y_m": 100.0 + 100 * k, "z_m": 200.0}
            for k, v in enumerate(names) for i in range(5)]
    fig = top_view(scenario(), grid, SimpleNamespace(trajectory=pd.DataFrame(rows)), "four UAVs")
    ax = fig.axes[0]
    paths = {line.get_label(): line for line in ax.get_lines() if line.get_label() in names}
    assert sorted(paths) == names
    assert len({line.get_color() for line in paths.values()}) == 4
    assert paths["uav1"].get_color() == VEHICLE_COLOURS[0]
    assert np.allclose(paths["uav4"].get_ydata(), 400.0)
