"""An independent plan checker: it reads only the scenario, the terrain, R_con and the plan's tables
(never the Pyomo model) and checks every constraint group numerically.

Each violation is a row of the returned table: ``group`` (the constraint group, as in the model's
component names), ``check``, ``subject`` (vehicle, node, task or message), ``step``, ``value``,
``limit`` and ``detail``. An empty table means the plan satisfies the model.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pandas as pd

from planner.model.directions import unit_directions
from planner.model.solution import vehicle_positions
from planner.scenario.schema import Scenario

COLUMNS = ["group", "check", "subject", "step", "value", "limit", "detail"]


class _Report:
    def __init__(self):
        self.rows = []

    def add(self, group, check, subject, step, value, limit, detail):
        self.rows.append(dict(group=group, check=check, subject=str(subject), step=None if step is None else int(step),
                              value=float(value), limit=float(limit), detail=detail))

    def frame(self) -> pd.DataFrame:
        return pd.DataFrame(self.rows, columns=COLUMNS)


def _positions(plan, scenario) -> dict[str, np.ndarray]:
    return vehicle_positions(plan.trajectory, [v.name for v in scenario.vehicles])


def verify_plan(scenario: Scenario, plan, tin=None, grid=None, r_con_m=None, *, tol_m: float = 1e-3,
                tol_rate: float = 1e-4) -> pd.DataFrame:
    """Check a plan against every constraint of the model; returns the violations (empty if none).

    ``tin`` (a terrain.Tin) and ``grid`` (a terrain.TerrainGrid) enable the clearance checks over the
    TIN (24) and over the full DEM; ``r_con_m`` (nodes, nodes, N + 1) the connectivity check (57).
    """
    rep = _Report()
    s = scenario
    N = s.n_steps
    pos = _positions(plan, s)
    traj = plan.trajectory
    names = [v.name for v in s.vehicles]
    for name in names:
        if len(pos[name]) != N + 1:
            rep.add("vehicle", "steps", name, None, len(pos[name]), N + 1, "trajectory must have one row per step 0..N")
            return rep.frame()

    landed = {v: traj[traj.vehicle == v].sort_values("step").landed.to_numpy(dtype=bool) for v in names}
    landing_step = {}
    for v in names:
        steps = np.nonzero(landed[v])[0]
        landing_step[v] = int(steps[0]) if len(steps) else None

    _check_vehicle(rep, s, pos, landed, landing_step)
    _check_box(rep, s, pos)
    _check_tasks(rep, s, plan, pos, landed, landing_step)
    _check_collision(rep, s, pos, landed)
    _check_terrain(rep, s, pos, tin, grid, tol_m)
    for name in s.no_fly_zones:
        _check_nofly(rep, name, pos, tol_m)
    if s.communication is not None:
        _check_sensing(rep, s, plan)
        _check_dataflow(rep, s, plan, tol_rate)
        if r_con_m is not None:
            _check_connectivity(rep, s, plan, pos, r_con_m, tol_m)
    return rep.frame()


def _check_vehicle(rep, s, pos, landed, landing_step, tol=1e-3):
    xi = unit_directions(s.d_vel)
    for k, veh in enumerate(s.vehicles):
        p = pos[veh.name]
        if np.max(np.abs(p[0] - np.asarray(veh.initial_position_m))) > tol:
            rep.add("vehicle", "initial_position", veh.name, 0, float(np.max(np.abs(p[0] - veh.initial_position_m))),
                    0.0, "the plan must start at the initial position")
        vel = np.diff(p, axis=0) / s.dt_s
        polytope = (vel @ xi.T).max(axis=1)  # (2): the speed polytope of eq. (5)'s directions
        for i in np.nonzero(polytope > veh.v_max_mps + tol)[0]:
            rep.add("vehicle", "max_speed", veh.name, i, polytope[i], veh.v_max_mps, "speed polytope (2) exceeds V_max")
        stop = landing_step[veh.name] if landing_step[veh.name] is not None else s.n_steps
        speed = np.linalg.norm(vel, axis=1)
        need = veh.v_min_mps / s.alpha_vel
        for i in range(0, stop):
            if speed[i] < need - tol:
                rep.add("vehicle", "min_speed", veh.name, i, speed[i], need, "below V_min / alpha before landing (3)-(6)")
        for i in range(stop, s.n_steps):
            if speed[i] > tol:
                rep.add("vehicle", "landed_moving", veh.name, i, speed[i], 0.0, "a landed vehicle must stay (6), (33)")
        if landing_step[veh.name] is not None and not landed[veh.name][landing_step[veh.name]:].all():
            rep.add("tasks", "stay_landed", veh.name, landing_step[veh.name], 0, 1, "landed flag must stay set (33)")


def _check_box(rep, s, pos, tol=1e-3):
    lim = s.limits
    lo = np.array([lim.x_min_m, lim.y_min_m, lim.z_min_m])
    hi = np.array([lim.x_max_m, lim.y_max_m, lim.z_max_m])
    for name, p in pos.items():
        for i in range(1, len(p)):
            for d in range(3):
                if p[i, d] < lo[d] - tol or p[i, d] > hi[d] + tol:
                    rep.add("box", f"{'xyz'[d]}_limits", name, i, p[i, d], lo[d] if p[i, d] < lo[d] else hi[d],
                            "outside the box (10)-(12)")


def _in_cube(point, centre, half, tol=1e-3) -> float:
    """How far outside the cube the point is (<= 0 inside)."""
    return float(np.max(np.abs(np.asarray(point) - np.asarray(centre)) - half))


def _check_tasks(rep, s, plan, pos, landed, landing_step, tol=1e-3):
    visits = plan.visits
    for task in s.tasks:
        rows = visits[visits.task == task.name]
        vehicles = set(rows.vehicle)
        if len(vehicles) > 1:
            rep.add("tasks", "one_vehicle", task.name, None, len(vehicles), 1, f"served by {sorted(vehicles)} (41)-(42)")
        steps = []
        for w, wp in enumerate(task.waypoints_m):
            hit = rows[rows.waypoint == w]
            if len(hit) != 1:
                rep.add("tasks", "visit_once", f"{task.name}[{w}]", None, len(hit), 1, "each waypoint visited once (31)")
                steps.append(None)
                continue
            v, i = hit.vehicle.iloc[0], int(hit.step.iloc[0])
            out = _in_cube(pos[v][i], wp, s.waypoint_tolerance_m)
            if out > tol:
                rep.add("tasks", "cube", f"{task.name}[{w}]", i, out, 0.0, f"{v} is outside the waypoint cube (25)-(30)")
            steps.append(i)
        for a, b in zip(steps, steps[1:]):
            if a is not None and b is not None and not b > a:
                rep.add("tasks", "order", task.name, b, b, a + 1, "waypoints must be visited in order (35)")
    for v in pos:
        i0 = landing_step[v]
        if i0 is None:
            rep.add("tasks", "land", v, None, 0, 1, "the vehicle never reaches the landing waypoint (32)")
            continue
        for i in range(i0, s.n_steps + 1):
            out = _in_cube(pos[v][i], s.landing_m, s.waypoint_tolerance_m)
            if out > tol:
                rep.add("tasks", "landing_cube", v, i, out, 0.0, "landed outside the landing cube (25), (33)")
    lands = [landing_step[v] for v in pos if landing_step[v] is not None]
    if len(lands) == len(pos):
        if plan.mission_steps != max(lands):
            rep.add("tasks", "mission_time", "eta", None, plan.mission_steps, max(lands), "eta is the last landing (36)-(38)")
        order = sorted(lands)
        for a, b in zip(order, order[1:]):
            if b - a < s.t_separation_steps:
                rep.add("tasks", "separation", "landing", b, b - a, s.t_separation_steps, "landings too close (40)")


def _check_collision(rep, s, pos, landed):
    names = list(pos)
    dist = np.asarray(s.safety_distance_m)
    for a in range(len(names)):
        for b in range(a + 1, len(names)):
            pa, pb = pos[names[a]], pos[names[b]]
            for i in range(1, len(pa)):
                if landed[names[a]][i] or landed[names[b]][i]:
                    continue
                margin = float(np.max(np.abs(pa[i] - pb[i]) - dist))
                if margin < -1e-3:
                    rep.add("collision", "separation", f"{names[a]}-{names[b]}", i, margin, 0.0,
                            "closer than the safety distance on every axis (13)-(16)")


def _check_terrain(rep, s, pos, tin, grid, tol):
    for name, p in pos.items():
        if tin is not None:
            ground = tin.height_at(p[1:, 0], p[1:, 1])
            short = p[1:, 2] - ground - s.terrain_clearance_m
            for i in np.nonzero(~(short >= -tol))[0]:
                rep.add("terrain", "clearance_tin", name, i + 1, short[i], 0.0, "below d_TIN over the TIN (24)")
        if grid is not None:
            ground = grid.height_at(p[1:, 0], p[1:, 1])
            short = p[1:, 2] - ground - s.terrain_clearance_m
            for i in np.nonzero(~(short >= -tol))[0]:
                rep.add("terrain", "clearance_dem", name, i + 1, short[i], 0.0, "below d_TIN over the full DEM")
            if s.tin.between_steps:
                for i, worst in _between_steps(p, grid, s.terrain_clearance_m, tol):
                    rep.add("terrain", "clearance_between_steps", name, i + 1, worst, 0.0,
                            "below d_TIN over the full DEM on the way from the step before (tin.between_steps)")


def between_steps_clearance_m(positions_m: np.ndarray, grid) -> np.ndarray:
    """The least height above the DEM [m] on each straight way between consecutive positions (N + 1, 3),
    sampled at a quarter of the grid's cell, the ends included: (N,)."""
    cell_m = float(min(np.diff(grid.x_m).min(), np.diff(grid.y_m).min()))
    out = np.empty(len(positions_m) - 1)
    for i, (a, b) in enumerate(zip(positions_m[:-1], positions_m[1:])):
        n = max(2, int(np.ceil(np.hypot(*(b[:2] - a[:2])) / (cell_m / 4))) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        way = a[None] + t * (b - a)[None]
        out[i] = float(np.min(way[:, 2] - grid.height_at(way[:, 0], way[:, 1])))
    return out


def _between_steps(p, grid, clearance_m, tol):
    least = between_steps_clearance_m(p, grid) - clearance_m
    # from step 1 on: the way from the start (whose height the scenario gives, one climb below) is the
    # model's as little as the start itself
    return [(i, least[i]) for i in np.nonzero(~(least >= -tol))[0] if i > 0]


def _check_nofly(rep, zone, pos, tol):
    from planner.model.constraints.nofly import zone_faces

    faces = zone_faces(zone)
    for name, p in pos.items():
        for i in range(1, len(p)):
            depth = min(b - a @ p[i] for a, b in faces)  # > 0 inside every face's half-space
            if depth > tol:
                rep.add("nofly", "inside", f"{name}/{zone.name}", i, depth, 0.0, "inside a no-fly zone")


def _sensing_windows(s, plan) -> dict[tuple[str, int], str]:
    """(vehicle, step) -> task, from the visits: first to last waypoint, inclusive (43)-(45)."""
    out = {}
    for task in s.tasks:
        rows = plan.visits[plan.visits.task == task.name].sort_values("waypoint")
        if rows.empty:
            continue
        v = rows.vehicle.iloc[0]
        for i in range(int(rows.step.iloc[0]), int(rows.step.iloc[-1]) + 1):
            out[(v, i)] = task.name
    return out


def _check_sensing(rep, s, plan):
    windows = _sensing_windows(s, plan)
    for row in plan.trajectory.itertuples():
        if row.step == 0:
            continue
        expected = (row.vehicle, row.step) in windows
        if bool(row.sensing) != expected:
            rep.add("sensing", "window", row.vehicle, row.step, float(row.sensing), float(expected),
                    "sensing must be on exactly from a task's first to its last visit (43)-(45)")


def _check_dataflow(rep, s, plan, tol):
    comm = s.communication
    dt = s.dt_s
    N = s.n_steps
    delay = s.t_delay_steps
    vehicles = [v.name for v in s.vehicles]
    bases = {b.name for b in s.base_stations}
    flows = plan.flows
    windows = _sensing_windows(s, plan)
    stored = defaultdict(float)
    by_message = defaultdict(list)
    for row in flows.itertuples():
        by_message[(row.source, int(row.created_step))].append(row)
        if row.tx in bases:
            rep.add("dataflow", "base_sends", row.tx, row.step, row.rate_mbps, 0.0, "the base station only receives (53)")
    messages = set(by_message) | {(v, i) for (v, i) in windows}
    for (src, j) in sorted(messages):
        size = dt * comm.sensing_rate_mbps if (src, j) in windows else 0.0
        hold = defaultdict(float)
        delivered = 0.0
        rows = by_message.get((src, j), [])
        last = min(j + delay, N)
        for i in range(j, N + 1):
            if i == j:
                hold[src] += size
            for r in (r for r in rows if r.step == i):
                amount = dt * r.rate_mbps
                hold[r.tx] -= amount
                if r.rx in bases:
                    delivered += amount
                else:
                    hold[r.rx] += amount
            for node, amount in hold.items():
                if amount < -tol * dt:
                    rep.add("dataflow", "conservation", f"{src}@{j}", i, amount, 0.0, f"{node} sends more than it holds (48)-(49)")
                if i < last and amount > tol:
                    stored[(node, i)] += amount
            if i >= last:
                left = sum(a for a in hold.values() if a > 0)
                if left > tol * dt:
                    rep.add("dataflow", "delay", f"{src}@{j}", i, left, 0.0,
                            "part of the message is still on a vehicle t_delay after its creation (52)")
                break
        if abs(delivered - size) > tol * dt * 10:
            rep.add("dataflow", "delivered", f"{src}@{j}", last, delivered, size, "the base must receive the whole message")
    for row in plan.buffers.itertuples():
        cap = next(v.buffer_mbit for v in s.vehicles if v.name == row.node)
        if row.stored_mbit > cap + tol:
            rep.add("dataflow", "buffer", row.node, row.step, row.stored_mbit, cap, "buffer capacity (50)")
        if abs(row.stored_mbit - stored.get((row.node, int(row.step)), 0.0)) > 1e-3:
            rep.add("dataflow", "buffer_consistency", row.node, row.step, row.stored_mbit,
                    stored.get((row.node, int(row.step)), 0.0), "stored data disagrees with the flows")
    if len(flows):
        link = flows.groupby(["step", "tx", "rx"]).rate_mbps.sum()
        for (i, tx, rx), rate in link.items():
            if rate > comm.c_max_mbps + tol:
                rep.add("dataflow", "link_rate", f"{tx}->{rx}", i, rate, comm.c_max_mbps, "link rate above C_max (54)")
        out = flows.groupby(["step", "tx"]).rate_mbps.sum()
        for (i, tx), rate in out.items():
            if rate > comm.c_max_out_mbps + tol:
                rep.add("dataflow", "rate_out", tx, i, rate, comm.c_max_out_mbps, "outgoing rate above C_max_out (55)")
        inn = flows[flows.tx.isin(vehicles) & flows.rx.isin(vehicles)].groupby(["step", "rx"]).rate_mbps.sum()
        for (i, rx), rate in inn.items():
            if rate > comm.c_max_in_mbps + tol:
                rep.add("dataflow", "rate_in", rx, i, rate, comm.c_max_in_mbps, "incoming rate above C_max_in (56)")


def _check_connectivity(rep, s, plan, pos, r_con_m, tol):
    xi = unit_directions(s.communication.d_con)
    names = s.node_names
    where = {b.name: np.asarray(b.position_m, dtype=float) for b in s.base_stations}
    if not len(plan.flows):
        return
    for (i, tx, rx), rate in plan.flows.groupby(["step", "tx", "rx"]).rate_mbps.sum().items():
        if rate <= 1e-6:
            continue
        a = pos[tx][i] if tx in pos else where[tx]
        b = pos[rx][i] if rx in pos else where[rx]
        reach = float(np.max(np.abs((a - b) @ xi.T)))
        limit = float(r_con_m[names.index(tx), names.index(rx), i])
        if reach > limit + tol:
            rep.add("connectivity", "r_con", f"{tx}->{rx}", i, reach, limit,
                    "data sent outside the R_con polytope (54), (57)")
