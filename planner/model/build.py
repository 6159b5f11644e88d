"""Build the MILP of Section 3 in [GJ] as a Pyomo model, group by group in a fixed, listed order."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import pyomo.environ as pyo

from planner.bounds.mission import bounds_hold, mission_lower_bound
from planner.model.constraints.acceleration import acceleration_cost, add_acceleration, add_turn_bound
from planner.model.constraints.box import add_box
from planner.model.constraints.collision import add_collision
from planner.model.constraints.connectivity import add_connectivity
from planner.model.constraints.cuts import add_travel_time_cuts
from planner.model.constraints.dataflow import add_dataflow
from planner.model.constraints.nofly import add_nofly
from planner.model.constraints.sensing import add_sensing
from planner.model.constraints.shadows import add_link_shadows
from planner.model.constraints.tasks import add_tasks
from planner.model.constraints.terrain import add_terrain
from planner.model.constraints.vehicle import add_speed_limits, add_vehicle
from planner.model.clock import build_work_s, clock
from planner.model.data import PlannerData
from planner.model.highs import HighsSession
from planner.scenario.clearance import check_clearance
from planner.scenario.schema import ScenarioError

#: the groups in build order; (name, function, needs communication)
GROUPS = (
    ("box", add_box, False),                   # (10)-(12), checked bounds
    ("vehicle", add_vehicle, False),           # (1)-(5)
    ("acceleration", add_acceleration, False), # (7)-(9)
    ("tasks", add_tasks, False),               # (25)-(42)
    ("cuts", add_travel_time_cuts, False),     # valid travel-time inequalities (an option)
    ("turns", add_turn_bound, False),          # J_acc >= the turns' bound (an option, planner.bounds.turns)
    ("speed", add_speed_limits, False),        # (6)
    ("collision", add_collision, False),       # (13)-(16)
    ("terrain", add_terrain, False),           # (17)-(24)
    ("nofly", add_nofly, False),               # unions of convex sets
    ("sensing", add_sensing, True),            # (43)-(45)
    ("connectivity", add_connectivity, True),  # (57)
    ("shadows", add_link_shadows, True),       # (57) kept out of the link shadows the loop found
    ("dataflow", add_dataflow, True),          # (46)-(56)
)


@dataclass
class BuiltModel:
    model: pyo.ConcreteModel
    data: PlannerData
    build_s: float
    groups: tuple[str, ...]
    _session: HighsSession | None = field(default=None, repr=False)

    def size(self) -> dict:
        return model_size(self.model)

    def session(self) -> HighsSession:
        """The model translated into HiGHS once, for solving it again and again (planner.model.highs)."""
        if self._session is None:
            self._session = HighsSession(self.model)
        return self._session


def objective_expression(m, data):
    """J = J_acc + gamma_finish eta, eqs. (58)-(60) (with (7) and (39))."""
    return acceleration_cost(m, data) + data.scenario.gamma_finish * m.tasks__eta


def check_horizon(data: PlannerData) -> None:
    """A horizon shorter than the least mission of the relaxation (planner.bounds.mission) is bad
    input, not a solve: it raises ScenarioError naming horizon_s (only with mission_bound_cut)."""
    if not data.options.mission_bound_cut or not bounds_hold(data):
        return
    bound = mission_lower_bound(data)
    if bound.eta_steps > data.n:
        s = data.scenario
        names = "; ".join(f"{s.vehicles[p].name}: " + (", ".join(s.tasks[t].name for t in tasks) or "no task")
                          for p, tasks in enumerate(bound.assignment))
        raise ScenarioError(f"horizon {s.horizon_s:g} s ({data.n} steps) is too short for the tasks: at V_max the "
                            f"least mission is {bound.eta_steps} steps ({bound.eta_steps * s.dt_s:g} s), "
                            f"with {names}", field="horizon_s", value=s.horizon_s)


def estimated_binaries(data: PlannerData) -> int:
    """An upper bound on the model's binaries, from the index sets alone (before any is fixed): per
    step the speed directions (3), visits (25)-(30), landing (32), the TIN triangle's choice (22), collision sides
    (13)-(15), no-fly faces and link shadows' faces, sensing (44) and links (57); per vehicle its tasks (41)."""
    s = data.scenario
    P, W = len(s.vehicles), len(data.waypoints)
    faces = sum(len(z.polygon_m) + 2 for z in (*s.no_fly_zones, *data.link_shadows))
    per_step = P * (W + 1 + faces) + 3 * P * (P - 1)
    if any(v.v_min_mps > 0 for v in s.vehicles):
        per_step += P * len(data.speed_directions)
    if s.communication is not None:
        per_step += P + P * (len(s.node_names) - 1)
    T = data.tin.n_triangles
    per_step += P * (T if data.options.terrain_encoding == "one-hot" else max(1, T - 1).bit_length())
    return data.n * per_step + P * len(s.tasks) + P * (P - 1) // 2


