"""The TIN: error, budget, conservative lift and D_l, checked independently of the TIN code."""

import numpy as np
import pytest

from terrain import Box, EnuFrame, TerrainGrid, build_tin, load_terrain


def tin_on_nodes_brute_force(tin, gx, gy):
    """TIN height at every node by testing each triangle in turn (no point location structure)."""
    out = np.full(gx.shape, np.nan)
    xy, h = tin.vertices_m[:, :2], tin.vertices_m[:, 2]
    for tri in tin.triangles:
        (ax, ay), (bx, by), (cx, cy) = xy[tri]
        det = (by - cy) * (ax - cx) + (cx - bx) * (ay - cy)
        l1 = ((by - cy) * (gx - cx) + (cx - bx) * (gy - cy)) / det
        l2 = ((cy - ay) * (gx - cx) + (ax - cx) * (gy - cy)) / det
        l3 = 1 - l1 - l2
        inside = (l1 >= -1e-9) & (l2 >= -1e-9) & (l3 >= -1e-9)
        out[inside] = (l1 * h[tri[0]] + l2 * h[tri[1]] + l3 * h[tri[2]])[inside]
    return out


def synthetic_grid(func, nx=81, ny=61, cell=10.0):
    xs, ys = np.arange(nx) * cell, np.arange(ny) * cell
    gx, gy = np.meshgrid(xs, ys)
    z = func(gx, gy)
    return TerrainGrid(x_m=xs, y_m=ys, z_m=z, elevation_m=z, frame=EnuFrame(60.0, 10.0))


def hills(gx, gy):
    return 100 + 60 * np.exp(-((gx - 300) ** 2 + (gy - 250) ** 2) / 2e4) - 40 * np.sin(gx / 90) * np.cos(gy / 70)


@pytest.fixture(scope="module")
def real_grid(jacksboro_tif):
    return load_terrain(jacksboro_tif, EnuFrame(36.59, -84.25, 0.0), Box(-6000, 6000, -6000, 6000), cell_m=90)


@pytest.mark.parametrize("max_error", [2.0, 8.0, 25.0])
def test_error_target_holds_on_every_node_of_a_real_dem(real_grid, max_error):
    tin = build_tin(real_grid, max_error_m=max_error, conservative=False)
    gx, gy = np.meshgrid(real_grid.x_m, real_grid.y_m)
    surface = tin_on_nodes_brute_force(tin, gx, gy)
    assert not np.isnan(surface).any(), "the TIN must cover the whole box"
    true_error = np.max(np.abs(surface - real_grid.z_m))
    assert true_error <= max_error + 1e-6
    assert true_error == pytest.approx(tin.max_error_m, abs=1e-6)
    assert tin.stop_reason == "max_error"


@pytest.mark.parametrize("budget", [2, 3, 10, 32, 57])
def test_triangle_budget_is_a_hard_cap(budget):
    grid = synthetic_grid(hills)
    tin = build_tin(grid, max_error_m=0.01, max_triangles=budget)
    assert 2 <= tin.n_triangles <= budget
    assert tin.stop_reason == "max_triangles"
    assert budget - tin.n_triangles <= 1


def test_triangles_tile_the_box_counter_clockwise():
    grid = synthetic_grid(hills)
    tin = build_tin(grid, max_error_m=3.0)
    xy = tin.vertices_m[:, :2]
    a, b, c = (xy[tin.triangles[:, k]] for k in range(3))
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    assert (cross > 0).all()
    assert 0.5 * cross.sum() == pytest.approx(grid.box.width_m * grid.box.height_m)


def test_vertex_triangle_sets_of_eq_23():
    tin = build_tin(synthetic_grid(hills), max_error_m=5.0)
    sets = tin.vertex_triangles
    assert len(sets) == tin.n_vertices
    assert sum(len(s) for s in sets) == 3 * tin.n_triangles
    for t, tri in enumerate(tin.triangles):
        for v in range(tin.n_vertices):
            assert (t in sets[v]) == (v in tri)


@pytest.mark.parametrize("lift", ["vertex", "uniform"])
def test_conservative_lift_keeps_the_tin_above_every_node(real_grid, lift):
    tin = build_tin(real_grid, max_error_m=1.0, max_triangles=40, lift=lift)
    gx, gy = np.meshgrid(real_grid.x_m, real_grid.y_m)
    surface = tin_on_nodes_brute_force(tin, gx, gy)
    assert np.min(surface - real_grid.z_m) >= -1e-6
    assert tin.max_below_m <= 1e-6
    assert (tin.lift_m >= 0).all() and tin.max_lift_m > 0
    assert tin.max_above_m == pytest.approx(np.max(surface - real_grid.z_m), abs=1e-6)


