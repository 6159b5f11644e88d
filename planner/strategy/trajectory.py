"""Trajectories for a fixed timing: a linear programme over the vehicles' positions.

Given when each vehicle visits each of its waypoints and when it lands (a :class:`TimedRoute`), the
positions, velocities and acceleration slacks of every vehicle follow from a linear programme that
is a restriction of the MILP (every solution of it extends to a solution of the MILP, whose binaries
HiGHS then completes with the positions fixed):

- dynamics (1), speed polytope (2) with V_max, zero velocity once landed (6);
- the waypoint and landing cubes (25)-(30), (32)-(33) at the given steps, shrunk by a margin;
- the box (10)-(12);
- minimum speed (3)-(6): the MILP admits a velocity v exactly when max_kl xi_kl . v >= V_min / alpha
  (take the maximising direction and V between max xi . v and alpha max xi . v); the LP asks for it
  along one direction chosen from a reference velocity, xi_ref . v >= V_min / alpha (a restriction);
- terrain (17)-(24): inside a trust square around a reference position the TIN lies below the highest
  plane of the triangles that meet the square, so z >= that plane + d_TIN for each of them, with the
  position kept inside the square, implies clearance over the TIN (a restriction; where it leaves no
  room, narrower squares are tried);
- collision (13)-(16): separation along one axis and side chosen from the reference;
- no-fly zones (unions of convex sets, planner.model.constraints.nofly): outside the face of each zone that
  the reference position is farthest outside of (a restriction);
- connectivity (57) where a route asks for a link: |chi . xi| <= R_con for every direction.

The objective is the acceleration cost (7)-(9). Re-linearising around the last solution and solving
again (sequential linear programming) lowers it further; each pass is a few milliseconds.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import highspy
import numpy as np
from scipy.sparse import coo_matrix

from planner.model.clock import clock, lp_work_s
from planner.model.constraints.nofly import zone_faces
from planner.model.data import PlannerData
from planner.strategy.geometry import box_bounds, pair_r_con_m, triangle_pairs_meeting_squares
from planner.strategy.margins import LP_MARGINS, NARROW_TRUST_SQUARES_M, TIGHT_LP, TRUST_SQUARE_M, LpMargins


@dataclass(frozen=True)
class Visit:
    step: int
    centre_m: tuple[float, float, float]
    half_m: float


@dataclass
class TimedRoute:
    """One vehicle's visits (step, cube) in step order and its landing step (from then on it stays)."""

    visits: list[Visit]
    landing_step: int


@dataclass(frozen=True)
class Link:
    """At ``step`` vehicle ``a`` must be within R_con of node ``b`` (a vehicle or a base station)."""

    step: int
    a: int
    b: int


@dataclass
class Trajectories:
    positions_m: np.ndarray       # (vehicles, N + 1, 3)
    acceleration_cost: float      # J_acc of (7)
    passes: int
    history: list = field(default_factory=list)


