"""Everything the MILP needs besides the scenario: TIN, R_con, index sets, bounds and big-M values.

Big-M values are computed from variable bounds (Remark 1 in [GJ]), never literals: each has a
named function here, and the bounds are the box (10)-(12), tightened per vehicle and step by the
reachable sets when ``FormulationOptions.reachable_bounds`` is on.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from planner.model.directions import polytope_factor, unit_directions
from planner.model.terrain_sets import ENCODINGS, morton_order, ordered_boxes, triangle_set, triangles_meeting
from planner.scenario.schema import Scenario, free_space_range_m
from terrain.tin import Tin


@dataclass(frozen=True)
class FormulationOptions:
    """Named, switchable choices of the formulation (each exact, or stricter than the paper's).

    reachable_bounds : bound each position by what the vehicle can reach from its start and still
        reach the landing cube by the horizon (|v_d| <= V_max per axis)
    fix_unreachable_visits : fix waypoint binaries to 0 where the cube is out of reach at that step
    inscribed_speed : scale V_max by 1 / (polytope factor) so the true speed never exceeds V_max
    mission_bound_cut : eta >= the least mission of a relaxation (planner.bounds.mission): speed (2)
        between the waypoint cubes, every assignment and interleaving, landings t_separation apart; a
        valid inequality. On the paper's scenarios it lifts the bound from ~20 steps to 25
    travel_time_cuts : valid inequalities from the speed limit between waypoints, from the start and to
        the landing site (planner.model.constraints.cuts). Off by default: they weakened HiGHS's bound
        on paper-s0 (docs/results.md)
    turn_bound_cut : J_acc >= what the turns of every plan cost, for missions as short as the least
        eta (planner.bounds.turns; planner.model.constraints.acceleration.add_turn_bound): a valid
        inequality. Without it HiGHS's bound on J_acc stays near 0
    terrain_encoding : the choice of one TIN triangle (22) per vehicle and step: "log" (ceil(log2 T)
        binaries, planner.model.terrain_sets) or "one-hot" (the paper's, one binary per triangle); the
        same feasible plans and LP relaxation
    terrain_local_triangles : per vehicle and step only the triangles that meet its position bounds'
        rectangle (planner.model.terrain_sets); the same feasible positions
    late_message_class : the messages whose t_delay window reaches the horizon's end share one class
        of variables (planner.model.constraints.dataflow); the same feasible plans
    prune_by_bounds : a pair of vehicles whose position bounds keep them apart at a step gets no
        collision binaries or rows (13)-(16) there, and a link (57) the bounds put out of reach is
        fixed off, without rows; the same feasible plans. On in corridors (planner.strategy.corridor),
        whose narrow bounds keep most pairs apart; off elsewhere, where it would change the model HiGHS
        searches (and so the examples' plans) for little gain
    """

    reachable_bounds: bool = True
    fix_unreachable_visits: bool = True
    inscribed_speed: bool = False
    mission_bound_cut: bool = True
    travel_time_cuts: bool = False
    turn_bound_cut: bool = True
    terrain_encoding: str = "log"
    terrain_local_triangles: bool = True
    late_message_class: bool = True
    prune_by_bounds: bool = False


def r_con_cap_m(scenario: Scenario) -> float | None:
    """The largest R_con whose polytope (57), corners included, stays within the distance at which free
    space alone meets L_max [m] (a link the model allows would otherwise exceed L_max with no terrain in
    the way); None where ``communication.paper_polytope`` asks for R_con as given, or without
    communication."""
    c = scenario.communication
    if c is None or c.paper_polytope:
        return None
    return free_space_range_m(c.l_max_db, scenario.radio.f_mhz) / polytope_factor(unit_directions(c.d_con))


def initial_r_con_m(scenario: Scenario) -> np.ndarray:
    """R_con at the start of the radio loop, (nodes, nodes, N + 1) [m]: ``r_con_initial_m`` for every
    pair and step, within :func:`r_con_cap_m`."""
    n_nodes = len(scenario.node_names)
    radius = scenario.communication.r_con_initial_m
    cap = r_con_cap_m(scenario)
    return np.full((n_nodes, n_nodes, scenario.n_steps + 1), radius if cap is None else min(radius, cap))


@dataclass(frozen=True)
class Waypoint:
    index: int
    task: int
    order: int
    position_m: tuple[float, float, float]


@dataclass
class PlannerData:
    """Scenario, TIN and R_con, with the derived index sets and bounds."""

    scenario: Scenario
    tin: Tin
    r_con_m: np.ndarray | None = None  # (nodes, nodes, N + 1) [m]
    #: regions whose links to a base cannot carry data (planner.model.link_shadows), found by the loop
    link_shadows: tuple = ()
    options: FormulationOptions = field(default_factory=FormulationOptions)
    #: a corridor around a plan, (vehicles, N + 1, 3, 2) lower and upper position limits [m] that the
    #: position bounds are intersected with (planner.strategy.corridor): the corridor's model holds a
    #: subset of the plans, so each of its plans is a plan of the scenario; None: no corridor
    corridor_m: np.ndarray | None = field(default=None, repr=False, compare=False)
    #: results other modules derive from these data once (the mission bound's ranking, leg lengths);
    #: kept here so that this module imports none of them
    derived: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        s = self.scenario
        n_nodes = len(s.node_names)
        if s.communication is not None:
            if self.r_con_m is None:
                self.r_con_m = initial_r_con_m(s)
            expected = (n_nodes, n_nodes, self.n + 1)
            if self.r_con_m.shape != expected:
                raise ValueError(f"r_con_m has shape {self.r_con_m.shape}, expected {expected} (nodes, nodes, N + 1)")
        xy = self.tin.vertices_m[:, :2]
        lim = s.limits
        if (xy[:, 0].min() > lim.x_min_m + 1e-6 or xy[:, 0].max() < lim.x_max_m - 1e-6
                or xy[:, 1].min() > lim.y_min_m + 1e-6 or xy[:, 1].max() < lim.y_max_m - 1e-6):
            raise ValueError("the TIN does not cover the scenario's box (10)-(11): build it over the box")

    # --- index sets -------------------------------------------------------------------------
    @property
    def n(self) -> int:
        return self.scenario.n_steps

    @property
    def vehicles(self) -> range:
        return range(len(self.scenario.vehicles))

    @property
    def nodes(self) -> range:
        return range(len(self.scenario.node_names))

    @property
    def bases(self) -> range:
        return range(len(self.scenario.vehicles), len(self.scenario.node_names))

    def is_vehicle(self, k: int) -> bool:
        return k < len(self.scenario.vehicles)

    @cached_property
    def waypoints(self) -> list[Waypoint]:
        out = []
        for t, task in enumerate(self.scenario.tasks):
            for o, wp in enumerate(task.waypoints_m):
                out.append(Waypoint(len(out), t, o, tuple(wp)))
        return out

    def task_waypoints(self, t: int) -> list[Waypoint]:
        return [w for w in self.waypoints if w.task == t]

    @cached_property
    def speed_directions(self) -> np.ndarray:
        return unit_directions(self.scenario.d_vel)

    @cached_property
    def con_directions(self) -> np.ndarray:
        return unit_directions(self.scenario.communication.d_con)

    @cached_property
    def con_factor(self) -> float:
        """How much longer than R_con a link (57)'s polytope allows, at its corners."""
        return polytope_factor(self.con_directions)

    @cached_property
    def speed_factor(self) -> float:
        """How much faster than V_max the polytope (2) lets a vehicle fly."""
        return polytope_factor(self.speed_directions)

    def v_max(self, p: int) -> float:
        v = self.scenario.vehicles[p].v_max_mps
        return v / self.speed_factor if self.options.inscribed_speed else v

    def v_min(self, p: int) -> float:
        return self.scenario.vehicles[p].v_min_mps

    def base_position(self, k: int) -> np.ndarray:
        return np.array(self.scenario.base_stations[k - len(self.scenario.vehicles)].position_m)

    # --- bounds -----------------------------------------------------------------------------
    @cached_property
    def position_bounds(self) -> np.ndarray:
        """(vehicles, N + 1, 3, 2) lower and upper bounds of each position [m], within the corridor
        where there is one."""
        s = self.scenario
        lim = s.limits
        box_lo = np.array([lim.x_min_m, lim.y_min_m, lim.z_min_m])
        box_hi = np.array([lim.x_max_m, lim.y_max_m, lim.z_max_m])
        out = np.empty((len(self.vehicles), self.n + 1, 3, 2))
        landing = np.array(s.landing_m)
        for p in self.vehicles:
            start = np.array(s.vehicles[p].initial_position_m)
            for i in range(self.n + 1):
                lo, hi = box_lo.copy(), box_hi.copy()
                if self.options.reachable_bounds:
                    reach = i * s.dt_s * self.v_max(p)
                    back = (self.n - i) * s.dt_s * self.v_max(p) + s.waypoint_tolerance_m
                    lo = np.maximum.reduce([lo, start - reach, landing - back])
                    hi = np.minimum.reduce([hi, start + reach, landing + back])
                out[p, i, :, 0], out[p, i, :, 1] = lo, hi
            out[p, 0, :, 0] = out[p, 0, :, 1] = start
        if self.corridor_m is not None:
            lo = np.maximum(out[..., 0], self.corridor_m[..., 0])
            hi = np.minimum(out[..., 1], self.corridor_m[..., 1])
            if np.any(lo > hi + 1e-9):
                p, i, d = np.argwhere(lo > hi + 1e-9)[0]
                raise ValueError(f"the corridor leaves no position for vehicle {p} at step {i} (axis {d})")
            out[..., 0], out[..., 1] = lo, np.maximum(hi, lo)
        return out

    @cached_property
    def terrain_sets(self) -> dict:
        """(vehicle, step) -> planner.model.terrain_sets.TriangleSet for (17)-(24), steps 1..N."""
        if self.options.terrain_encoding not in ENCODINGS:
            raise ValueError(f"terrain_encoding {self.options.terrain_encoding!r} is not one of {ENCODINGS}")
        order = morton_order(self.tin)
        boxes = ordered_boxes(self.tin, order)
        out = {}
        for p in self.vehicles:
            for i in range(1, self.n + 1):
                b = self.position_bounds[p, i]
                tris = (triangles_meeting(self.tin, order, b[0, 0], b[0, 1], b[1, 0], b[1, 1], boxes)
                        if self.options.terrain_local_triangles else order)
                out[p, i] = triangle_set(self.tin, tris, self.options.terrain_encoding)
        return out

    def visit_possible(self, p: int, i: int, position) -> bool:
        """Whether vehicle p can be in the cube around ``position`` at step i (bounds)."""
        b = self.position_bounds[p, i]
        d = self.scenario.waypoint_tolerance_m
        return bool(np.all(b[:, 0] <= np.asarray(position) + d) and np.all(b[:, 1] >= np.asarray(position) - d))

    # --- big-M values (Remark 1) ---------------------------------------------------------------
    def bigm_velocity(self, p: int) -> float:
        """(3): V - alpha v.xi <= V_max + alpha V_max, since |v . xi| <= V <= V_max by (2)."""
        return (1.0 + self.scenario.alpha_vel) * self.v_max(p)

    def bigm_waypoint(self, p: int, i: int, position) -> np.ndarray:
        """(25)-(30): the largest violation of each cube face over the bounds of p at step i, (3, 2)
        for (axis, upper face / lower face)."""
        b = self.position_bounds[p, i]
        d = self.scenario.waypoint_tolerance_m
        pos = np.asarray(position)
        upper = np.maximum(b[:, 1] - pos - d, 0.0)
        lower = np.maximum(pos - b[:, 0] - d, 0.0)
        return np.stack([upper, lower], axis=1)

    def bigm_collision(self, p: int, q: int, i: int) -> np.ndarray:
        """(13)-(15): (3, 2) for (axis, lower side / upper side) of x_p - x_q."""
        bp, bq = self.position_bounds[p, i], self.position_bounds[q, i]
        dist = np.asarray(self.scenario.safety_distance_m)
        lo = bp[:, 0] - bq[:, 1]
        hi = bp[:, 1] - bq[:, 0]
        return np.stack([np.maximum(dist - lo, 0.0), np.maximum(hi + dist, 0.0)], axis=1)

    def bigm_finish(self) -> float:
        """(36): theta_finish <= N."""
        return float(self.n)

    def bigm_landing_order(self) -> float:
        """(40) with a free order: theta_p - theta_q >= 1 - N."""
        return float(self.n - 1 + self.scenario.t_separation_steps)

    def bigm_connectivity(self, p: int, q: int, i: int, xi: np.ndarray) -> float:
        """(57): the largest chi_pqi . xi over the bounds, minus R_con (0 if never binding)."""
        lo, hi = self._link_box(p, q, i)
        top = float(np.sum(np.where(xi >= 0, xi * hi, xi * lo)))
        return max(top - float(self.r_con_m[p, q, i]), 0.0)

    def _link_box(self, p: int, q: int, i: int) -> tuple[np.ndarray, np.ndarray]:
        """The (lower, upper) corners of chi_pqi = x_p - x_q over the bounds at step i [m]."""
        bp = self.position_bounds[p, i]
        if self.is_vehicle(q):
            bq = self.position_bounds[q, i]
        else:
            pos = self.base_position(q)
            bq = np.stack([pos, pos], axis=1)
        return bp[:, 0] - bq[:, 1], bp[:, 1] - bq[:, 0]

    def link_reach(self, p: int, q: int, i: int) -> tuple[np.ndarray, np.ndarray]:
        """(57) for every direction xi_kl at once: (least, largest) chi_pqi . xi over the bounds [m]."""
        lo, hi = self._link_box(p, q, i)
        xi = self.con_directions
        return np.where(xi >= 0, xi * lo, xi * hi).sum(axis=1), np.where(xi >= 0, xi * hi, xi * lo).sum(axis=1)

    def link_out_of_reach(self, p: int, q: int, i: int) -> bool:
        """Whether the bounds put node q beyond R_con[p, q, i] of vehicle p in some direction of (57),
        so that no plan has the link (p, q) at step i (only with ``prune_by_bounds``; memoised)."""
        if not self.options.prune_by_bounds:
            return False
        memo = self.__dict__.setdefault("_out_of_reach", {})
        key = (p, q, i)
        if key not in memo:
            memo[key] = bool(np.any(self.link_reach(p, q, i)[0] > float(self.r_con_m[p, q, i]) + 1e-9))
        return memo[key]

    def apart(self, p: int, q: int, i: int) -> bool:
        """Whether the bounds keep vehicles p and q at least the safety distance apart on some axis at
        step i, so that (13)-(16) hold for every position they allow."""
        bp, bq = self.position_bounds[p, i], self.position_bounds[q, i]
        dist = np.asarray(self.scenario.safety_distance_m)
        return bool(np.any((bp[:, 0] - bq[:, 1] >= dist) | (bq[:, 0] - bp[:, 1] >= dist)))

    def bigm_message(self) -> float:
        """(51): the largest message, dt * c_sensor [Mbit]."""
        return self.scenario.dt_s * self.scenario.communication.sensing_rate_mbps
