"""Terrain profiles between many pairs of 3-D points, the input of the radio model (ITM)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import TerrainInputError
from .grid import TerrainGrid


@dataclass(frozen=True, eq=False)
class Profiles:
    """Terrain profiles of ``n`` links, stored ragged.

    Link ``k``'s ground heights [m] are ``heights_m[offsets[k]:offsets[k + 1]]``, from the first point
    to the second, at the uniform spacing ``spacing_m[k]`` [m]; there are ``n_intervals[k]`` intervals,
    so the horizontal distance is ``n_intervals[k] * spacing_m[k]`` (as ITM reads a profile).
    ``start_agl_m`` and ``end_agl_m`` are each end point's height above the ground below it [m].
    """

    offsets: np.ndarray
    heights_m: np.ndarray
    spacing_m: np.ndarray
    distance_m: np.ndarray
    start_agl_m: np.ndarray
    end_agl_m: np.ndarray

    def __len__(self) -> int:
        return len(self.spacing_m)

    @property
    def n_intervals(self) -> np.ndarray:
        return np.diff(self.offsets) - 1

    def heights(self, k: int) -> np.ndarray:
        return self.heights_m[self.offsets[k]:self.offsets[k + 1]]

    def take(self, links) -> "Profiles":
        """The profiles of ``links`` (indices, repeats allowed), in that order."""
        links = np.asarray(links, dtype=np.int64)
        lengths = np.diff(self.offsets)[links]
        offsets = np.concatenate([[0], np.cumsum(lengths)])
        within = np.arange(offsets[-1]) - np.repeat(offsets[:-1], lengths)
        heights = self.heights_m[np.repeat(self.offsets[links], lengths) + within]
        return Profiles(offsets=offsets, heights_m=heights, spacing_m=self.spacing_m[links],
                        distance_m=self.distance_m[links], start_agl_m=self.start_agl_m[links],
                        end_agl_m=self.end_agl_m[links])

    def pfl(self, k: int) -> list[float]:
        """Link ``k`` as ITM's ``pfl`` list: [intervals, spacing m, elevations m ...]."""
        return [float(self.n_intervals[k]), float(self.spacing_m[k]), *map(float, self.heights(k))]


def terrain_profiles(grid: TerrainGrid, start_xyz_m, end_xyz_m, spacing_m: float,
                     quantity: str = "elevation") -> Profiles:
    """Sample the ground between many pairs of ENU points at (at most) ``spacing_m`` [m].

    ``start_xyz_m`` and ``end_xyz_m`` are (n, 3) arrays of ENU points [m]. Each profile has
    ``ceil(d / spacing_m)`` equal intervals (at least one) over the horizontal distance d, so its
    spacing is at most ``spacing_m``. Heights are ``quantity``: ``"elevation"`` (height in the DEM's
    datum, what ITM expects, since ITM models the earth's curvature itself) or ``"z"`` (ENU up).
    """
    start = np.atleast_2d(np.asarray(start_xyz_m, dtype=float))
    end = np.atleast_2d(np.asarray(end_xyz_m, dtype=float))
    if start.shape != end.shape or start.ndim != 2 or start.shape[1] != 3:
        raise ValueError(f"start and end points must be (n, 3) arrays of the same shape, got "
                         f"{start.shape} and {end.shape}")
    if not (np.isfinite(spacing_m) and spacing_m > 0):
        raise TerrainInputError(f"profile spacing {spacing_m!r} m must be a positive number")
    delta = end[:, :2] - start[:, :2]
    distance = np.hypot(delta[:, 0], delta[:, 1])
    n_int = np.maximum(1, np.ceil(distance / spacing_m - 1e-9)).astype(np.int64)
    offsets = np.concatenate([[0], np.cumsum(n_int + 1)])
    link = np.repeat(np.arange(len(n_int)), n_int + 1)
    frac = (np.arange(offsets[-1]) - offsets[link]) / n_int[link]
    xs = start[link, 0] + frac * delta[link, 0]
    ys = start[link, 1] + frac * delta[link, 1]
    heights = grid.height_at(xs, ys, quantity)
    ground_start = grid.height_at(start[:, 0], start[:, 1], "z")
    ground_end = grid.height_at(end[:, 0], end[:, 1], "z")
    return Profiles(offsets=offsets, heights_m=heights, spacing_m=distance / n_int,
                    distance_m=distance, start_agl_m=start[:, 2] - ground_start,
                    end_agl_m=end[:, 2] - ground_end)
