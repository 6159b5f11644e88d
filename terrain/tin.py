"""TIN simplification for the MILP's anti-grounding constraints (17)-(24) in [GJ], Section 3.7.

The TIN is made by incremental (greedy-insertion) Delaunay triangulation, Garland & Heckbert's
algorithm: start from the box's two triangles, repeatedly insert the grid node of largest vertical
error and restore the Delaunay property by edge flips, until the largest error is at most
``max_error_m`` or the triangle budget is reached. The insertion itself runs in pydelatin (a C++
implementation of exactly that algorithm); this module adds the ENU frame, exact float64 vertex
heights from the grid, the triangle budget as a hard cap, the true error measured on every grid
node, the conservative lift, and the vertex-to-triangle sets D_l of eq. (23).

Conservative mode lifts the TIN so that it is nowhere below the terrain, the grid's bilinear surface
(``TerrainGrid.height_at``), so clearance planned over the TIN (eq. (24)) holds over the terrain.
Holding it at the grid's nodes is not enough: where a TIN edge crosses a cell the bilinear surface
can rise above it between the nodes (up to 1.17 m on the built-in terrain's 32-triangle TIN, which a
plan flying at the clearance then broke). On each piece of a cell that no TIN edge crosses the
difference terrain - TIN is bilinear, so linear along every axis-parallel line and largest on the
piece's boundary: at a node, where a TIN edge crosses a grid line, or at the top of the parabola
that the difference follows along a TIN edge inside one cell (:func:`_edge_points`). The lift holds
the TIN above the terrain at all of these. ``lift="vertex"`` lifts each vertex by its own amount: the
largest lift as small as it can be (the largest shortfall), then the least added volume with no lift
above that (a linear programme, solved by HiGHS through SciPy), so never more than the uniform lift; ``lift="uniform"``
raises the whole TIN by its largest shortfall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
from matplotlib.tri import Triangulation
from pydelatin import Delatin
from scipy import sparse
from scipy.optimize import linprog

from .errors import TerrainInputError
from .focus import dilated, envelope_outside
from .grid import TerrainGrid

LIFT_MODES = ("vertex", "uniform")


@dataclass(frozen=True, eq=False)
class Tin:
    """A triangulated irregular network over an ENU box.

    ``vertices_m`` (m, 3) holds x, y [m] and the surface height h [m] (ENU z, lifted in conservative
    mode); ``triangles`` (T, 3) holds vertex indices, counter-clockwise seen from above;
    ``lift_m`` (m,) is how much each vertex was raised [m]. ``max_error_m`` is the largest
    |TIN - grid| over all grid nodes before the lift, ``max_below_m`` / ``max_above_m`` the largest
    amount the final TIN lies below / above the grid [m]. ``stop_reason`` is ``"max_error"`` or
    ``"max_triangles"``. A TIN built with a focus (terrain.focus) measures ``max_error_m`` against the
    surface it was fitted to (the DEM in the focus, an envelope above it elsewhere) and
    ``max_above_focus_m`` inside the focus.
    """

    vertices_m: np.ndarray
    triangles: np.ndarray
    lift_m: np.ndarray
    max_error_m: float
    max_below_m: float
    max_above_m: float
    stop_reason: str
    #: the largest amount the TIN lies above the grid inside its focus (terrain.focus; the whole box without one) [m]
    max_above_focus_m: float | None = None

    @property
    def n_vertices(self) -> int:
        return len(self.vertices_m)

    @property
    def n_triangles(self) -> int:
        return len(self.triangles)

    @property
    def max_lift_m(self) -> float:
        return float(self.lift_m.max()) if len(self.lift_m) else 0.0

    @cached_property
    def vertex_triangles(self) -> tuple[tuple[int, ...], ...]:
        """D_l of eq. (23): for each vertex l, the indices of the triangles that share it."""
        sets: list[list[int]] = [[] for _ in range(self.n_vertices)]
        for t, tri in enumerate(self.triangles):
            for v in tri:
                sets[int(v)].append(t)
        return tuple(tuple(s) for s in sets)

    @cached_property
    def trifinder(self):
        """matplotlib's point locator over the triangles, made once per TIN: making it costs about
        30 ms on 8 000 triangles, and the strategy asks for heights hundreds of times per plan."""
        return Triangulation(self.vertices_m[:, 0], self.vertices_m[:, 1], self.triangles).get_trifinder()

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop("trifinder", None)  # a C++ object: made again where needed
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)

    def height_at(self, x_m, y_m) -> np.ndarray:
        """TIN surface height [m] at ENU points; NaN outside the TIN."""
        tri, bary = locate(self.vertices_m[:, :2], self.triangles, x_m, y_m, self.trifinder)
        h = self.vertices_m[:, 2]
        out = np.einsum("...k,...k->...", bary, h[self.triangles[np.maximum(tri, 0)]])
        return np.where(tri >= 0, out, np.nan)

    def summary(self) -> dict:
        return {"vertices": self.n_vertices, "triangles": self.n_triangles,
                "max_error_m": self.max_error_m, "max_lift_m": self.max_lift_m,
                "max_below_m": self.max_below_m, "max_above_m": self.max_above_m,
                "max_above_focus_m": self.max_above_m if self.max_above_focus_m is None else self.max_above_focus_m,
                "stop_reason": self.stop_reason}


def locate(xy: np.ndarray, triangles: np.ndarray, x_m, y_m, finder=None) -> tuple[np.ndarray, np.ndarray]:
    """Triangle index (-1 outside) and barycentric coordinates (..., 3) of many points (``finder``:
    the triangles' trifinder where one is made already, Tin.trifinder)."""
    x, y = np.broadcast_arrays(np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float))
    finder = finder or Triangulation(xy[:, 0], xy[:, 1], triangles).get_trifinder()
    tri = np.asarray(finder(x, y))
    corners = xy[triangles[np.maximum(tri, 0)]]  # (..., 3, 2)
    a, b, c = corners[..., 0, :], corners[..., 1, :], corners[..., 2, :]
    det = (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (c[..., 0] - a[..., 0]) * (b[..., 1] - a[..., 1])
    l1 = ((x - a[..., 0]) * (c[..., 1] - a[..., 1]) - (c[..., 0] - a[..., 0]) * (y - a[..., 1])) / det
    l2 = ((b[..., 0] - a[..., 0]) * (y - a[..., 1]) - (x - a[..., 0]) * (b[..., 1] - a[..., 1])) / det
    return tri, np.stack([1 - l1 - l2, l1, l2], axis=-1)


def _greedy_insertion(values: np.ndarray, max_error_m: float, max_triangles: int | None):
    """Grid-index vertices (iy, ix) and triangles of pydelatin's greedy insertion, capped."""
    arr = np.ascontiguousarray(values[::-1], dtype=np.float64)  # pydelatin's y = rows - 1 - row
    budget = max_triangles
    while True:
        mesh = Delatin(arr, max_error=max_error_m, max_triangles=budget)
        triangles = np.asarray(mesh.triangles, dtype=np.int64)
        if max_triangles is None or len(triangles) <= max_triangles or budget <= 2:
            break
        budget -= 1  # an interior insertion adds two triangles: step back until within budget
    pix = np.rint(np.asarray(mesh.vertices)[:, :2]).astype(np.int64)
    return pix[:, 1], pix[:, 0], triangles


def build_tin(grid: TerrainGrid, max_error_m: float = 10.0, max_triangles: int | None = None, *,
              conservative: bool = True, lift: str = "vertex", focus: np.ndarray | None = None,
              between_steps_m: float = 0.0) -> Tin:
    """Greedy-insertion Delaunay TIN of ``grid.z_m`` over the grid's whole box.

    Parameters
    ----------
    max_error_m : stop once no grid node is further than this from the TIN vertically [m]
    max_triangles : stop before the TIN would have more triangles than this (at least 2)
    conservative : lift the TIN so it is nowhere below a grid node
    lift : ``"vertex"`` (least per-vertex lift, by LP) or ``"uniform"``
    focus : a boolean mask of the grid's nodes where the TIN must follow the DEM
        (terrain.focus.focus_mask); elsewhere it is fitted to an envelope above the DEM
        (terrain.focus.envelope_outside), so it needs few triangles there and stays conservative
    between_steps_m : fit the TIN to the DEM's highest point within this distance [m] (terrain.focus.dilated),
        so that clearance at two sample times this far apart holds along the straight way between them
    """
    if not (math.isfinite(max_error_m) and max_error_m > 0):
        raise TerrainInputError(f"max_error_m {max_error_m!r} must be a positive number of metres")
    if max_triangles is not None and max_triangles < 2:
        raise TerrainInputError(f"max_triangles {max_triangles!r} must be at least 2 (the box's two triangles)")
    if lift not in LIFT_MODES:
        raise TerrainInputError(f"lift {lift!r} is not one of {LIFT_MODES}")
    if focus is not None and np.shape(focus) != grid.shape:
        raise TerrainInputError(f"focus has shape {np.shape(focus)}, the grid {grid.shape}")
    if not (math.isfinite(between_steps_m) and between_steps_m >= 0):
        raise TerrainInputError(f"between_steps_m {between_steps_m!r} must be a distance of 0 m or more")
    base = grid if between_steps_m == 0 else replace(grid, z_m=dilated(grid, between_steps_m))
    fitted = base.z_m if focus is None else envelope_outside(base, np.asarray(focus, dtype=bool))
    iy, ix, triangles = _greedy_insertion(fitted, max_error_m, max_triangles)
    xy = np.column_stack([grid.x_m[ix], grid.y_m[iy]])
    h = fitted[iy, ix].astype(float)
    triangles = _counter_clockwise(xy, triangles)

    tri_idx = _rasterize(iy, ix, triangles, grid.shape)
    if (tri_idx < 0).any():
        raise RuntimeError(f"TIN leaves {int((tri_idx < 0).sum())} grid nodes uncovered")
    surface = _surface(iy, ix, triangles, h, tri_idx)
    max_error = float(np.max(np.abs(surface - fitted)))
    stop = "max_error" if max_error <= max_error_m + 1e-6 else "max_triangles"

    lift_m = np.zeros(len(h))
    below_m = float(np.max(grid.z_m - surface))
    if conservative:  # over the fitted surface, which is nowhere below the DEM
        lift_m, edge_below_m = _conservative_lift(fitted, iy, ix, triangles, h, tri_idx, xy, surface, lift)
        surface = _surface(iy, ix, triangles, h + lift_m, tri_idx)
        below_m = max(float(np.max(grid.z_m - surface)), edge_below_m)
    vertices = np.column_stack([xy, h + lift_m])
    above = surface - grid.z_m
    return Tin(vertices_m=vertices, triangles=triangles, lift_m=lift_m, max_error_m=max_error,
               max_below_m=float(max(0.0, below_m)), max_above_m=float(max(0.0, np.max(above))), stop_reason=stop,
               max_above_focus_m=None if focus is None else float(max(0.0, np.max(above[np.asarray(focus, bool)],
                                                                                   initial=0.0))))


#: rounds of the vertex lift's LP, each adding the edge points where the lifted TIN is still below.
#: One: the LP over the nodes and the unlifted TIN's edge points leaves only the shift of the parabola
#: tops (none on the built-in terrain's 32-triangle TIN), which the uniform top-up covers; each further round solves
#: the whole LP again (benchmarks/tin.py, 1025 x 1025 grid at 1 m: 12.4 s with one round, 40.4 s with three)
LIFT_ROUNDS = 1


def _conservative_lift(z, iy, ix, triangles, h, tri_idx, xy, surface, lift) -> tuple[np.ndarray, float]:
    """Per-vertex lifts [m] that keep the TIN at or above the grid's bilinear surface everywhere
    (module docstring): at every node and at the edge points of :func:`_edge_points`. The tops of
    the parabolas move as the TIN is lifted, so the LP is solved again with the points still below
    added, and what remains after LIFT_ROUNDS (or in uniform mode, all of it) is added to every vertex.
    Returns (the lifts, the largest shortfall grid - TIN left at the edge points of the lifted TIN [m])."""
    shortfall = z - surface
    if lift == "uniform":
        _, _, edge_short = _edge_points(z, iy, ix, triangles, h)
        top = max(0.0, float(shortfall.max()), float(edge_short.max(initial=0.0)))
        return np.full(len(h), top), float(edge_short.max(initial=-np.inf)) - top
    uniform = _conservative_lift(z, iy, ix, triangles, h, tri_idx, xy, surface, "uniform")
    vertex = _vertex_lift(z, iy, ix, triangles, h, tri_idx, xy, shortfall)
    # the edge points' top-up after the LP can (rarely) carry a vertex past the uniform lift: then the
    # uniform one is the least largest lift
    return vertex if vertex[0].max(initial=0.0) <= uniform[0].max(initial=0.0) + 1e-6 else uniform


def _vertex_lift(z, iy, ix, triangles, h, tri_idx, xy, shortfall) -> tuple[np.ndarray, float]:
    """The per-vertex lift of :func:`_conservative_lift` (:func:`_least_lift` over the nodes below the
    TIN and the edge points, LIFT_ROUNDS times, and a uniform top-up of what remains)."""
    rows, cols = np.nonzero(shortfall > 1e-9)
    tri = tri_idx[rows, cols]
    corner = [triangles[tri]]
    bary = [_node_barycentric(iy, ix, triangles, tri, rows, cols)]
    need = [shortfall[rows, cols]]
    lift_m = np.zeros(len(h))
    for k in range(LIFT_ROUNDS):
        e_corner, e_bary, e_short = _edge_points(z, iy, ix, triangles, h + lift_m)
        below = e_short > 1e-9
        if not below.any() and k > 0:
            return lift_m, float(e_short.max(initial=-np.inf))
        # as a shortfall of the unlifted TIN: what the lift must add there (the first round's LP holds
        # the nodes too, edge points below or not)
        corner.append(e_corner[below])
        bary.append(e_bary[below])
        need.append(e_short[below] + (e_bary[below] * lift_m[e_corner[below]]).sum(axis=1))
        lift_m = _least_lift(xy, triangles, np.concatenate(corner), np.concatenate(bary), np.concatenate(need))
    _, _, e_short = _edge_points(z, iy, ix, triangles, h + lift_m)
    top = max(0.0, float(e_short.max(initial=0.0)))
    return lift_m + top, float(e_short.max(initial=-np.inf)) - top


def _bilinear(z: np.ndarray, cols: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The grid's bilinear surface at points given in grid-index space (as TerrainGrid.height_at)."""
    ny, nx = z.shape
    c0 = np.clip(np.floor(cols).astype(np.int64), 0, nx - 2)
    r0 = np.clip(np.floor(rows).astype(np.int64), 0, ny - 2)
    fc, fr = cols - c0, rows - r0
    return (z[r0, c0] * (1 - fc) * (1 - fr) + z[r0, c0 + 1] * fc * (1 - fr)
            + z[r0 + 1, c0] * (1 - fc) * fr + z[r0 + 1, c0 + 1] * fc * fr)


def _edge_points(z, iy, ix, triangles, h):
    """The points of the TIN's edges where the grid's bilinear surface can rise furthest above the
    TIN with vertex heights ``h``: where each edge crosses a grid line, and inside each cell the top
    of the parabola terrain - TIN follows along the edge, where it has one. Returns (corner (n, 3),
    barycentric coordinates (n, 3) in one of the edge's triangles, shortfall grid - TIN (n,) [m]),
    in grid-index space, for all edges at once."""
    pairs = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    owner = np.tile(np.arange(len(triangles)), 3)
    pairs = np.sort(pairs, axis=1)
    pairs, first = np.unique(pairs, axis=0, return_index=True)
    owner = owner[first]
    a, b = pairs[:, 0], pairs[:, 1]
    c0, r0 = ix[a].astype(float), iy[a].astype(float)
    dc, dr = (ix[b] - ix[a]).astype(float), (iy[b] - iy[a]).astype(float)
    # the edge parameters u in [0, 1] of its ends and of its crossings with grid lines
    edge = [np.arange(len(a)), np.arange(len(a))]
    u = [np.zeros(len(a)), np.ones(len(a))]
    for d in (np.abs(dc).astype(np.int64), np.abs(dr).astype(np.int64)):
        inner = np.maximum(d - 1, 0)
        e = np.repeat(np.arange(len(a)), inner)
        k = np.arange(int(inner.sum())) - np.repeat(np.cumsum(inner) - inner, inner) + 1
        edge.append(e)
        u.append(k / np.maximum(d[e], 1))
    edge, u = np.concatenate(edge), np.concatenate(u)
    order = np.lexsort((u, edge))
    edge, u = edge[order], u[order]
    keep = np.ones(len(u), dtype=bool)
    keep[1:] = (edge[1:] != edge[:-1]) | (u[1:] - u[:-1] > 1e-12)
    edge, u = edge[keep], u[keep]

    def short(e, t):  # grid - TIN at parameter t of edge e
        return _bilinear(z, c0[e] + t * dc[e], r0[e] + t * dr[e]) - (h[a[e]] + t * (h[b[e]] - h[a[e]]))
    # inside each cell the difference is a parabola in u: its top from the ends and the middle
    same = edge[1:] == edge[:-1]
    e = edge[:-1][same]
    ta, tb = u[:-1][same], u[1:][same]
    d0, dm, d1 = short(e, ta), short(e, (ta + tb) / 2), short(e, tb)
    curve = 2 * d0 - 4 * dm + 2 * d1
    slope = -3 * d0 + 4 * dm - d1
    with np.errstate(divide="ignore", invalid="ignore"):
        s_top = np.where(curve < -1e-12, -slope / (2 * curve), -1.0)
    top = (s_top > 0) & (s_top < 1)
    edge = np.concatenate([edge, e[top]])
    u = np.concatenate([u, ta[top] + s_top[top] * (tb[top] - ta[top])])
    corner = triangles[owner[edge]]
    bary = (corner == a[edge][:, None]) * (1 - u)[:, None] + (corner == b[edge][:, None]) * u[:, None]
    return corner, bary, short(edge, u)


def _rasterize(iy: np.ndarray, ix: np.ndarray, triangles: np.ndarray, shape: tuple[int, int]):
    """Containing triangle and barycentric coordinates of every grid node, in grid-index space.

    The TIN's vertices are grid nodes, so each triangle is scanned row by row: the span of node
    columns inside it on each row is found from its edges, for all triangles at once as flat numpy
    batches. A node on a shared edge takes either triangle.
    """
    r = iy[triangles].astype(np.int64)
    c = ix[triangles].astype(np.int64)
    r0, r1 = r.min(1), r.max(1)
    height = r1 - r0 + 1
    t = np.repeat(np.arange(len(triangles)), height)
    y = (r0[t] + np.arange(int(height.sum())) - np.repeat(np.cumsum(height) - height, height)).astype(float)
    lo = np.full(len(t), np.inf)
    hi = np.full(len(t), -np.inf)
    for a, b in ((0, 1), (1, 2), (2, 0)):
        ya, yb = r[t, a].astype(float), r[t, b].astype(float)
        xa, xb = c[t, a].astype(float), c[t, b].astype(float)
        spans = (np.minimum(ya, yb) <= y) & (y <= np.maximum(ya, yb))
        flat = ya == yb
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.where(flat, xa, xa + (y - ya) * (xb - xa) / (yb - ya))
        lo = np.where(spans, np.minimum(lo, np.where(flat, np.minimum(xa, xb), x)), lo)
        hi = np.where(spans, np.maximum(hi, np.where(flat, np.maximum(xa, xb), x)), hi)
    first = np.ceil(lo - 1e-9).astype(np.int64)
    count = np.maximum(np.floor(hi + 1e-9).astype(np.int64) - first + 1, 0)
    k = np.repeat(np.arange(len(t)), count)
    cols = first[k] + np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    rows = y[k].astype(np.int64)
    tri_idx = np.full(shape, -1, dtype=np.int64)
    tri_idx[rows, cols] = t[k]
    return tri_idx


def _planes(iy, ix, triangles, h) -> np.ndarray:
    """Per triangle, (a, b, c) of its plane h = a * col + b * row + c in grid-index space."""
    r = iy[triangles].astype(float)
    c = ix[triangles].astype(float)
    hv = h[triangles]
    d1c, d1r, d1h = c[:, 1] - c[:, 0], r[:, 1] - r[:, 0], hv[:, 1] - hv[:, 0]
    d2c, d2r, d2h = c[:, 2] - c[:, 0], r[:, 2] - r[:, 0], hv[:, 2] - hv[:, 0]
    det = d1c * d2r - d2c * d1r
    a = (d1h * d2r - d2h * d1r) / det
    b = (d1c * d2h - d2c * d1h) / det
    return np.column_stack([a, b, hv[:, 0] - a * c[:, 0] - b * r[:, 0]])


def _surface(iy, ix, triangles, h, tri_idx) -> np.ndarray:
    """The TIN's height at every grid node, from each node's triangle's plane."""
    ny, nx = tri_idx.shape
    plane = _planes(iy, ix, triangles, h)[tri_idx]
    return plane[..., 0] * np.arange(nx)[None, :] + plane[..., 1] * np.arange(ny)[:, None] + plane[..., 2]


def _node_barycentric(iy, ix, triangles, tri, rows, cols) -> np.ndarray:
    """Barycentric coordinates (n, 3) of grid nodes (rows, cols) in their triangles ``tri``."""
    corner = triangles[tri]
    ra, rb, rc = (iy[corner[:, k]].astype(float) for k in range(3))
    ca, cb, cc = (ix[corner[:, k]].astype(float) for k in range(3))
    det = (cb - ca) * (rc - ra) - (cc - ca) * (rb - ra)
    l1 = ((cols - ca) * (rc - ra) - (cc - ca) * (rows - ra)) / det
    l2 = ((cb - ca) * (rows - ra) - (cols - ca) * (rb - ra)) / det
    return np.column_stack([1.0 - l1 - l2, l1, l2])


def _counter_clockwise(xy: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    a, b, c = xy[triangles[:, 0]], xy[triangles[:, 1]], xy[triangles[:, 2]]
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    out = triangles.copy()
    out[cross < 0] = out[cross < 0][:, [0, 2, 1]]
    return out[np.abs(cross) > 0]


def _least_lift(xy, triangles, corner, bary, shortfall) -> np.ndarray:
    """Per-vertex lifts >= 0 with TIN + lift >= grid at the given nodes, the largest lift least (the
    largest shortfall), and among those the least added volume (an LP, HiGHS through SciPy).

    ``corner`` (n, 3), ``bary`` (n, 3) and ``shortfall`` (n,) describe the nodes the TIN is below.
    """
    n = len(xy)
    if len(shortfall) == 0:
        return np.zeros(n)
    rows = np.repeat(np.arange(len(shortfall)), 3)
    A = sparse.csr_matrix((-bary.ravel(), (rows, corner.ravel())), shape=(len(shortfall), n))
    # the least largest lift is the largest shortfall: every point's lift is a mix of its corners' lifts,
    # so one of them is at least its shortfall, and the uniform lift by the largest shortfall holds all
    largest = float(shortfall.max())
    # then: the least added volume with no lift above it
    a, b, c = xy[triangles[:, 0]], xy[triangles[:, 1]], xy[triangles[:, 2]]
    area = 0.5 * np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1]))
    weight = np.zeros(n)
    np.add.at(weight, triangles.ravel(), np.repeat(area / 3.0, 3))
    res = linprog(weight / weight.sum(), A_ub=A, b_ub=-shortfall,
                  bounds=(0, largest * (1 + 1e-9) + 1e-9), method="highs")
    if res.status != 0:
        raise RuntimeError(f"TIN lift LP failed: {res.message}")
    lift = np.maximum(res.x, 0.0)
    residual = shortfall - (bary * lift[corner]).sum(axis=1)
    return lift + max(0.0, float(residual.max()))
