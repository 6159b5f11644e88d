"""The solved model as tidy pandas tables (one row per vehicle and step, per visit, per flow ...)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
import pyomo.environ as pyo

from planner.model.build import BuiltModel
from planner.model.constraints.dataflow import late_step

TOL = 1e-6


def vehicle_positions(trajectory: pd.DataFrame, vehicles=None) -> dict[str, np.ndarray]:
    """Vehicle name -> its (steps, 3) ENU positions [m] in step order, from a trajectory table."""
    names = list(dict.fromkeys(trajectory.vehicle)) if vehicles is None else list(vehicles)
    return {name: trajectory[trajectory.vehicle == name].sort_values("step")[["x_m", "y_m", "z_m"]].to_numpy(dtype=float)
            for name in names}


@dataclass
class Plan:
    """Tables of a plan. Node names: the scenario's vehicle and base-station names."""

    trajectory: pd.DataFrame  # vehicle, step, t_s, x_m, y_m, z_m, vx_mps, vy_mps, vz_mps, speed_mps, sensing, task, landed
    visits: pd.DataFrame      # task, waypoint, vehicle, step
    flows: pd.DataFrame       # step, tx, rx, source, created_step, rate_mbps
    buffers: pd.DataFrame     # step, node, stored_mbit
    links: pd.DataFrame       # step, tx, rx, r_con_m, connected, planned_rate_mbps
    mission_steps: int
    objective: float

    @property
    def mission_s(self) -> float:
        dt = float(self.trajectory.t_s.iloc[1] - self.trajectory.t_s.iloc[0]) if len(self.trajectory) > 1 else 0.0
        return self.mission_steps * dt


def _v(x) -> float:
    value = pyo.value(x, exception=False)
    return 0.0 if value is None else float(value)


def extract_plan(built: BuiltModel) -> Plan:
    """Read the plan out of a solved model (its variable values)."""
    m, data = built.model, built.data
    s = data.scenario
    N = data.n
    names = s.node_names
    tasks = [t.name for t in s.tasks]
    comm = s.communication is not None

    rows = []
    for p in data.vehicles:
        for i in range(N + 1):
            x, y, z = (_v(m.vehicle__pos[p, i, d]) for d in range(3))
            vel = [_v(m.vehicle__vel[p, i, d]) for d in range(3)] if i < N else [np.nan] * 3
            landed = i >= 1 and _v(m.tasks__bland[p, i]) > 0.5
            serving = ""
            if comm and i >= 1:
                for t in range(len(tasks)):
                    if _v(m.sensing__lam[p, i, t]) > 0.5:
                        serving = tasks[t]
            rows.append({"vehicle": s.vehicles[p].name, "step": i, "t_s": i * s.dt_s, "x_m": x, "y_m": y, "z_m": z,
                         "vx_mps": vel[0], "vy_mps": vel[1], "vz_mps": vel[2],
                         "speed_mps": float(np.linalg.norm(vel)) if i < N else np.nan,
                         "sensing": bool(serving), "task": serving, "landed": landed})
    trajectory = pd.DataFrame(rows)

    visits = []
    for w in data.waypoints:
        for p in data.vehicles:
            for i in range(1, N + 1):
                if _v(m.tasks__bwp[p, i, w.index]) > 0.5:
                    visits.append({"task": tasks[w.task], "waypoint": w.order, "vehicle": s.vehicles[p].name, "step": i})
    visits = pd.DataFrame(visits, columns=["task", "waypoint", "vehicle", "step"])

    flows, buffers, links = [], [], []
    if comm:
        late = late_step(data)
        pooled = []  # the late class's flows: (step, tx, rx, source, rate)
        for (p, q, i, src, j) in m.dataflow__c.index_set():
            rate = _v(m.dataflow__c[p, q, i, src, j])
            if rate > TOL:
                if j == late:
                    pooled.append((i, p, q, src, rate))
                    continue
                flows.append({"step": i, "tx": names[p], "rx": names[q], "source": names[src], "created_step": j,
                              "rate_mbps": rate})
        if pooled:
            sensed = {(p, i) for p in data.vehicles for i in range(late, N + 1) if _v(m.sensing__b[p, i]) > 0.5}
            flows += [{**row, "tx": names[row["tx"]], "rx": names[row["rx"]], "source": names[row["source"]]}
                      for row in split_late_class(pooled, sensed, late, N, s.dt_s, s.communication.sensing_rate_mbps,
                                                  set(data.vehicles))]
        stored = {}
        for (p, i, src, j) in m.dataflow__m.index_set():
            stored[(p, i)] = stored.get((p, i), 0.0) + _v(m.dataflow__m[p, i, src, j])
        for p in data.vehicles:
            for i in range(1, N + 1):
                buffers.append({"step": i, "node": names[p], "stored_mbit": max(stored.get((p, i), 0.0), 0.0)})
        flow_df = pd.DataFrame(flows, columns=["step", "tx", "rx", "source", "created_step", "rate_mbps"])
        by_link = flow_df.groupby(["step", "tx", "rx"]).rate_mbps.sum().to_dict() if len(flow_df) else {}
        for (p, q, i) in m.connectivity__b.index_set():
            links.append({"step": i, "tx": names[p], "rx": names[q], "r_con_m": float(data.r_con_m[p, q, i]),
                          "connected": _v(m.connectivity__b[p, q, i]) > 0.5,
                          "planned_rate_mbps": by_link.get((i, names[p], names[q]), 0.0)})
    return Plan(trajectory=trajectory, visits=visits,
                flows=pd.DataFrame(flows, columns=["step", "tx", "rx", "source", "created_step", "rate_mbps"]),
                buffers=pd.DataFrame(buffers, columns=["step", "node", "stored_mbit"]),
                links=pd.DataFrame(links, columns=["step", "tx", "rx", "r_con_m", "connected", "planned_rate_mbps"]),
                mission_steps=int(round(_v(m.tasks__eta))), objective=_v(m.objective))


