"""The least height a vehicle can fly at each step of a leg, from the terrain it must clear.

Between a visit at step s with its position in box A and a visit at step s + tau in box B, the
vehicle's velocity lies in the speed polytope (2) scaled by V_max at every step, so by (1) its
horizontal position at step s + j lies in

    R_j = (A_xy + j dt Q) & (B_xy - (tau - j) dt Q) & TIN & limits,

Q the horizontal projection of that polytope (symmetric, so the minus sign changes nothing). The
point below it is on the TIN (17)-(23) and it flies d_TIN above it (24), so its height is at least
the least TIN height over R_j plus d_TIN. The TIN is linear on each triangle, so that least height
is attained at a corner of R_j clipped to one triangle: the clipping is exact (shapely), no sampling.
Everything else (no-fly zones, the minimum speed, other vehicles) is relaxed, so the floor is a
valid lower bound for every plan.
"""

from __future__ import annotations

import time

import numpy as np
import shapely

from planner.model.clock import LEG_FLOOR_PAIR_WORK_S, LEG_FLOOR_REGION_WORK_S, clock
from planner.model.data import PlannerData
from planner.model.directions import polytope_vertices

#: the reachable sets are grown by this [m] (and the polytope by this share) so that a leg flown at
#: exactly its speed limit keeps a nonempty set despite rounding; growing only weakens the floor
GROW_M = 1e-3
GROW_SHARE = 1e-9


class LegFloor:
    """Least heights [m] at the steps inside the legs of vehicle p (memoised per V_max in
    ``data.derived``, shared by every vehicle of that speed and every search of these data)."""

    def __init__(self, data: PlannerData, p: int):
        s = data.scenario
        tin = data.tin
        self.dt = s.dt_s
        self.clearance_m = s.terrain_clearance_m
        v_max = data.v_max(p)
        corners = polytope_vertices(data.speed_directions)[:, :2] * v_max * (1.0 + GROW_SHARE)
        hull = shapely.MultiPoint(corners).convex_hull
        self.q_xy = np.asarray(hull.exterior.coords)[:-1]  # Q's corners [m/s]
        lim = s.limits
        limits = shapely.box(lim.x_min_m, lim.y_min_m, lim.x_max_m, lim.y_max_m)
        xy = tin.vertices_m[:, :2]
        self.domain = limits.intersection(shapely.MultiPoint(xy).convex_hull)
        self.triangles = shapely.polygons(xy[tin.triangles])
        self.tree = shapely.STRtree(self.triangles)  # the pairs whose boxes meet, not every region x triangle
        a, b, c = (tin.vertices_m[tin.triangles[:, k]] for k in range(3))
        normal = np.cross(b - a, c - a)  # h = h_a - (n_x (x - x_a) + n_y (y - y_a)) / n_z on each triangle
        self.planes = np.column_stack([-normal[:, 0] / normal[:, 2], -normal[:, 1] / normal[:, 2],
                                       a[:, 2] + (normal[:, 0] * a[:, 0] + normal[:, 1] * a[:, 1]) / normal[:, 2]])
        self._memo = data.derived.setdefault("leg_floor", {}).setdefault(round(v_max, 9), {})

    def _reach(self, box, steps: np.ndarray):
        """Polygons of the horizontal positions within ``steps`` steps of the box ((lo, hi), 3-D)."""
        lo, hi = np.asarray(box[0], dtype=float)[:2] - GROW_M, np.asarray(box[1], dtype=float)[:2] + GROW_M
        square = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
        points = square[None, :, None, :] + (steps[:, None, None, None] * self.dt) * self.q_xy[None, None, :, :]
        return shapely.convex_hull(shapely.multipoints(points.reshape(len(steps), -1, 2)))

    def floors_m(self, box_a, box_b, tau: int) -> np.ndarray:
        """(tau - 1,) least heights [m] at steps 1 ... tau - 1 of a leg of ``tau`` steps from box_a to
        box_b; -inf where no reachable set is found (no floor), so the result is always valid."""
        key = (tuple(np.round(np.concatenate([*box_a, *box_b]), 6)), tau)
        if key in self._memo:
            return self._memo[key]
        j = np.arange(1, tau)
        out = np.full(len(j), -np.inf)
        if len(j):
            started = time.perf_counter()
            region = shapely.intersection(shapely.intersection(self._reach(box_a, j), self._reach(box_b, tau - j)),
                                          self.domain)
            # the pairs of a step's region and a triangle whose bounding boxes meet: the others' pieces
            # are empty (over the 12 km example's 2 778 triangles, J x T pairs took 0.17 s a leg)
            at, near = self.tree.query(region)
            pieces = shapely.intersection(region[at], self.triangles[near])
            coords, flat = shapely.get_coordinates(pieces, return_index=True)
            if len(coords):
                step, tri = at[flat], near[flat]
                plane = self.planes[tri]
                height = plane[:, 0] * coords[:, 0] + plane[:, 1] * coords[:, 1] + plane[:, 2]
                least = np.full(len(j), np.inf)
                np.minimum.at(least, step, height)
                out = np.where(np.isfinite(least), least + self.clearance_m, -np.inf)
            clock().charge(len(j) * LEG_FLOOR_REGION_WORK_S + len(at) * LEG_FLOOR_PAIR_WORK_S, "leg-floor",
                           time.perf_counter() - started, regions=len(j), pairs=len(at))
        self._memo[key] = out
        return out