class _Lp:
    """A sparse LP assembled block by block: lower <= A x <= upper, bounds on x, minimise c . x. Rows
    come in blocks (numpy arrays, not Python lists: an LP of the descent over a
    4-UAV plan has about 12 000 nonzeros, and assembling them one Python float at a time took 5 times
    as long as HiGHS's solve); the matrix keeps every entry given, in the order given."""

    def __init__(self):
        self.lb = np.zeros(0)
        self.ub = np.zeros(0)
        self.cost = np.zeros(0)
        self._blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # (entries per row, cols, vals)
        self._lower: list[np.ndarray] = []
        self._upper: list[np.ndarray] = []
        self.n_rows = 0

    def variables(self, shape, lb=-np.inf, ub=np.inf, cost=0.0) -> np.ndarray:
        n = int(np.prod(shape))
        start = len(self.lb)
        self.lb = np.concatenate([self.lb, np.broadcast_to(lb, (n,)).astype(float)])
        self.ub = np.concatenate([self.ub, np.broadcast_to(ub, (n,)).astype(float)])
        self.cost = np.concatenate([self.cost, np.broadcast_to(cost, (n,)).astype(float)])
        return np.arange(start, start + n).reshape(shape)

    def rows(self, cols, vals, lower=-np.inf, upper=np.inf) -> None:
        """R rows at once: ``cols`` (R, K) column indices, ``vals`` their coefficients (broadcast to
        (R, K)), ``lower`` and ``upper`` (broadcast to (R,))."""
        cols = np.asarray(cols, dtype=np.int64)
        if cols.ndim != 2 or len(cols) == 0:
            return
        vals = np.broadcast_to(np.asarray(vals, dtype=float), cols.shape)
        self.ragged_rows(np.full(len(cols), cols.shape[1]), cols.ravel(), vals.ravel(), lower, upper)

    def ragged_rows(self, lengths, cols, vals, lower=-np.inf, upper=np.inf) -> None:
        """Rows of ``lengths`` entries each: ``cols`` and ``vals`` flat, row after row."""
        r = len(lengths)
        if r == 0:
            return
        self._blocks.append((np.asarray(lengths, dtype=np.int64), np.asarray(cols, dtype=np.int64),
                             np.asarray(vals, dtype=float)))
        self._lower.append(np.broadcast_to(np.asarray(lower, dtype=float), (r,)))
        self._upper.append(np.broadcast_to(np.asarray(upper, dtype=float), (r,)))
        self.n_rows += r

    def row(self, cols, vals, lower=-np.inf, upper=np.inf) -> None:
        self.rows(np.asarray(cols, dtype=np.int64).reshape(1, -1), np.asarray(vals, dtype=float).reshape(1, -1),
                  lower, upper)

    def bounds(self, cols, lb=None, ub=None) -> None:
        """Tighten the bounds of ``cols`` (any shape) to at least ``lb`` and at most ``ub`` (broadcast)."""
        cols = np.asarray(cols, dtype=np.int64)
        if lb is not None:
            np.maximum.at(self.lb, cols.ravel(), np.broadcast_to(np.asarray(lb, dtype=float), cols.shape).ravel())
        if ub is not None:
            np.minimum.at(self.ub, cols.ravel(), np.broadcast_to(np.asarray(ub, dtype=float), cols.shape).ravel())

    def matrix(self):
        """The constraint matrix (CSC) and the rows' lower and upper limits."""
        n, m = len(self.lb), self.n_rows
        if not self._blocks:
            return coo_matrix((m, n)).tocsc(), np.zeros(0), np.zeros(0)
        lengths = np.concatenate([n for n, _, _ in self._blocks])
        rows = np.repeat(np.arange(m), lengths)
        cols = np.concatenate([c for _, c, _ in self._blocks])
        vals = np.concatenate([v for _, _, v in self._blocks])
        a = coo_matrix((vals, (rows, cols)), shape=(m, n)).tocsc()
        return a, np.concatenate(self._lower), np.concatenate(self._upper)

    def solve(self) -> np.ndarray | None:
        lp = highspy.HighsLp()
        a, lower, upper = self.matrix()
        lp.num_col_, lp.num_row_ = len(self.lb), self.n_rows
        lp.col_cost_ = np.array(self.cost)
        lp.col_lower_ = np.array(self.lb)
        lp.col_upper_ = np.array(self.ub)
        lp.row_lower_ = np.array(lower)
        lp.row_upper_ = np.array(upper)
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_ = a.indptr
        lp.a_matrix_.index_ = a.indices
        lp.a_matrix_.value_ = a.data
        h = highspy.Highs()
        h.silent()
        h.passModel(lp)
        wall = time.perf_counter()
        h.run()
        iterations = h.getInfo().simplex_iteration_count
        clock().charge(lp_work_s(a.nnz, iterations), "lp", time.perf_counter() - wall,  # deterministic mode's work
                       nonzero_iterations=a.nnz * max(iterations, 0), nonzeros=a.nnz)
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            return None
        return np.array(h.getSolution().col_value)


def _chi_dot_base(data: PlannerData, b: int) -> np.ndarray:
    """chi_k . position of base b for each direction of (57) [m] (made once per ``data`` and base)."""
    key = ("chi_dot_base", b)
    if key not in data.derived:
        base = data.base_position(b)
        data.derived[key] = np.array([float(c @ base) for c in data.con_directions])
    return data.derived[key]


def _triangle_planes(data: PlannerData) -> tuple[np.ndarray, np.ndarray, tuple]:
    """Per triangle of the TIN: plane coefficients (a, b, c) with h = a x + b y + c, the corners' xy
    (T, 3, 2) and their boxes ((T, 2) lower and upper corners); made once per ``data``."""
    if "triangle_planes" not in data.derived:
        tin = data.tin
        v = tin.vertices_m[tin.triangles]  # (T, 3, 3)
        ones = np.ones((len(v), 3, 1))
        coef = np.linalg.solve(np.concatenate([v[:, :, :2], ones], axis=2), v[:, :, 2:])[:, :, 0]
        corners = v[:, :, :2]
        data.derived["triangle_planes"] = coef, corners, (corners.min(axis=1), corners.max(axis=1))
    return data.derived["triangle_planes"]