def split_late_class(pooled, sensed, late: int, n: int, dt_s: float, sensing_rate_mbps: float, vehicles: set) -> list:
    """The late class's flows (planner.model.constraints.dataflow) as the messages they carry, first
    in, first out: ``pooled`` [(step, tx, rx, source, rate_mbps)] of node indices, ``sensed`` the
    (vehicle, step) pairs that gather a message (dt_s x sensing_rate_mbps [Mbit]) from step ``late``
    on. Within a step a transfer goes once its sender holds what it sends, so that a relay passes on
    what it received in the same step; what rounding leaves short is taken from the sender's newest
    message. Returns flow rows (step, tx, rx, source, created_step, rate_mbps)."""
    from collections import defaultdict, deque

    out = []
    for src in sorted({row[3] for row in pooled}):
        queues = defaultdict(deque)  # node -> deque of [created step, Mbit]
        by_step = defaultdict(list)
        for i, p, q, s_, rate in pooled:
            if s_ == src:
                by_step[i].append([p, q, dt_s * rate])
        for i in range(late, n + 1):
            if (src, i) in sensed:
                queues[src].append([i, dt_s * sensing_rate_mbps])
            todo = by_step.get(i, [])
            while todo:
                ready = [t for t in todo if sum(a for _, a in queues[t[0]]) >= t[2] - 1e-6] or todo[:1]
                for t in ready:
                    todo.remove(t)
                    out += _send(queues, t, i, src, dt_s, vehicles)
    return out


def _send(queues, transfer, step: int, src: int, dt_s: float, vehicles: set) -> list:
    """One transfer (tx, rx, Mbit) taken from the front of the sender's queue: its flow rows."""
    tx, rx, amount = transfer
    rows, queue = [], queues[tx]
    while amount > 1e-12:
        if not queue:  # rounding: charge the remainder to the last message sent
            if not rows:
                break
            rows[-1]["rate_mbps"] += amount / dt_s
            if rx in vehicles:
                queues[rx][-1][1] += amount
            break
        j, held = queue[0]
        take = min(held, amount)
        rows.append({"step": step, "tx": tx, "rx": rx, "source": src, "created_step": j, "rate_mbps": take / dt_s})
        if rx in vehicles:
            queues[rx].append([j, take])
        amount -= take
        if take >= held - 1e-12:
            queue.popleft()
        else:
            queue[0][1] = held - take
    return rows
