"""Tightening in space: the link shadows of each base station, from its coverage map.

Where a data-carrying link from a vehicle to a base station exceeds L_max behind the terrain, the
paper's rule shrinks that pair's R_con at that step, and the next plan may put the same link in the
same shadow at another step, or another vehicle there. A base station does not move, so its shadows
are known from the terrain alone: :func:`coverage_maps` computes each station's coverage over the box
(propagation.coverage, max(ITM, free space) on a lattice at the heights the vehicles fly), and
:func:`shadow_at` turns the over-limit region around a violated link's end into
:class:`planner.model.link_shadows.LinkShadow` prisms: the connected shadowed cells within
:data:`SHADOW_WINDOW_M` of it at the level at or below its height, within free space's reach of L_max,
their convex hull grown by half a cell (at most :data:`MAX_HULL_VERTICES` vertices, else the least
rectangle around it), from the box's floor to the next level; above, band by band, the hull of what
of those cells is still shadowed at each level, until none is. The model then keeps every vehicle out of it at every step where its link to that station
carries data (planner.model.constraints.shadows).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage
from shapely.geometry import MultiPoint, Polygon
from shapely.geometry.polygon import orient

from planner.model.link_shadows import LinkShadow
from planner.scenario.schema import Scenario, free_space_range_m
from propagation.coverage import CoverageMap, coverage_map
from propagation.links import RadioConfig

#: the lattice of the coverage maps [m] and their levels' spacing in height [m]
COVERAGE_CELL_M = 10.0
COVERAGE_LEVEL_M = 50.0
#: a box of more lattice columns than this at COVERAGE_CELL_M gets a coarser lattice (a line-scale
#: box of 12 x 5 km would hold 600 000 columns at 10 m; the paper's box holds 31 500)
MAX_COVERAGE_COLUMNS = 40_000
#: how far from a violated link's end the shadow taken from the map reaches [m]
SHADOW_WINDOW_M = 500.0
#: a hull of more vertices is replaced by the least rectangle around it (fewer faces, binaries)
MAX_HULL_VERTICES = 10


def coverage_levels_m(scenario: Scenario) -> np.ndarray:
    """The heights [m] a coverage map is computed at: every COVERAGE_LEVEL_M from below the lowest
    start, waypoint and landing (the vehicles fly above them or near) up to the box's top."""
    zs = [v.initial_position_m[2] for v in scenario.vehicles] + [scenario.landing_m[2]]
    zs += [w[2] for t in scenario.tasks for w in t.waypoints_m]
    lim = scenario.limits
    low = max(lim.z_min_m, COVERAGE_LEVEL_M * math.floor((min(zs) - COVERAGE_LEVEL_M) / COVERAGE_LEVEL_M))
    return np.arange(low, lim.z_max_m + 1e-6, COVERAGE_LEVEL_M)


def coverage_cell_m(scenario: Scenario) -> float:
    """The coverage lattice's cell [m]: COVERAGE_CELL_M, or the cell that keeps the box within
    MAX_COVERAGE_COLUMNS columns, rounded up to a whole metre."""
    lim = scenario.limits
    area_m2 = (lim.x_max_m - lim.x_min_m) * (lim.y_max_m - lim.y_min_m)
    return max(COVERAGE_CELL_M, float(math.ceil(math.sqrt(area_m2 / MAX_COVERAGE_COLUMNS))))


def coverage_maps(scenario: Scenario, grid, cell_m: float | None = None) -> dict[str, CoverageMap]:
    """Each base station's coverage over the scenario's box at :func:`coverage_levels_m`, on a lattice
    of ``cell_m`` [m] (default :func:`coverage_cell_m`). Beyond free space's reach of L_max from a
    station (where no terrain can bring a link back within it) the map holds free space's loss alone."""
    lim = scenario.limits
    cell_m = coverage_cell_m(scenario) if cell_m is None else cell_m
    xs = np.arange(lim.x_min_m + cell_m / 2, lim.x_max_m, cell_m)
    ys = np.arange(lim.y_min_m + cell_m / 2, lim.y_max_m, cell_m)
    config = RadioConfig(scenario.radio, l_max_db=scenario.communication.l_max_db)
    reach_m = free_space_range_m(scenario.communication.l_max_db, scenario.radio.f_mhz)
    return {b.name: coverage_map(grid, b.position_m, xs, ys, coverage_levels_m(scenario), config, max_range_m=reach_m)
            for b in scenario.base_stations}


def shadow_at(coverage: CoverageMap, base: str, point_m, scenario: Scenario, found: dict | None = None
              ) -> list[LinkShadow]:
    """The shadow of ``base`` around ``point_m`` (a violated link's end), one prism per band of the
    map's levels: the band from the box's floor to the level above the point holds the shadowed cells
    connected to the point's at the level at or below it; each band above holds those of its own lower
    level, up to the first level where none is left. Empty where the map finds the point covered (then
    the violation is not the terrain's: the R_con rule handles it)."""
    l_max = scenario.communication.l_max_db
    point = np.asarray(point_m, dtype=float)
    level = max(0, int(np.searchsorted(coverage.z_m, point[2] + 1e-6)) - 1)  # at or below: the more shadowed
    gx, gy = np.meshgrid(coverage.x_m, coverage.y_m)
    reach = free_space_range_m(l_max, scenario.radio.f_mhz)
    near = np.hypot(gx - point[0], gy - point[1]) <= SHADOW_WINDOW_M
    node = coverage.node_m
    # the terrain's shadow only: cells beyond free space's reach of L_max are R_con's (planner.model.data)
    within = np.stack([np.sqrt((gx - node[0]) ** 2 + (gy - node[1]) ** 2 + (z - node[2]) ** 2) <= reach
                       for z in coverage.z_m])
    shadowed = coverage.shadowed(l_max) & near[None] & within
    j, i = coverage.cell_of(point[0], point[1])
    window = (slice(max(j - 1, 0), j + 2), slice(max(i - 1, 0), i + 2))
    if not shadowed[level][window].any():
        return []
    labels, _ = ndimage.label(shadowed[level], structure=np.ones((3, 3)))
    cells = np.isin(labels, np.unique(labels[window][shadowed[level][window]]))
    out = []
    bottom, k = float(scenario.limits.z_min_m), level
    while cells.any():
        top = float(coverage.z_m[k + 1]) if k + 1 < len(coverage.z_m) else float(scenario.limits.z_max_m)
        out.append(LinkShadow(base=base, polygon_m=_hull(gx[cells], gy[cells], coverage.cell_m / 2),
                              z_min_m=bottom, z_max_m=top, found=found or {}))
        if k + 1 >= len(coverage.z_m) or top >= scenario.limits.z_max_m:
            break
        k += 1
        bottom = top
        cells = cells & shadowed[k]  # what of the shadow is left at the next level up
    return out


def _hull(x_m: np.ndarray, y_m: np.ndarray, half_m: float) -> list[tuple[float, float]]:
    """The convex hull of the cells centred at (x, y), each ``half_m`` each way, counter-clockwise (the
    least rectangle around it where it has more than MAX_HULL_VERTICES vertices)."""
    corners = np.concatenate([np.column_stack([x_m + dx, y_m + dy]) for dx in (-half_m, half_m)
                              for dy in (-half_m, half_m)])
    hull = MultiPoint([tuple(c) for c in corners]).convex_hull
    if len(hull.exterior.coords) - 1 > MAX_HULL_VERTICES:
        hull = hull.minimum_rotated_rectangle
    hull = orient(Polygon(hull.exterior.coords), sign=1.0)
    return [(round(x, 2), round(y, 2)) for x, y in hull.exterior.coords[:-1]]