def plan_trajectories(data: PlannerData, routes: list[TimedRoute], reference_m: np.ndarray, links: list[Link] = (),
                      trust_m: float = TRUST_SQUARE_M, passes: int = 4, tolerance: float = 0.05,
                      margins: LpMargins = LP_MARGINS) -> Trajectories | None:
    """Positions for ``routes`` near ``reference_m`` (vehicles, N + 1, 3), or None when the LP is
    infeasible over the trust square ``trust_m`` and over each of NARROW_TRUST_SQUARES_M below it (the
    first that is feasible serves every pass). Re-linearised ``passes`` times at most, until J_acc falls
    by less than ``tolerance``. ``margins``: how far inside the MILP's limits the LP keeps (the default
    ones, where even the narrowest square leaves them no room, give way to TIGHT_LP's tenth)."""
    reference = np.array(reference_m, dtype=float)
    best = None
    history = []
    squares = [trust_m, *(t for t in NARROW_TRUST_SQUARES_M if t < trust_m)]
    for k in range(passes):
        out = _solve_once(data, routes, reference, links, squares[0], margins=margins)
        while out is None and k == 0 and len(squares) > 1:
            squares.pop(0)
            out = _solve_once(data, routes, reference, links, squares[0], margins=margins)
        if out is None and k == 0 and margins == LP_MARGINS:  # no room for the margins: a tenth of them
            margins = TIGHT_LP
            out = _solve_once(data, routes, reference, links, squares[0], margins=margins)
        if out is None:
            break
        positions, cost = out
        history.append(cost)
        improved = best is None or cost < best.acceleration_cost - tolerance
        if best is None or cost < best.acceleration_cost:
            best = Trajectories(positions, cost, k + 1, history)
        if not improved:
            break
        reference = positions
    if best is not None:
        best.history = history
    return best