def terrain_binaries(data: PlannerData) -> int:
    """The binaries of the triangle choice (22), over every vehicle and step (planner.model.terrain_sets:
    at most ceil(log2 T) per vehicle and step, as :func:`estimated_binaries` counts them)."""
    one_hot = data.options.terrain_encoding == "one-hot"
    return sum(len(t.triangles) if one_hot else t.n_bits for t in data.terrain_sets.values())


def check_size(data: PlannerData) -> None:
    """A model larger than ``solver.max_binaries`` is refused before it is built (ScenarioError
    naming horizon_s and the estimate)."""
    s = data.scenario
    estimate = estimated_binaries(data)
    if estimate > s.solver.max_binaries:
        raise ScenarioError(f"the model would have about {estimate:,} binaries ({data.n:,} steps of dt_s {s.dt_s:g} s, "
                            f"{len(s.vehicles)} UAVs, {len(data.waypoints)} waypoints, {data.tin.n_triangles} TIN "
                            f"triangles), more than solver.max_binaries {s.solver.max_binaries:,}: shorten the horizon, "
                            f"lengthen dt_s, or raise solver.max_binaries to build it anyway",
                            field="horizon_s", value=s.horizon_s)


def model_groups(data: PlannerData) -> tuple[str, ...]:
    """The groups :func:`build_model` adds for ``data`` (none left out), in build order."""
    communication = data.scenario.communication is not None
    names = [name for name, _, needs_comm in GROUPS if communication or not needs_comm]
    return tuple(n for n in names if (n != "cuts" or data.options.travel_time_cuts)
                 and (n != "turns" or data.options.turn_bound_cut))


def check_buildable(data: PlannerData, terrain: bool = True) -> None:
    """The checks :func:`build_model` makes before it builds (size, horizon and, with ``terrain``, the
    clearance of every start, waypoint and landing): ScenarioError where one fails."""
    check_size(data)
    check_horizon(data)
    if terrain:
        check_clearance(data)


def build_model(data: PlannerData, skip_groups: tuple[str, ...] = ()) -> BuiltModel:
    """The full model for ``data``; ``skip_groups`` leaves groups out (for diagnosis only). Raises
    ScenarioError where the model would be too large (:func:`check_size`), the horizon cannot hold
    the tasks (:func:`check_horizon`) or a start, waypoint or landing site cannot clear the terrain
    (planner.scenario.clearance)."""
    check_buildable(data, terrain="terrain" not in skip_groups)
    t0 = time.perf_counter()
    m = pyo.ConcreteModel(name=data.scenario.name)
    communication = data.scenario.communication is not None
    built = []
    for name, add, needs_comm in GROUPS:
        if needs_comm and not communication:
            continue
        if name in skip_groups or (name == "cuts" and not data.options.travel_time_cuts):
            continue
        if name == "turns" and (not data.options.turn_bound_cut or "tasks" not in built):
            continue
        add(m, data)
        built.append(name)
    m.objective = pyo.Objective(expr=objective_expression(m, data), sense=pyo.minimize)
    build_s = time.perf_counter() - t0
    if clock().deterministic:  # the build is work too (planner.model.clock), counted by the model's size
        components = sum(1 for _ in m.component_data_objects(pyo.Var)) + \
            sum(1 for _ in m.component_data_objects(pyo.Constraint, active=True))
        clock().charge(build_work_s(components), "build", build_s, components=components)
    return BuiltModel(model=m, data=data, build_s=build_s, groups=tuple(built))


def model_size(m) -> dict:
    """Counts of binaries, continuous variables and constraints (fixed variables excluded)."""
    binaries = continuous = 0
    for v in m.component_data_objects(pyo.Var, active=True):
        if v.fixed:
            continue
        if v.is_binary() or v.is_integer():
            binaries += 1
        else:
            continuous += 1
    constraints = sum(1 for _ in m.component_data_objects(pyo.Constraint, active=True))
    return {"binaries": binaries, "continuous": continuous, "constraints": constraints}
