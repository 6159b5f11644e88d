"""A plan's positions with its timing and assignment: what the starts hand to HiGHS to complete."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.model.data import PlannerData


@dataclass
class Candidate:
    positions: np.ndarray  # (vehicles, N + 1, 3) [m]
    landing_steps: list[int]
    mission_steps: int
    assignment: tuple[tuple[int, ...], ...]  # each vehicle's tasks, in the order it serves them


def candidate_from_values(data: PlannerData, values: dict) -> Candidate:
    """A plan's Candidate from the MILP's variable values (name -> value): positions, landing steps,
    and each vehicle's tasks in the order of their first visits."""
    N = data.n
    pos = np.array([[[values.get(f"vehicle__pos[{p},{i},{d}]", 0.0) for d in range(3)] for i in range(N + 1)]
                    for p in data.vehicles])
    lands, orders = [], []
    for p in data.vehicles:
        landed = [i for i in range(1, N + 1) if values.get(f"tasks__bland[{p},{i}]", 0.0) > 0.5]
        lands.append(min(landed) if landed else N)
        first = {}
        for w in data.waypoints:
            for i in range(1, N + 1):
                if values.get(f"tasks__bwp[{p},{i},{w.index}]", 0.0) > 0.5:
                    first[w.task] = min(first.get(w.task, N + 1), i)
        orders.append(tuple(sorted(first, key=first.get)))
    return Candidate(pos, lands, max(lands), tuple(orders))