@pytest.mark.parametrize("lift", ["vertex", "uniform"])
def test_conservative_lift_keeps_the_tin_above_the_terrain_between_the_nodes(real_grid, lift):
    # the terrain is the grid's bilinear surface (TerrainGrid.height_at), which rises above a TIN edge
    # crossing a cell between its nodes: sampled on a lattice 1/7 of a cell apart, off the nodes
    tin = build_tin(real_grid, max_error_m=1.0, max_triangles=40, lift=lift)
    cell = real_grid.x_m[1] - real_grid.x_m[0]
    xs = np.arange(real_grid.x_m[0], real_grid.x_m[-1], cell / 7)
    ys = np.arange(real_grid.y_m[0], real_grid.y_m[-1], cell / 7)
    gx, gy = np.meshgrid(xs, ys)
    above = tin_on_nodes_brute_force(tin, gx, gy) - real_grid.height_at(gx, gy)
    assert np.nanmin(above) >= -1e-6
    assert tin.max_below_m <= 1e-6


def test_a_node_above_the_tin_is_lifted_over_where_no_edge_point_is_below():
    # a 5 m spike at one node inside a triangle, away from the two-triangle TIN's diagonal: no point
    # of an edge is below the terrain, and the node alone must still lift the TIN (a review found the
    # lift skipped its LP then)
    xs, ys = np.arange(9) * 10.0, np.arange(9) * 10.0
    z = np.zeros((9, 9))
    z[1, 4] = 5.0
    grid = TerrainGrid(x_m=xs, y_m=ys, z_m=z, elevation_m=z, frame=EnuFrame(60.0, 10.0))
    for lift in ("vertex", "uniform"):
        tin = build_tin(grid, max_error_m=10.0, max_triangles=2, lift=lift)
        assert tin.n_triangles == 2
        assert tin.height_at([40.0], [10.0])[0] >= 5.0 - 1e-6 and tin.max_below_m <= 1e-6


def test_vertex_lift_adds_less_than_uniform_lift(real_grid):
    per_vertex = build_tin(real_grid, max_error_m=1.0, max_triangles=40, lift="vertex")
    uniform = build_tin(real_grid, max_error_m=1.0, max_triangles=40, lift="uniform")
    assert np.array_equal(per_vertex.triangles, uniform.triangles)
    assert per_vertex.lift_m.mean() < uniform.lift_m.mean()


@pytest.mark.parametrize("seed", range(8))
def test_vertex_lift_never_exceeds_the_uniform_lift_on_random_terrains(seed):
    """The per-vertex lift's largest lift is the least one: at most the uniform lift on random rough
    terrains and budgets (it once minimised the added volume alone, up to four times the uniform lift)."""
    rng = np.random.default_rng(seed)
    nx, ny = rng.integers(30, 90, size=2)
    cell = float(rng.uniform(10, 90))
    z = np.cumsum(np.cumsum(rng.normal(0, 3, (ny, nx)), axis=0), axis=1) + 500 * rng.random((ny, nx)) ** 8
    xs, ys = np.arange(nx) * cell, np.arange(ny) * cell
    grid = TerrainGrid(x_m=xs, y_m=ys, z_m=z, elevation_m=z, frame=EnuFrame(45.0, 7.0))
    budget = int(rng.integers(8, 300))
    per_vertex = build_tin(grid, max_error_m=0.5, max_triangles=budget, lift="vertex")
    uniform = build_tin(grid, max_error_m=0.5, max_triangles=budget, lift="uniform")
    assert per_vertex.max_lift_m <= uniform.max_lift_m + 1e-6
    assert per_vertex.lift_m.mean() <= uniform.lift_m.mean() + 1e-6
    gx, gy = np.meshgrid(xs, ys)
    assert np.all(tin_on_nodes_brute_force(per_vertex, gx, gy) >= z - 1e-6), "conservative at every node"


@pytest.mark.parametrize("func", [lambda x, y: 0 * x + 42.0, lambda x, y: 10 + 0.05 * x - 0.2 * y],
                         ids=["flat", "planar"])
def test_degenerate_terrain_gives_two_triangles(func):
    tin = build_tin(synthetic_grid(func), max_error_m=0.5)
    assert tin.n_triangles == 2 and tin.n_vertices == 4
    assert tin.max_error_m < 1e-9 and tin.max_lift_m < 1e-6


def test_tin_height_query_matches_brute_force():
    grid = synthetic_grid(hills)
    tin = build_tin(grid, max_error_m=4.0)
    rng = np.random.default_rng(1)
    x, y = rng.uniform(0, 800, 300), rng.uniform(0, 600, 300)
    assert np.allclose(tin.height_at(x, y), tin_on_nodes_brute_force(tin, x, y))
    assert np.isnan(tin.height_at(-5.0, 10.0))


def test_invalid_parameters():
    grid = synthetic_grid(hills)
    with pytest.raises(ValueError, match="max_error_m"):
        build_tin(grid, max_error_m=0)
    with pytest.raises(ValueError, match="max_triangles"):
        build_tin(grid, max_triangles=1)
    with pytest.raises(ValueError, match="lift"):
        build_tin(grid, lift="sideways")
