"""A TIN that follows the DEM only near the mission (terrain.focus): nowhere below the DEM, close to
it in the focus, and fewer triangles than one that follows it everywhere."""

import numpy as np
import pytest

from terrain import Box, EnuFrame, build_tin, load_terrain
from terrain.focus import envelope_outside, focus_mask

from .test_tin import tin_on_nodes_brute_force


@pytest.fixture(scope="module")
def real_grid(jacksboro_tif):
    return load_terrain(jacksboro_tif, EnuFrame(36.59, -84.25, 0.0), Box(-4000, 4000, -3000, 3000), cell_m=90)


def test_the_mask_is_the_nodes_within_the_radius_of_a_segment(real_grid):
    mask = focus_mask(real_grid, np.array([[-3000.0, 0.0, 3000.0, 0.0]]), 400.0)
    gx, gy = np.meshgrid(real_grid.x_m, real_grid.y_m)
    inside = (np.abs(gy) <= 400.0) & (gx >= -3000) & (gx <= 3000)
    far = (np.abs(gy) > 400.0) & ((gx < -3400) | (gx > 3400) | (np.abs(gy) > 400.0))
    assert mask[inside].all() and not mask[far].any()


def test_the_envelope_is_the_dem_in_the_focus_and_never_below_it(real_grid):
    mask = focus_mask(real_grid, np.array([[-3000.0, -2000.0, 3000.0, 2000.0]]), 300.0)
    fitted = envelope_outside(real_grid, mask)
    assert np.array_equal(fitted[mask], real_grid.z_m[mask])
    assert (fitted >= real_grid.z_m - 1e-9).all()
    assert (fitted[~mask] > real_grid.z_m[~mask] + 1.0).mean() > 0.5  # it does lie higher outside


def test_a_focused_tin_is_conservative_close_in_the_focus_and_smaller(real_grid):
    mask = focus_mask(real_grid, np.array([[-3000.0, -2000.0, 3000.0, 2000.0]]), 300.0)
    focused = build_tin(real_grid, max_error_m=10.0, focus=mask)
    everywhere = build_tin(real_grid, max_error_m=10.0)
    gx, gy = np.meshgrid(real_grid.x_m, real_grid.y_m)
    surface = tin_on_nodes_brute_force(focused, gx, gy)
    assert (surface >= real_grid.z_m - 1e-6).all(), "conservative over the DEM itself"
    above = surface - real_grid.z_m
    assert above[mask].max() == pytest.approx(focused.max_above_focus_m, abs=1e-6)
    assert focused.max_above_focus_m <= focused.max_error_m + focused.max_lift_m + 1e-6  # the error above, and the lift
    assert focused.max_above_m > focused.max_above_focus_m  # higher outside
    assert focused.n_triangles < everywhere.n_triangles / 2
    assert everywhere.summary()["max_above_focus_m"] == everywhere.max_above_m  # no focus: the whole box
