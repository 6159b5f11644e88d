"""Where a scenario's TIN must follow the DEM: a corridor of half-width ``tin.focus_m`` around the ways
its plan can fly (terrain.focus): along each task's waypoints in order, and from every start, every
task's first and last waypoint and the landing to every task's first and last waypoint. Elsewhere the
TIN may lie above the DEM (fewer triangles; a plan that strays there flies higher, never lower). With
``tin.between_steps`` the TIN lies above the DEM's highest point within one step's flight
(:func:`between_steps_m`, terrain.focus.dilated)."""

from __future__ import annotations

import numpy as np

from planner.model.directions import polytope_factor, unit_directions
from planner.scenario.schema import Scenario
from terrain.focus import focus_mask
from terrain.grid import TerrainGrid


def mission_segments_m(scenario: Scenario) -> np.ndarray:
    """The ways (n, 4): x0, y0, x1, y1 [m] (module docstring)."""
    segments = []
    ends = []
    for task in scenario.tasks:
        w = np.asarray(task.waypoints_m, dtype=float)[:, :2]
        segments += [(*a, *b) for a, b in zip(w[:-1], w[1:])]
        ends += [tuple(w[0]), tuple(w[-1])]
    sources = [tuple(np.asarray(v.initial_position_m[:2], dtype=float)) for v in scenario.vehicles]
    sources += [tuple(np.asarray(scenario.landing_m[:2], dtype=float))] + ends
    segments += [(*a, *b) for a in dict.fromkeys(sources) for b in dict.fromkeys(ends) if a != b]
    if not segments:  # no tasks: the starts and the landing alone
        segments = [(*a, *a) for a in dict.fromkeys(sources)]
    return np.asarray(segments, dtype=float).reshape(-1, 4)


def scenario_focus(scenario: Scenario, grid: TerrainGrid) -> np.ndarray | None:
    """The grid nodes the TIN must follow the DEM at, or None (``tin.focus_m`` not set: all of them)."""
    if scenario.tin.focus_m is None:
        return None
    return focus_mask(grid, mission_segments_m(scenario), scenario.tin.focus_m)


def between_steps_m(scenario: Scenario) -> float:
    """How far apart horizontally two sample times can be [m] where ``tin.between_steps`` asks for the
    clearance between them (the fastest vehicle's step at V_max, its speed polytope's corners (2)
    included), else 0."""
    if not scenario.tin.between_steps:
        return 0.0
    factor = polytope_factor(unit_directions(scenario.d_vel))
    return max(v.v_max_mps for v in scenario.vehicles) * scenario.dt_s * factor
