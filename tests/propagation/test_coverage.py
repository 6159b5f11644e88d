"""Coverage maps (propagation.coverage) over a terrain with a known shadow: flat ground and one
knife-edge wall between the base station and the points behind it.

Along a line of points at one height behind the wall, the line of sight from the point to the base
clears the wall up to a geometric edge and is blocked beyond it. Where 60 % of the first Fresnel
zone clears the wall the link is free space (covered); a single knife edge (ITU-R P.526: free space
plus J(v) of the wall's edge) reaches L_max a little behind the geometric edge, and ITM, which weighs
in the rounded earth's diffraction over so regular a profile, is at the edge at least as pessimistic.
So the coverage must end after the last Fresnel-clear point and no later than one lattice cell
behind where the knife edge meets L_max. (Far behind the wall ITM's loss dips sharply where the
point is as far behind the wall as the base is before it, near d1 = d2: itmlogic, the independent
implementation, gives the same dip; it is the model's, and not tested here.)
"""

from __future__ import annotations

import numpy as np
import pytest

from propagation.coverage import coverage_map
from propagation.itm import free_space_loss_db
from terrain import EnuFrame, TerrainGrid

F_MHZ = 2400.0
WAVELENGTH_M = 299.792458 / F_MHZ
BASE = np.array([0.0, 0.0, 40.0])      # 40 m mast on flat ground at 0
WALL_X_M, WALL_H_M = 600.0, 120.0      # a wall 120 m high across the whole grid
WALL_HALF_M = 15.0                     # 30 m thick: the profiles (10 m spacing) always sample it
POINT_Z_M = 150.0                      # the points' height


def wall_grid(cell_m: float = 5.0) -> TerrainGrid:
    xs = np.arange(-100.0, 2000.0 + cell_m, cell_m)
    ys = np.arange(-200.0, 200.0 + cell_m, cell_m)
    z = np.zeros((len(ys), len(xs)))
    z[:, np.abs(xs - WALL_X_M) <= WALL_HALF_M] = WALL_H_M
    return TerrainGrid(x_m=xs, y_m=ys, z_m=z, elevation_m=z, frame=EnuFrame(60.0, 10.0))


def knife_edge_db(x_m: np.ndarray) -> np.ndarray:
    """Free space plus J(v) of the wall for points (x, 0, POINT_Z_M)."""
    d = np.hypot(x_m, POINT_Z_M - BASE[2])
    edge_x = WALL_X_M + WALL_HALF_M  # the wall's far edge is the one the points behind it see past
    los_at_wall = BASE[2] + (POINT_Z_M - BASE[2]) * edge_x / x_m
    h = WALL_H_M - los_at_wall
    d1, d2 = edge_x, x_m - edge_x
    v = h * np.sqrt(2.0 / WAVELENGTH_M * (1.0 / d1 + 1.0 / d2))
    j = np.where(v <= -0.78, 0.0, 6.9 + 20.0 * np.log10(np.sqrt((v - 0.1) ** 2 + 1.0) + v - 0.1))
    return free_space_loss_db(d, F_MHZ) + j


def fresnel_clearance(x_m: np.ndarray) -> np.ndarray:
    """How far the line of sight from (x, 0, POINT_Z_M) to the base clears the wall's far edge, in
    units of the first Fresnel zone's radius there."""
    edge_x = WALL_X_M + WALL_HALF_M
    clear = BASE[2] + (POINT_Z_M - BASE[2]) * edge_x / x_m - WALL_H_M
    d1, d2 = edge_x, x_m - edge_x
    return clear / np.sqrt(WAVELENGTH_M * d1 * d2 / (d1 + d2))