def _solve_once(data, routes, reference, links, trust_m, skip=(), margins: LpMargins = LP_MARGINS):
    s = data.scenario
    N, dt = data.n, s.dt_s
    P = list(data.vehicles)
    xi = data.speed_directions
    box_lo, box_hi = box_bounds(data)
    planes, corners, boxes = _triangle_planes(data)
    clearance = s.terrain_clearance_m + margins.terrain_m

    lp = _Lp()
    x = {p: lp.variables((N + 1, 3)) for p in P}
    v = {p: lp.variables((N, 3), lb=-data.v_max(p), ub=data.v_max(p)) for p in P}
    w = {p: lp.variables((N - 1, 3), lb=0.0, cost=np.tile(s.vehicles[p].acceleration_weights, N - 1)) for p in P}
    for p in P:
        land = routes[p].landing_step
        start = np.array(s.vehicles[p].initial_position_m, dtype=float)
        vmax = data.v_max(p) * (1 - margins.speed)
        vmin = data.v_min(p) / s.alpha_vel * (1 + margins.speed)
        xp, vp, wp = x[p], v[p], w[p]
        lp.bounds(xp[0], start, start)
        lp.bounds(xp[1:], box_lo, box_hi)
        # per step: (1) in each axis, then while flying (2) in each direction and (3)-(6) along the
        # reference's direction (the one xi . v_ref is largest on); landed: (6) gives V = 0
        flying = np.arange(N) < land
        lp.bounds(vp[~flying], 0.0, 0.0)
        K = len(xi)
        cols = np.empty((N, 3 + K + 1, 3), dtype=np.int64)
        vals = np.empty((N, 3 + K + 1, 3))
        cols[:, :3] = np.stack([xp[1:], xp[:-1], vp], axis=2)
        vals[:, :3] = [1.0, -1.0, -dt]
        cols[:, 3:] = vp[:, None, :]
        vals[:, 3:3 + K] = xi
        ref_v = (reference[p, 1:] - reference[p, :-1]) / dt
        vals[:, 3 + K] = xi[[int(np.argmax(xi @ r)) for r in ref_v]]
        lower = np.full((N, 3 + K + 1), -np.inf)
        upper = np.full((N, 3 + K + 1), np.inf)
        lower[:, :3] = upper[:, :3] = 0.0
        upper[:, 3:3 + K] = vmax
        lower[:, 3 + K] = vmin
        keep = np.ones((N, 3 + K + 1), dtype=bool)
        keep[:, 3:] = flying[:, None]
        keep[:, 3 + K] &= vmin > 0 and "speed" not in skip
        lp.rows(cols[keep], vals[keep], lower[keep], upper[keep])
        # (8)-(9): w >= |v_{i+1} - v_i| in each axis, two rows each
        both = np.repeat(np.stack([wp, vp[1:], vp[:-1]], axis=2)[:, :, None, :], 2, axis=2)  # (N - 1, 3, 2, 3)
        lp.rows(both.reshape(-1, 3), np.broadcast_to([[1.0, -1.0, 1.0], [1.0, 1.0, -1.0]], both.shape).reshape(-1, 3),
                lower=0.0)
        for visit in routes[p].visits:  # (25)-(30)
            c = np.asarray(visit.centre_m, dtype=float)
            half = visit.half_m - margins.cube_m
            lp.bounds(xp[visit.step], c - half, c + half)
        landing = np.asarray(s.landing_m, dtype=float)
        half = s.waypoint_tolerance_m - margins.cube_m
        lp.bounds(xp[land], landing - half, landing + half)
        los = np.maximum(reference[p, 1:, :2] - trust_m, box_lo[:2])  # the trust squares of steps 1..N
        his = np.minimum(reference[p, 1:, :2] + trust_m, box_hi[:2])
        lp.bounds(xp[1:, :2], los, his)
        if "terrain" not in skip:  # (17)-(24) inside the trust square: above each triangle meeting it
            step, tri = triangle_pairs_meeting_squares(corners, los, his, boxes)
            at = xp[step + 1]
            lp.rows(np.stack([at[:, 2], at[:, 0], at[:, 1]], axis=1),
                    np.stack([np.ones(len(tri)), -planes[tri, 0], -planes[tri, 1]], axis=1),
                    lower=planes[tri, 2] + clearance)
    for zone in s.no_fly_zones if "nofly" not in skip else []:  # outside a face of each zone, from the reference
        faces = zone_faces(zone)
        for p in P:
            for i in range(1, N + 1):
                a, b = max(faces, key=lambda f: float(f[0] @ reference[p, i]) - f[1])
                cols = [x[p][i, d] for d in range(3) if a[d] != 0]
                lp.row(cols, [a[d] for d in range(3) if a[d] != 0], lower=b + margins.nofly_m)
    dist = np.asarray(s.safety_distance_m, dtype=float) + margins.separation_m
    pairs = [] if "collision" in skip else [(p, q) for p in P for q in P if q > p]
    for p, q in pairs:  # (13)-(16) while both fly
        steps = np.arange(1, min(routes[p].landing_step, routes[q].landing_step))
        diff = reference[p, steps] - reference[q, steps]
        d = np.argmax(np.abs(diff) - dist, axis=1)
        sign = np.where(diff[np.arange(len(steps)), d] >= 0, 1.0, -1.0)
        lp.rows(np.stack([x[p][steps, d], x[q][steps, d]], axis=1), np.stack([sign, -sign], axis=1),
                lower=dist[d])
    if links:
        chi = data.con_directions
        k, d = np.nonzero(chi)  # each direction's nonzero axes, direction after direction
        per_row = np.count_nonzero(chi, axis=1)
        for link in links:  # (57): |chi_k . (a - b)| <= R_con in each direction k
            if data.is_vehicle(link.b):
                r = pair_r_con_m(data, link.a, link.b, link.step)
                ends = np.stack([x[link.a][link.step, d], x[link.b][link.step, d]], axis=1)
                lp.ragged_rows(2 * per_row, ends.ravel(), np.stack([chi[k, d], -chi[k, d]], axis=1).ravel(),
                               upper=r - margins.range_m)
            else:
                r = data.r_con_m[link.a, link.b, link.step]
                lp.ragged_rows(per_row, x[link.a][link.step, d], chi[k, d],
                               upper=r - margins.range_m + _chi_dot_base(data, link.b))
                name = s.node_names[link.b]
                here = reference[link.a, link.step]
                for shadow in (z for z in data.link_shadows if z.base == name and z.contains(here, trust_m)):
                    # the link's end outside the shadow's face farthest from the reference (as no-fly zones)
                    a, b = max(shadow.faces(), key=lambda f: float(f[0] @ here) - f[1])
                    cols = [x[link.a][link.step, d] for d in range(3) if a[d] != 0]
                    lp.row(cols, [a[d] for d in range(3) if a[d] != 0], lower=b + margins.nofly_m)
    sol = lp.solve()
    if sol is None:
        return None
    positions = np.stack([sol[x[p]] for p in P])
    cost = float(sum(np.dot(sol[w[p]].ravel(), np.tile(s.vehicles[p].acceleration_weights, N - 1)) for p in P))
    return positions, cost
