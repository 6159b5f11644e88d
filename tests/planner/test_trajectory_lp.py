"""The trajectory LP's assembly (planner.strategy.trajectory) in blocks, and the triangles meeting its
trust squares (planner.strategy.geometry), against independent ones: rows given one at a time, and
shapely's polygon intersection."""

import numpy as np
from shapely.geometry import Polygon, box

from planner.strategy.geometry import triangle_pairs_meeting_squares, triangles_meeting_square
from planner.strategy.trajectory import _Lp


def _one_at_a_time(rows, columns):
    """The matrix of ``rows`` (cols, vals) built entry by entry, as a dense array."""
    dense = np.zeros((len(rows), columns))
    for r, (cols, vals) in enumerate(rows):
        for c, v in zip(cols, vals):
            dense[r, c] += v
    return dense


def test_blocks_give_the_rows_in_order_with_every_entry():
    rng = np.random.default_rng(7)
    lp = _Lp()
    x = lp.variables((5, 3))
    fixed = np.stack([rng.choice(15, 3, replace=False) for _ in range(4)])  # no repeats in a row
    vals = rng.normal(size=(4, 3))
    lp.rows(fixed, vals, lower=rng.normal(size=4), upper=np.inf)
    lp.row([x[0, 0], x[1, 2]], [2.0, 0.0], lower=-1.0, upper=1.0)  # an explicit zero is kept
    lengths = np.array([1, 3, 2])
    ragged = np.concatenate([rng.choice(15, n, replace=False) for n in lengths])
    rvals = rng.normal(size=lengths.sum())
    lp.ragged_rows(lengths, ragged, rvals, upper=[1.0, 2.0, 3.0])
    a, lower, upper = lp.matrix()
    expected = [(list(c), list(v)) for c, v in zip(fixed, vals)] + [([x[0, 0], x[1, 2]], [2.0, 0.0])]
    at = np.cumsum([0, *lengths])
    expected += [(list(ragged[at[i]:at[i + 1]]), list(rvals[at[i]:at[i + 1]])) for i in range(3)]
    assert lp.n_rows == len(expected) == 8
    assert a.shape == (8, 15)
    assert a.nnz == 4 * 3 + 2 + lengths.sum()  # the explicit zero counted, as HiGHS gets it
    np.testing.assert_array_equal(a.toarray(), _one_at_a_time(expected, 15))
    assert lower[4] == -1.0 and upper[4] == 1.0 and list(upper[5:]) == [1.0, 2.0, 3.0]
    assert np.all(np.isinf(upper[:4]))


def test_bounds_tighten_only():
    lp = _Lp()
    x = lp.variables((3,), lb=-5.0, ub=5.0)
    lp.bounds(x, lb=[-6.0, -1.0, 0.0], ub=[6.0, 4.0, 0.0])
    lp.bounds(x[[1, 1]], lb=[-2.0, 0.5])  # a column given twice: the tighter of both
    lp.bounds([x[0]], ub=[3.0])
    assert list(lp.lb) == [-5.0, 0.5, 0.0] and list(lp.ub) == [3.0, 4.0, 0.0]


def test_triangles_meeting_squares_match_shapely():
    rng = np.random.default_rng(3)
    corners = rng.uniform(0, 1000, size=(300, 1, 2)) + rng.uniform(-60, 60, size=(300, 3, 2))
    centres = rng.uniform(0, 1000, size=(150, 2))
    half = rng.uniform(5, 80, size=(150, 1))
    los, his = centres - half, centres + half
    square, tri = triangle_pairs_meeting_squares(corners, los, his)
    got = set(zip(square.tolist(), tri.tolist()))
    polygons = [Polygon(c) for c in corners]
    expected = {(k, t) for k in range(len(los)) for t, poly in enumerate(polygons)
                if poly.intersects(box(*los[k], *his[k]))}
    assert got == expected and len(expected) > 100
    order = np.lexsort((tri, square))
    assert np.array_equal(order, np.arange(len(square)))  # by square, then triangle
    for k in range(0, len(los), 10):  # one square's mask
        assert set(np.flatnonzero(triangles_meeting_square(corners, los[k], his[k]))) == \
            {t for j, t in expected if j == k}
