"""Stored and ferried data (52): whether what a vehicle senses reaches a base station within t_delay
when it uploads only while a base is in range."""

from __future__ import annotations

import numpy as np

from ..data import PlannerData
from .geometry import base_in_range
from .margins import SIMULATION_RANGE_MARGIN_M
from .trajectory import Link


def ferry_schedule(data: PlannerData, pos: np.ndarray, p: int, sensing: list[int],
                   margin_m: float = SIMULATION_RANGE_MARGIN_M) -> list[Link] | None:
    """The direct links over which vehicle p, sensing at ``sensing`` steps, uploads its stored data
    so that every message reaches a base station within t_delay (52) (:func:`ferry_plan`); None
    where a message would be late or the buffer would overflow."""
    uploads, late = ferry_plan(data, pos, p, sensing, margin_m)
    return None if late is not None else uploads


def ferry_plan(data: PlannerData, pos: np.ndarray, p: int, sensing: list[int],
               margin_m: float = SIMULATION_RANGE_MARGIN_M) -> tuple[list[Link], int | None]:
    """Vehicle p stores what it senses at ``sensing`` steps and uploads while a base is in range at
    ``pos`` (within R_con - margin), at most min(C_max, C_max_out) per step, earliest deadline
    first: (upload links, None) when every message arrives within t_delay (52) and the buffer holds,
    else (uploads so far, the sensing step of the first message that fails)."""
    s = data.scenario
    comm = s.communication
    delay = s.t_delay_steps
    per_step = min(comm.c_max_mbps, comm.c_max_out_mbps) * s.dt_s
    size = comm.sensing_rate_mbps * s.dt_s
    sensing = set(sensing)
    queue = []  # [deadline, remaining Mbit, sensing step]
    held = 0.0
    uploads = []
    for i in range(1, data.n + 1):
        if i in sensing:
            queue.append([i + delay, size, i])
            held += size
        if held > s.vehicles[p].buffer_mbit + size:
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
