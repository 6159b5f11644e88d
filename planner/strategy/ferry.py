"""Stored and ferried data (52): whether what a vehicle senses reaches a base station within t_delay
when it uploads only while a base is in range."""

from __future__ import annotations

import numpy as np

from planner.model.data import PlannerData
from planner.strategy.geometry import base_in_range, in_link_shadow, link_need_m
from planner.strategy.margins import SHADOW_CLIMB_MARGIN_M, SIMULATION_RANGE_MARGIN_M
from planner.strategy.trajectory import Link


def ferry_schedule(data: PlannerData, pos: np.ndarray, p: int, sensing: list[int],
                   margin_m: float = SIMULATION_RANGE_MARGIN_M, carried=()) -> list[Link] | None:
    """The direct links over which vehicle p, sensing at ``sensing`` steps, uploads its stored data
    so that every message reaches a base station within t_delay (52) (:func:`ferry_plan`); None
    where a message would be late or the buffer would overflow."""
    uploads, late = ferry_plan(data, pos, p, sensing, margin_m, carried)
    return None if late is not None else uploads


def ferry_plan(data: PlannerData, pos: np.ndarray, p: int, sensing: list[int],
               margin_m: float = SIMULATION_RANGE_MARGIN_M, carried=()) -> tuple[list[Link], int | None]:
    """Vehicle p stores what it senses at ``sensing`` steps, and the messages of other vehicles handed
    to it at the steps ``carried`` (one step's sensing each, sensed that step), and uploads while a
    base is in range at ``pos`` (within R_con - margin), at most min(C_max, C_max_out) per step,
    earliest deadline first: (upload links, None) when every message arrives within t_delay (52) and
    the buffer holds, else (uploads so far, the step of the first message that fails)."""
    s = data.scenario
    comm = s.communication
    delay = s.t_delay_steps
    per_step = min(comm.c_max_mbps, comm.c_max_out_mbps) * s.dt_s
    size = comm.sensing_rate_mbps * s.dt_s
    created = {}
    for i in [*sensing, *carried]:
        created[i] = created.get(i, 0) + 1
    queue = []  # [deadline, remaining Mbit, sensing step]
    held = 0.0
    uploads = []
    for i in range(1, data.n + 1):
        for _ in range(created.get(i, 0)):
            queue.append([i + delay, size, i])
            held += size
        if held > s.vehicles[p].buffer_mbit + size * created.get(i, 0):
            return uploads, min(item[2] for item in queue)
        b = base_in_range(data, p, pos[p, i], i, margin_m=margin_m) if queue else None
        if b is not None:
            budget = per_step
            for item in sorted(queue):
                sent = min(budget, item[1])
                item[1] -= sent
                budget -= sent
                held -= sent
            queue = [q for q in queue if q[1] > 1e-9]
            uploads.append(Link(i, p, b))
        late = [item[2] for item in queue if item[0] <= i and item[1] > 1e-9]
        if late:
            return uploads, min(late)
    return (uploads, None) if not queue else (uploads, min(item[2] for item in queue))


def ferry_deliverable(data: PlannerData, pos: np.ndarray, windows) -> bool:
    """Whether every vehicle's data, sensed in ``windows`` [(vehicle, first, last)], reach a base
    station directly within t_delay (:func:`ferry_schedule`)."""
    for p in data.vehicles:
        sensing = sorted(i for q, a, b in windows if q == p for i in range(a, b + 1))
        if sensing and ferry_schedule(data, pos, p, sensing) is None:
            return False
    return True


def ferry_point(data: PlannerData, p: int, here_m, base: int, step: int, depth_m: float) -> np.ndarray:
    """Where vehicle p, at ``here_m`` at ``step``, comes into range of ``base`` to upload what it
    stored: the point on the horizontal line from ``here_m`` towards the base station, at ``here_m``'s
    height, whose link needs ``depth_m`` less than R_con (57) (``here_m`` itself where it is that deep
    already; the base's own horizontal position where no point of that line is) [m]."""
    here = np.asarray(here_m, dtype=float)
    b = data.base_position(base)
    limit = float(data.r_con_m[p, base, step]) - depth_m

    def at(u: float) -> np.ndarray:  # u = 0: here, u = 1: above (or below) the base, at here's height
        return np.array([here[0] + u * (b[0] - here[0]), here[1] + u * (b[1] - here[1]), here[2]])
    if link_need_m(data, here, b) <= limit:
        return above_link_shadows(data, here, base)
    if link_need_m(data, at(1.0), b) > limit:
        return above_link_shadows(data, at(1.0), base)
    lo, hi = 0.0, 1.0  # the need falls monotonically along the line (a norm of a shrinking difference)
    for _ in range(30):
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if link_need_m(data, at(mid), b) <= limit else (mid, hi)
    return above_link_shadows(data, at(hi), base)


def above_link_shadows(data: PlannerData, point_m: np.ndarray, base: int) -> np.ndarray:
    """``point_m`` raised above every link shadow of ``base`` that holds it (a climb out of the
    terrain's radio shadow), within the box; unchanged where none does."""
    point = np.array(point_m, dtype=float)
    top = data.scenario.limits.z_max_m - SHADOW_CLIMB_MARGIN_M
    while point[2] < top and in_link_shadow(data, point, base):
        name = data.scenario.node_names[base]
        point[2] = min(top, max(z.z_max_m for z in data.link_shadows if z.base == name and z.contains(point))
                       + SHADOW_CLIMB_MARGIN_M)
    return point