@pytest.mark.parametrize("excess_db", [6.0, 15.0])
def test_the_coverage_ends_no_later_than_the_knife_edge_says_and_not_in_clear_sight(excess_db):
    grid = wall_grid()
    xs = np.arange(700.0, 1100.0, 10.0)
    cell = 10.0
    cov = coverage_map(grid, BASE, xs, np.array([0.0]), np.array([POINT_Z_M]))
    x_geo = (POINT_Z_M - BASE[2]) * (WALL_X_M + WALL_HALF_M) / (WALL_H_M - BASE[2])  # where sight grazes the wall
    l_max = float(free_space_loss_db(np.hypot(x_geo, POINT_Z_M - BASE[2]), F_MHZ)) + excess_db
    shadow = cov.shadowed(l_max)[0, 0]
    first = xs[np.argmax(shadow)]
    assert shadow.any() and shadow[xs >= first].all(), "behind one wall the shadow begins once, here"
    x_knife = xs[np.argmax(knife_edge_db(xs) > l_max)]
    assert first <= x_knife + cell, (first, x_knife)  # ITM is never more hopeful at the edge than one knife edge
    clear = xs[fresnel_clearance(xs) >= 0.6]       # 60 % of the first Fresnel zone clear: free space, covered
    assert first > clear.max(), (first, clear.max())
    assert not shadow[fresnel_clearance(xs) >= 0.6].any()
    np.testing.assert_allclose(cov.loss_db[0, 0][fresnel_clearance(xs) >= 0.6],
                               free_space_loss_db(np.hypot(clear, POINT_Z_M - BASE[2]), F_MHZ), atol=1.0)


def test_nothing_is_shadowed_without_the_wall_inside_free_space_reach():
    grid = wall_grid()
    flat = TerrainGrid(x_m=grid.x_m, y_m=grid.y_m, z_m=np.zeros_like(grid.z_m), elevation_m=np.zeros_like(grid.z_m),
                       frame=grid.frame)
    xs = np.arange(700.0, 1900.0, 50.0)
    cov = coverage_map(flat, BASE, xs, np.array([-100.0, 0.0, 100.0]), np.array([POINT_Z_M]))
    fspl = free_space_loss_db(np.hypot(xs, POINT_Z_M - BASE[2]), F_MHZ)
    l_max = float(fspl.max()) + 1.0
    assert not cov.shadowed(l_max).any()
    assert np.all(cov.loss_db[0] >= fspl[None] - 1e-9)  # never below free space


def test_points_inside_the_ground_get_no_loss_and_the_map_round_trips(tmp_path):
    grid = wall_grid()
    cov = coverage_map(grid, BASE, np.array([500.0, 600.0, 700.0]), np.array([0.0]), np.array([30.0, 150.0]))
    assert np.isnan(cov.loss_db[0, 0, 1]) and np.isfinite(cov.loss_db[0, 0, [0, 2]]).all()  # 30 m: inside the wall
    assert np.isfinite(cov.loss_db[1, 0]).all() and not cov.shadowed(200.0)[0, 0, 1]  # NaN is never "shadowed"
    cov.save(tmp_path / "c.npz")
    again = type(cov).load(tmp_path / "c.npz")
    np.testing.assert_array_equal(again.loss_db, cov.loss_db)
    assert again.cell_m == pytest.approx(100.0)


def test_the_map_is_the_link_analysis_of_each_point_and_free_space_beyond_reach():
    """The profiles sampled once per column for all heights give what one link at a time gives
    (propagation.links.link_losses on each point); beyond ``max_range_m`` the map holds free space."""
    from propagation.links import RadioConfig, link_losses

    grid = wall_grid(cell_m=10.0)
    xs, ys, zs = np.arange(300.0, 1500.0, 150.0), np.array([-120.0, 0.0, 90.0]), np.array([60.0, 150.0, 400.0])
    config = RadioConfig()
    reach_m = 1000.0
    cov = coverage_map(grid, BASE, xs, ys, zs, config, max_range_m=reach_m)
    for k, z in enumerate(zs):
        for j, y in enumerate(ys):
            for i, x in enumerate(xs):
                agl = z - float(grid.height_at(x, y))
                if agl < 0.5:
                    assert np.isnan(cov.loss_db[k, j, i])
                    continue
                d = float(np.linalg.norm(np.array([x, y, z]) - BASE))
                if d > reach_m:
                    assert cov.loss_db[k, j, i] == pytest.approx(float(free_space_loss_db(d, config.f_mhz)))
                    continue
                one = link_losses(grid, np.array([[x, y, z]]), BASE[None], np.array([agl]), np.array([BASE[2]]), config)
                assert cov.loss_db[k, j, i] == pytest.approx(float(one.loss_db[0]), abs=1e-9)
    assert np.isfinite(cov.loss_db).sum() > 40
