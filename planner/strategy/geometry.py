"""Geometry the constructed plans share: polytope ranges (57), base stations in range, TIN floors."""

from __future__ import annotations

import numpy as np

from planner.model.data import PlannerData
from planner.strategy.margins import IN_RANGE_MARGIN_M, TRUST_SQUARE_M


def polytope_range(chi: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """max_kl |chi . xi_kl|: the R_con a link over the difference ``chi`` (rows) needs under (57) [m]."""
    return np.max(np.abs(np.atleast_2d(chi) @ directions.T), axis=1)


def link_need_m(data: PlannerData, a_m, b_m) -> float:
    """The R_con a link between positions ``a_m`` and ``b_m`` needs under (57) [m]."""
    return float(polytope_range(np.asarray(a_m) - np.asarray(b_m), data.con_directions)[0])


def in_link_shadow(data: PlannerData, here_m, b: int) -> bool:
    """Whether ``here_m`` lies in a shadow of base b (planner.model.link_shadows): no data to b from there."""
    name = data.scenario.node_names[b]
    return any(s.contains(here_m) for s in data.link_shadows if s.base == name)


def base_in_range(data: PlannerData, p: int, here_m, step: int, r_con_m=None,
                  margin_m: float = IN_RANGE_MARGIN_M) -> int | None:
    """A base station that vehicle p at ``here_m`` reaches at ``step`` within R_con - margin (57), the
    one needing the least range, outside its link shadows; None where there is none. ``r_con_m``
    defaults to the data's."""
    r_con_m = data.r_con_m if r_con_m is None else r_con_m
    best = None
    for b in data.bases:
        if in_link_shadow(data, here_m, b):
            continue
        need = link_need_m(data, here_m, data.base_position(b))
        if need <= r_con_m[p, b, step] - margin_m and (best is None or need < best[0]):
            best = (need, b)
    return None if best is None else best[1]


def bases_in_range(data: PlannerData, p: int, track_m: np.ndarray, steps, r_con_m=None,
                   margin_m: float = IN_RANGE_MARGIN_M) -> list[int | None]:
    """:func:`base_in_range` for vehicle p at each of ``steps`` along ``track_m`` (N + 1, 3), at once."""
    r_con_m = data.r_con_m if r_con_m is None else r_con_m
    steps = np.asarray(list(steps), dtype=int)
    bases = list(data.bases)
    need = np.stack([polytope_range(track_m[steps] - data.base_position(b), data.con_directions) for b in bases], axis=1)
    limit = np.stack([r_con_m[p, b, steps] for b in bases], axis=1) - margin_m
    need = np.where(need <= limit, need, np.inf)
    if data.link_shadows:
        for k, b in enumerate(bases):
            need[:, k] = np.where([in_link_shadow(data, track_m[i], b) for i in steps], np.inf, need[:, k])
    best = np.argmin(need, axis=1)
    return [bases[k] if np.isfinite(need[j, k]) else None for j, k in enumerate(best)]


def nearest_base(data: PlannerData, here_m) -> int:
    """The base station that a link from ``here_m`` needs the least R_con for (57)."""
    return min(data.bases, key=lambda b: link_need_m(data, here_m, data.base_position(b)))


def pair_r_con_m(data: PlannerData, a: int, b: int, step: int, r_con_m=None) -> float:
    """The R_con of the link a-b at ``step``: a vehicle pair is held to the smaller of its two entries."""
    r_con_m = data.r_con_m if r_con_m is None else r_con_m
    if data.is_vehicle(b):
        return float(min(r_con_m[a, b, step], r_con_m[b, a, step]))
    return float(r_con_m[a, b, step])


def triangles_meeting_square(corners: np.ndarray, lo: np.ndarray, hi: np.ndarray, boxes=None) -> np.ndarray:
    """Which triangles (T, 3, 2) meet the axis-aligned square [lo, hi]: a boolean mask over them
    (:func:`triangle_pairs_meeting_squares`)."""
    _, tri = triangle_pairs_meeting_squares(corners, np.asarray(lo)[None], np.asarray(hi)[None], boxes)
    meets = np.zeros(len(corners), dtype=bool)
    meets[tri] = True
    return meets


#: squares whose box tests run as one array (squares x triangles booleans each)
SQUARES_PER_CHUNK = 64


def triangle_pairs_meeting_squares(corners: np.ndarray, los: np.ndarray, his: np.ndarray,
                                   boxes=None) -> tuple[np.ndarray, np.ndarray]:
    """The pairs (square k, triangle t) where triangle t (of ``corners``, (T, 3, 2)) meets the square
    [los[k], his[k]], by the separating-axis test (the two axes and the three edge normals of each
    triangle), sorted by square, then triangle. ``boxes``: the triangles' (lower, upper) corners (T, 2)
    each, where computed once for many squares. The box test runs for SQUARES_PER_CHUNK squares at once,
    the edge normals on every pair whose boxes meet as one array (over the 12 km example's 2 778
    triangles the test on every one took 80 s of a deterministic solve's starts; one square at a time,
    the edge normals took a third of a 4-UAV descent's 67 s)."""
    t_lo, t_hi = boxes if boxes is not None else (corners.min(axis=1), corners.max(axis=1))
    squares, triangles = [], []
    for first in range(0, len(los), SQUARES_PER_CHUNK):
        lo, hi = los[first:first + SQUARES_PER_CHUNK], his[first:first + SQUARES_PER_CHUNK]
        k, t = np.nonzero((t_lo[None] <= hi[:, None]).all(axis=2) & (t_hi[None] >= lo[:, None]).all(axis=2))
        squares.append(k + first)
        triangles.append(t)
    square, tri = np.concatenate(squares), np.concatenate(triangles)
    keep = _edge_normals_meet(corners[tri], np.asarray(los)[square], np.asarray(his)[square])
    return square[keep], tri[keep]


def _edge_normals_meet(sub: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """For each pair of a triangle ``sub`` (M, 3, 2) and a square [lo, hi] (M, 2 each) whose boxes
    meet: whether no edge normal of the triangle separates them."""
    # the square's corners (M, 4) in x and y: (lo, lo), (hi, lo), (hi, hi), (lo, hi)
    sx = np.stack([lo[:, 0], hi[:, 0], hi[:, 0], lo[:, 0]], axis=1)
    sy = np.stack([lo[:, 1], lo[:, 1], hi[:, 1], hi[:, 1]], axis=1)
    keep = np.ones(len(sub), dtype=bool)
    for e in range(3):
        edge = sub[:, (e + 1) % 3] - sub[:, e]
        nx, ny = -edge[:, 1:2], edge[:, 0:1]
        tri = nx * sub[:, :, 0] + ny * sub[:, :, 1]
        sq = nx * sx + ny * sy
        keep &= (tri.min(axis=1) <= sq.max(axis=1)) & (tri.max(axis=1) >= sq.min(axis=1))
    return keep


def floor_near_m(data: PlannerData, xy_m, half_m: float = TRUST_SQUARE_M) -> float:
    """The highest TIN vertex of the triangles within ``half_m`` of ``xy_m``, plus the clearance and
    2 m: a height that clears the TIN anywhere in that square [m]."""
    tin = data.tin
    corners = tin.vertices_m[tin.triangles]
    xy = np.asarray(xy_m, dtype=float)
    meets = triangles_meeting_square(corners[:, :, :2], xy - half_m, xy + half_m)
    top = corners[meets][:, :, 2].max() if meets.any() else tin.vertices_m[:, 2].max()
    return float(top) + data.scenario.terrain_clearance_m + 2.0


def box_bounds(data: PlannerData) -> tuple[np.ndarray, np.ndarray]:
    """The flight box (10)-(12) as (lower, upper) corners [m]."""
    lim = data.scenario.limits
    return (np.array([lim.x_min_m, lim.y_min_m, lim.z_min_m]), np.array([lim.x_max_m, lim.y_max_m, lim.z_max_m]))


def segment_meets_polygon(a_xy, b_xy, polygon_xy: np.ndarray) -> bool:
    """Whether the segment a-b meets the convex polygon (counter-clockwise or not): Cyrus-Beck
    clipping of the segment by the polygon's half-planes."""
    a, b = np.asarray(a_xy, dtype=float), np.asarray(b_xy, dtype=float)
    pts = np.asarray(polygon_xy, dtype=float)
    centre = pts.mean(axis=0)
    lo, hi = 0.0, 1.0
    d = b - a
    for k in range(len(pts)):
        u, v = pts[k], pts[(k + 1) % len(pts)]
        normal = np.array([v[1] - u[1], u[0] - v[0]])
        if normal @ (centre - u) > 0:
            normal = -normal  # outward
        num, den = normal @ (a - u), normal @ d
        if abs(den) < 1e-12:
            if num > 0:
                return False
            continue
        t = -num / den
        if den < 0:
            lo = max(lo, t)
        else:
            hi = min(hi, t)
        if lo > hi:
            return False
    return True


def detour_xy(a_xy, b_xy, polygon_xy: np.ndarray, margin_m: float) -> list[np.ndarray]:
    """The shorter way from a to b around a convex polygon grown by ``margin_m``: the corner points
    between them (none where the segment misses it). Both ways follow the convex hull of a, b and
    the grown polygon's corners."""
    from scipy.spatial import ConvexHull

    pts = np.asarray(polygon_xy, dtype=float)
    centre = pts.mean(axis=0)
    away = pts - centre
    grown = pts + away / np.maximum(np.linalg.norm(away, axis=1, keepdims=True), 1e-9) * margin_m * np.sqrt(2)
    if not segment_meets_polygon(a_xy, b_xy, grown):
        return []
    cloud = np.vstack([np.asarray(a_xy, dtype=float), np.asarray(b_xy, dtype=float), grown])
    ring = list(ConvexHull(cloud).vertices)
    if 0 not in ring or 1 not in ring:
        return []  # a or b inside the grown polygon: no detour helps
    ia, ib = ring.index(0), ring.index(1)
    n = len(ring)
    one = [ring[(ia + k) % n] for k in range(1, (ib - ia) % n)]
    other = [ring[(ia - k) % n] for k in range(1, (ia - ib) % n)]

    def length(path):
        line = [cloud[0], *cloud[path], cloud[1]]
        return sum(float(np.linalg.norm(q - p)) for p, q in zip(line, line[1:]))
    return [cloud[k] for k in min(one, other, key=length)]
