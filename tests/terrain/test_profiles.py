import numpy as np
import pytest

from terrain import EnuFrame, TerrainGrid, TerrainQueryError, terrain_profiles


def plane_grid():
    xs, ys = np.linspace(0, 1000, 51), np.linspace(0, 800, 41)
    gx, gy = np.meshgrid(xs, ys)
    z = 50 + 0.1 * gx - 0.05 * gy
    return TerrainGrid(x_m=xs, y_m=ys, z_m=z, elevation_m=z + 3.0, frame=EnuFrame(60, 10))


def test_bilinear_height_is_exact_on_a_plane():
    grid = plane_grid()
    rng = np.random.default_rng(0)
    x, y = rng.uniform(0, 1000, 500), rng.uniform(0, 800, 500)
    assert np.allclose(grid.height_at(x, y), 50 + 0.1 * x - 0.05 * y)
    assert np.allclose(grid.height_at(x, y, "elevation"), 53 + 0.1 * x - 0.05 * y)
    assert grid.height_at(np.zeros((2, 3)), np.zeros((2, 3))).shape == (2, 3)


def test_queries_outside_the_grid_name_the_point():
    with pytest.raises(TerrainQueryError, match=r"1 of 2 query points.*\(1200.0, 10.0\)"):
        plane_grid().height_at([10.0, 1200.0], [10.0, 10.0])


def test_profiles_sample_uniformly_with_itm_distance():
    grid = plane_grid()
    starts = np.array([[10.0, 10.0, 150.0], [500.0, 400.0, 90.0], [0.0, 0.0, 100.0]])
    ends = np.array([[990.0, 790.0, 200.0], [520.0, 400.0, 70.0], [0.0, 0.0, 60.0]])
    prof = terrain_profiles(grid, starts, ends, spacing_m=30.0)
    assert len(prof) == 3
    assert np.all(prof.spacing_m <= 30.0 + 1e-9)
    assert np.allclose(prof.n_intervals * prof.spacing_m, prof.distance_m)
    assert prof.n_intervals[2] == 1 and prof.distance_m[2] == 0.0  # co-located points
    for k in range(3):
        h = prof.heights(k)
        t = np.linspace(0, 1, len(h))
        x = starts[k, 0] + t * (ends[k, 0] - starts[k, 0])
        y = starts[k, 1] + t * (ends[k, 1] - starts[k, 1])
        assert np.allclose(h, 53 + 0.1 * x - 0.05 * y)
        pfl = prof.pfl(k)
        assert pfl[0] == len(h) - 1 and pfl[1] == pytest.approx(prof.spacing_m[k])
    assert np.allclose(prof.start_agl_m, starts[:, 2] - (50 + 0.1 * starts[:, 0] - 0.05 * starts[:, 1]))
    assert np.allclose(prof.end_agl_m, ends[:, 2] - (50 + 0.1 * ends[:, 0] - 0.05 * ends[:, 1]))


def test_batch_equals_one_by_one():
    grid = plane_grid()
    rng = np.random.default_rng(3)
    starts = np.column_stack([rng.uniform(0, 1000, 20), rng.uniform(0, 800, 20), rng.uniform(100, 300, 20)])
    ends = np.column_stack([rng.uniform(0, 1000, 20), rng.uniform(0, 800, 20), rng.uniform(100, 300, 20)])
    batch = terrain_profiles(grid, starts, ends, 25.0, quantity="z")
    for k in range(20):
        one = terrain_profiles(grid, starts[k:k + 1], ends[k:k + 1], 25.0, quantity="z")
        assert np.array_equal(one.heights(0), batch.heights(k))


def test_bad_profile_input():
    grid = plane_grid()
    with pytest.raises(ValueError, match="spacing"):
        terrain_profiles(grid, [[0, 0, 0]], [[1, 1, 1]], 0.0)
    with pytest.raises(ValueError, match=r"\(n, 3\)"):
        terrain_profiles(grid, [[0, 0]], [[1, 1]], 10.0)
    with pytest.raises(TerrainQueryError):
        terrain_profiles(grid, [[0, 0, 0]], [[2000, 1, 1]], 10.0)


def test_take_gives_the_profiles_of_the_links_named_in_that_order():
    grid = plane_grid()
    rng = np.random.default_rng(5)
    starts = np.column_stack([rng.uniform(0, 1000, 6), rng.uniform(0, 800, 6), rng.uniform(100, 300, 6)])
    ends = np.column_stack([rng.uniform(0, 1000, 6), rng.uniform(0, 800, 6), rng.uniform(100, 300, 6)])
    prof = terrain_profiles(grid, starts, ends, 25.0)
    links = [4, 0, 4, 2]
    taken = prof.take(links)
    assert len(taken) == 4
    for k, link in enumerate(links):
        assert np.array_equal(taken.heights(k), prof.heights(link))
        assert taken.pfl(k) == prof.pfl(link)
    assert np.array_equal(taken.end_agl_m, prof.end_agl_m[links])


def test_a_uniform_axis_and_a_non_uniform_one_give_the_same_heights():
    """The arithmetic cell index of a uniform axis against the binary search (an axis that differs
    from uniform by a hair takes the search)."""
    grid = plane_grid()
    rng = np.random.default_rng(8)
    z = rng.normal(100.0, 30.0, grid.z_m.shape)
    uniform = TerrainGrid(x_m=grid.x_m, y_m=grid.y_m, z_m=z, elevation_m=z, frame=grid.frame)
    xs = grid.x_m.copy()
    xs[1:-1] += rng.uniform(-1e-6, 1e-6, len(xs) - 2)
    searched = TerrainGrid(x_m=xs, y_m=grid.y_m, z_m=z, elevation_m=z, frame=grid.frame)
    x = np.concatenate([rng.uniform(0, 1000, 2000), grid.x_m, [0.0, 1000.0]])
    y = np.concatenate([rng.uniform(0, 800, 2000), np.full(len(grid.x_m), 400.0), [800.0, 0.0]])
    np.testing.assert_allclose(uniform.height_at(x, y), searched.height_at(x, y), atol=1e-4)
