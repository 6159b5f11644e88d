"""Where a TIN must follow the DEM closely, and a surface that lets it lie higher elsewhere.

A mission flies along its line and between its tasks, the base and the landing; the rest of a large
box is at most flown over. A TIN that follows the DEM within a corridor around those ways and
over-estimates it elsewhere has few triangles outside the corridor, and stays conservative
everywhere (a plan that leaves the corridor flies higher, never lower). :func:`focus_mask` marks the
grid nodes within ``radius_m`` of a set of segments; :func:`envelope_outside` gives the surface the
TIN is then fitted to: the DEM inside the mask, a smooth upper envelope of it outside (the mean
over a window of its maximum over the same window, which is nowhere below the DEM), blended over
``ramp_m`` so the surface stays as smooth as the two it joins. The surface is nowhere below the DEM,
so a TIN conservative over it is conservative over the DEM.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from .grid import TerrainGrid


def focus_mask(grid: TerrainGrid, segments_m: np.ndarray, radius_m: float) -> np.ndarray:
    """The grid nodes (rows, columns of ``grid.z_m``) within ``radius_m`` [m] of any segment of
    ``segments_m`` (n, 4): x0, y0, x1, y1 [m]."""
    seg = np.asarray(segments_m, dtype=float).reshape(-1, 4)
    gx, gy = np.meshgrid(grid.x_m, grid.y_m)
    mask = np.zeros(grid.shape, dtype=bool)
    for x0, y0, x1, y1 in seg:
        lo_x, hi_x = min(x0, x1) - radius_m, max(x0, x1) + radius_m
        lo_y, hi_y = min(y0, y1) - radius_m, max(y0, y1) + radius_m
        cols = (grid.x_m >= lo_x) & (grid.x_m <= hi_x)
        rows = (grid.y_m >= lo_y) & (grid.y_m <= hi_y)
        if not cols.any() or not rows.any():
            continue
        sub = np.ix_(rows, cols)
        px, py = gx[sub] - x0, gy[sub] - y0
        dx, dy = x1 - x0, y1 - y0
        length2 = dx * dx + dy * dy
        t = np.clip((px * dx + py * dy) / length2, 0.0, 1.0) if length2 > 0 else 0.0
        near = (px - t * dx) ** 2 + (py - t * dy) ** 2 <= radius_m ** 2
        mask[sub] |= near
    return mask


def envelope_outside(grid: TerrainGrid, mask: np.ndarray, window_m: float = 600.0, ramp_m: float = 300.0) -> np.ndarray:
    """Heights [m] on the grid's nodes: the DEM where ``mask``, a smooth envelope above it elsewhere,
    blended linearly over ``ramp_m`` from the mask's edge; nowhere below the DEM."""
    z = grid.z_m
    cell_m = float(min(np.diff(grid.x_m).min(initial=np.inf), np.diff(grid.y_m).min(initial=np.inf)))
    size = max(3, int(round(window_m / cell_m)) | 1)  # odd, centred windows: each node is in all of its neighbours'
    upper = ndimage.uniform_filter(ndimage.maximum_filter(z, size=size, mode="nearest"), size=size, mode="nearest")
    upper = np.maximum(upper, z)  # exact in exact arithmetic; rounding of the mean aside
    if mask.all():
        return z.copy()
    distance_m = ndimage.distance_transform_edt(~mask) * cell_m if mask.any() else np.full(z.shape, np.inf)
    weight = np.clip(distance_m / ramp_m, 0.0, 1.0)
    return z + weight * (upper - z)


def dilated(grid: TerrainGrid, radius_m: float) -> np.ndarray:
    """The DEM's highest node within ``radius_m`` [m] (plus two cells' diagonals, for the bilinear
    surfaces between the nodes at both ends) of each node: a TIN nowhere below it keeps a UAV that clears it by d at two
    sample times at most ``radius_m`` apart horizontally d above the DEM along the straight way
    between them (every point of the way is within ``radius_m`` of both ends, and the way's height
    is between the ends' heights)."""
    z = grid.z_m
    dx = float(np.diff(grid.x_m).min())
    dy = float(np.diff(grid.y_m).min())
    reach_m = radius_m + 2 * float(np.hypot(dx, dy))  # the cells around both ends
    kx, ky = int(np.ceil(reach_m / dx)), int(np.ceil(reach_m / dy))
    ox, oy = np.meshgrid(np.arange(-kx, kx + 1) * dx, np.arange(-ky, ky + 1) * dy)
    return ndimage.maximum_filter(z, footprint=np.hypot(ox, oy) <= reach_m, mode="nearest")
