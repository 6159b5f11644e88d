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
from planner.strategy.geometry import box_bounds, pair_r_con_m, triangles_meeting_squares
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
    """A sparse LP assembled row by row: lower <= A x <= upper, bounds on x, minimise c . x."""

    def __init__(self):
        self.lb: list[float] = []
        self.ub: list[float] = []
        self.cost: list[float] = []
        self.rows: list[int] = []
        self.cols: list[int] = []
        self.vals: list[float] = []
        self.lower: list[float] = []
        self.upper: list[float] = []

    def variables(self, shape, lb=-np.inf, ub=np.inf, cost=0.0) -> np.ndarray:
        n = int(np.prod(shape))
        start = len(self.lb)
        self.lb += list(np.broadcast_to(lb, (n,)).astype(float))
        self.ub += list(np.broadcast_to(ub, (n,)).astype(float))
        self.cost += list(np.broadcast_to(cost, (n,)).astype(float))
        return np.arange(start, start + n).reshape(shape)

    def row(self, cols, vals, lower=-np.inf, upper=np.inf) -> None:
        r = len(self.lower)
        self.rows += [r] * len(cols)
        self.cols += [int(c) for c in cols]
        self.vals += [float(v) for v in vals]
        self.lower.append(float(lower))
        self.upper.append(float(upper))

    def bound(self, col, lb=None, ub=None) -> None:
        col = int(col)
        if lb is not None:
            self.lb[col] = max(self.lb[col], float(lb))
        if ub is not None:
            self.ub[col] = min(self.ub[col], float(ub))

    def solve(self) -> np.ndarray | None:
        lp = highspy.HighsLp()
        n, m = len(self.lb), len(self.lower)
        lp.num_col_, lp.num_row_ = n, m
        lp.col_cost_ = np.array(self.cost)
        lp.col_lower_ = np.array(self.lb)
        lp.col_upper_ = np.array(self.ub)
        lp.row_lower_ = np.array(self.lower)
        lp.row_upper_ = np.array(self.upper)
        a = coo_matrix((self.vals, (self.rows, self.cols)), shape=(m, n)).tocsc()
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
        for d in range(3):
            lp.bound(x[p][0, d], start[d], start[d])
            for i in range(1, N + 1):
                lp.bound(x[p][i, d], box_lo[d], box_hi[d])
        for i in range(N):
            for d in range(3):  # (1)
                lp.row([x[p][i + 1, d], x[p][i, d], v[p][i, d]], [1.0, -1.0, -dt], 0.0, 0.0)
            if i >= land:  # landed: (6) gives V = 0
                for d in range(3):
                    lp.bound(v[p][i, d], 0.0, 0.0)
                continue
            for k in range(len(xi)):  # (2)
                lp.row(v[p][i], xi[k], upper=vmax)
            if vmin > 0 and "speed" not in skip:  # (3)-(6), along the reference's direction
                ref_v = (reference[p, i + 1] - reference[p, i]) / dt
                k = int(np.argmax(xi @ ref_v))
                lp.row(v[p][i], xi[k], lower=vmin)
        for i in range(N - 1):  # (8)-(9)
            for d in range(3):
                lp.row([w[p][i, d], v[p][i + 1, d], v[p][i, d]], [1.0, -1.0, 1.0], lower=0.0)
                lp.row([w[p][i, d], v[p][i + 1, d], v[p][i, d]], [1.0, 1.0, -1.0], lower=0.0)
        for visit in routes[p].visits:  # (25)-(30)
            c = np.asarray(visit.centre_m, dtype=float)
            half = visit.half_m - margins.cube_m
            for d in range(3):
                lp.bound(x[p][visit.step, d], c[d] - half, c[d] + half)
        landing = np.asarray(s.landing_m, dtype=float)
        half = s.waypoint_tolerance_m - margins.cube_m
        for d in range(3):
            lp.bound(x[p][land, d], landing[d] - half, landing[d] + half)
        los = np.maximum(reference[p, 1:, :2] - trust_m, box_lo[:2])  # the trust squares of steps 1..N
        his = np.minimum(reference[p, 1:, :2] + trust_m, box_hi[:2])
        under = triangles_meeting_squares(corners, los, his, boxes) if "terrain" not in skip else None
        for i in range(1, N + 1):  # (17)-(24) inside the trust square
            lo, hi = los[i - 1], his[i - 1]
            for d in range(2):
                lp.bound(x[p][i, d], lo[d], hi[d])
            for a, b, c in (planes[under[i - 1]] if under is not None else []):
                lp.row([x[p][i, 2], x[p][i, 0], x[p][i, 1]], [1.0, -a, -b], lower=c + clearance)
    for zone in s.no_fly_zones if "nofly" not in skip else []:  # outside a face of each zone, from the reference
        faces = zone_faces(zone)
        for p in P:
            for i in range(1, N + 1):
                a, b = max(faces, key=lambda f: float(f[0] @ reference[p, i]) - f[1])
                cols = [x[p][i, d] for d in range(3) if a[d] != 0]
                lp.row(cols, [a[d] for d in range(3) if a[d] != 0], lower=b + margins.nofly_m)
    dist = np.asarray(s.safety_distance_m, dtype=float) + margins.separation_m
    for p in P:  # (13)-(16) while both fly
        for q in P:
            if q <= p:
                continue
            for i in (range(1, min(routes[p].landing_step, routes[q].landing_step)) if "collision" not in skip else []):
                diff = reference[p, i] - reference[q, i]
                d = int(np.argmax(np.abs(diff) - dist))
                sign = 1.0 if diff[d] >= 0 else -1.0
                lp.row([x[p][i, d], x[q][i, d]], [sign, -sign], lower=dist[d])
    if links:
        chi = data.con_directions
        for link in links:  # (57)
            if data.is_vehicle(link.b):
                r = pair_r_con_m(data, link.a, link.b, link.step)
                cols = lambda d: [x[link.a][link.step, d], x[link.b][link.step, d]]  # noqa: E731
                for k in range(len(chi)):
                    idx = [c for d in range(3) if chi[k, d] != 0 for c in cols(d)]
                    val = [sgn * chi[k, d] for d in range(3) if chi[k, d] != 0 for sgn in (1.0, -1.0)]
                    lp.row(idx, val, upper=r - margins.range_m)
            else:
                r = data.r_con_m[link.a, link.b, link.step]
                base = data.base_position(link.b)
                for k in range(len(chi)):
                    idx = [x[link.a][link.step, d] for d in range(3) if chi[k, d] != 0]
                    val = [chi[k, d] for d in range(3) if chi[k, d] != 0]
                    lp.row(idx, val, upper=r - margins.range_m + float(chi[k] @ base))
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
