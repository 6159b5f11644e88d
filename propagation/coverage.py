"""Coverage maps: the path loss from every point of a lattice to one fixed node (a base station), as
SPLAT! draws a station's coverage.

For a base station at ``node_m`` and ENU heights ``z_m``, :func:`coverage_map` evaluates max(ITM, free
space) (:func:`propagation.links.link_losses`, one batched ITM call per height, the terrain profile of
each lattice column sampled once for all heights) for a transmitter at every lattice point (x, y, z)
and the receiver at the station: the direction data flows, vehicle to base (ITM is not reciprocal). A point less than ITM's least antenna height above the ground gets
NaN: nothing flies there. Whether a point is covered is ``loss_db <= L_max``; the shadows are the
rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from terrain import TerrainGrid
from terrain.profiles import terrain_profiles

from .itm import free_space_loss_db
from .links import MAX_AGL_M, MIN_AGL_M, LinkInputError, RadioConfig, link_losses


@dataclass(frozen=True)
class CoverageMap:
    """max(ITM, free space) [dB] from each lattice point to ``node_m``: ``loss_db[k, j, i]`` for the
    point (``x_m[i]``, ``y_m[j]``, ``z_m[k]``) [m], NaN where the point is not above the ground."""

    node_m: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    z_m: np.ndarray
    loss_db: np.ndarray

    @property
    def cell_m(self) -> float:
        return float(self.x_m[1] - self.x_m[0]) if len(self.x_m) > 1 else 0.0

    def shadowed(self, l_max_db: float) -> np.ndarray:
        """Where a link to the node loses more than ``l_max_db`` (never where nothing can fly)."""
        with np.errstate(invalid="ignore"):
            return self.loss_db > l_max_db

    def level_at_or_above(self, z_m: float) -> int:
        """The index of the lowest level at or above ``z_m`` (the top level where none is)."""
        return int(min(np.searchsorted(self.z_m, z_m - 1e-9), len(self.z_m) - 1))

    def cell_of(self, x_m: float, y_m: float) -> tuple[int, int]:
        """(j, i): the lattice point nearest to (x, y)."""
        return int(np.abs(self.y_m - y_m).argmin()), int(np.abs(self.x_m - x_m).argmin())

    def save(self, path) -> None:
        np.savez_compressed(path, node_m=self.node_m, x_m=self.x_m, y_m=self.y_m, z_m=self.z_m, loss_db=self.loss_db)

    @classmethod
    def load(cls, path) -> "CoverageMap":
        with np.load(path) as d:
            return cls(d["node_m"], d["x_m"], d["y_m"], d["z_m"], d["loss_db"])


def coverage_map(grid: TerrainGrid, node_m, x_m, y_m, z_m, config: RadioConfig = RadioConfig(),
                 max_range_m: float = math.inf) -> CoverageMap:
    """The coverage of the fixed node at ``node_m`` (ENU [m]) over the lattice ``x_m`` x ``y_m`` [m] at
    each ENU height of ``z_m`` [m]: a vehicle's link to the node from each point.

    Points farther than ``max_range_m`` [m] (3-D) from the node get free space's loss alone, without
    ITM: the caller's free-space reach of L_max, beyond which max(ITM, free space) exceeds L_max
    whatever the terrain."""
    node = np.asarray(node_m, dtype=float)
    xs, ys, zs = (np.asarray(a, dtype=float) for a in (x_m, y_m, z_m))
    node_agl = float(node[2] - grid.height_at(node[0], node[1], "z"))
    if not MIN_AGL_M <= node_agl <= MAX_AGL_M:
        raise LinkInputError(f"the node at {tuple(node)} is {node_agl:.1f} m above the ground, outside ITM's "
                             f"{MIN_AGL_M}-{MAX_AGL_M:.0f} m")
    gx, gy = np.meshgrid(xs, ys)
    ground = grid.height_at(gx, gy, "z")
    agl = zs[:, None, None] - ground[None]
    fly = (agl >= MIN_AGL_M) & (agl <= MAX_AGL_M)  # (level, y, x)
    distance = np.sqrt((gx - node[0]) ** 2 + (gy - node[1]) ** 2 + (zs[:, None, None] - node[2]) ** 2)
    itm = fly & (distance <= max_range_m)
    loss = np.full((len(zs), len(ys), len(xs)), np.nan)
    far = fly & ~itm
    loss[far] = free_space_loss_db(distance[far], config.f_mhz)
    column = itm.any(axis=0)
    if column.any():
        # the ground under a link does not depend on its height: one profile per lattice column
        index = np.full(column.shape, -1, dtype=np.int64)
        index[column] = np.arange(int(column.sum()))
        starts = np.column_stack([gx[column], gy[column], ground[column]])
        profiles = terrain_profiles(grid, starts, np.repeat(node[None], len(starts), axis=0),
                                    config.profile_spacing_m, quantity="elevation")
        for k, z in enumerate(zs):  # a level at a time: the profiles taken stay a level's size
            j, i = np.nonzero(itm[k])
            if not len(j):
                continue
            start = np.column_stack([gx[j, i], gy[j, i], np.full(len(j), z)])
            losses = link_losses(grid, start, np.repeat(node[None], len(j), axis=0), agl[k, j, i],
                                 np.full(len(j), node_agl), config, profiles=profiles.take(index[j, i]))
            loss[k, j, i] = losses.loss_db
    return CoverageMap(node, xs, ys, zs, loss)
