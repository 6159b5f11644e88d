"""A regular terrain grid in the ENU frame, and the height queries over it."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import TerrainQueryError
from .frame import Box, EnuFrame

#: Quantities a grid holds: ENU up coordinate of the ground, or its height in the DEM's datum.
QUANTITIES = ("z", "elevation")


@dataclass(frozen=True)
class DemSource:
    """Where a terrain grid came from (for reports and audit)."""

    path: str
    crs_wkt: str | None
    vertical_datum: str
    filled_void_cells: int = 0


@dataclass(frozen=True, eq=False)
class TerrainGrid:
    """Ground heights on the nodes of a regular ENU grid.

    ``x_m`` (nx,) and ``y_m`` (ny,) are ascending node coordinates [m]; ``z_m`` and ``elevation_m``
    are (ny, nx) arrays indexed ``[iy, ix]``: the ground's ENU up coordinate [m] and its height in
    the DEM's vertical datum [m] (see :mod:`terrain.frame` for how they relate). Between nodes the
    surface is bilinear.
    """

    x_m: np.ndarray
    y_m: np.ndarray
    z_m: np.ndarray
    elevation_m: np.ndarray
    frame: EnuFrame
    source: DemSource = field(default_factory=lambda: DemSource("<memory>", None, "unspecified"))

    def __post_init__(self) -> None:
        shape = (len(self.y_m), len(self.x_m))
        for name in ("z_m", "elevation_m"):
            arr = getattr(self, name)
            if arr.shape != shape:
                raise ValueError(f"TerrainGrid.{name} has shape {arr.shape}, expected {shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"TerrainGrid.{name} holds {int((~np.isfinite(arr)).sum())} non-finite values")
        for name in ("x_m", "y_m"):
            axis = getattr(self, name)
            if len(axis) < 2 or not np.all(np.diff(axis) > 0):
                raise ValueError(f"TerrainGrid.{name} must hold at least 2 strictly ascending values")

    @property
    def box(self) -> Box:
        return Box(float(self.x_m[0]), float(self.x_m[-1]), float(self.y_m[0]), float(self.y_m[-1]))

    @property
    def shape(self) -> tuple[int, int]:
        return self.z_m.shape

    def values(self, quantity: str = "z") -> np.ndarray:
        if quantity not in QUANTITIES:
            raise ValueError(f"quantity {quantity!r} is not one of {QUANTITIES}")
        return self.z_m if quantity == "z" else self.elevation_m

    def height_at(self, x_m, y_m, quantity: str = "z") -> np.ndarray:
        """Bilinear ground height [m] at many ENU points (x, y) [m] at once.

        ``quantity`` is ``"z"`` (ENU up coordinate) or ``"elevation"`` (height in the DEM's datum).
        Points outside the grid raise :class:`TerrainQueryError` naming how many and the first one.
        """
        x, y = np.broadcast_arrays(np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float))
        values = self.values(quantity)
        tol = 1e-6
        outside = ~((x >= self.x_m[0] - tol) & (x <= self.x_m[-1] + tol)
                    & (y >= self.y_m[0] - tol) & (y <= self.y_m[-1] + tol))
        if outside.any():
            first = np.argwhere(outside)[0]
            raise TerrainQueryError(
                f"{int(outside.sum())} of {x.size} query points lie outside the terrain grid "
                f"x [{self.x_m[0]}, {self.x_m[-1]}] m, y [{self.y_m[0]}, {self.y_m[-1]}] m; "
                f"first at index {tuple(int(i) for i in first)}: "
                f"({float(x[tuple(first)])}, {float(y[tuple(first)])}) m")
        ix, fx = _cell_index(self.x_m, x)
        iy, fy = _cell_index(self.y_m, y)
        v00 = values[iy, ix]
        v01 = values[iy, ix + 1]
        v10 = values[iy + 1, ix]
        v11 = values[iy + 1, ix + 1]
        return (v00 * (1 - fx) * (1 - fy) + v01 * fx * (1 - fy)
                + v10 * (1 - fx) * fy + v11 * fx * fy)


def _cell_index(axis: np.ndarray, coord: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index of the cell left of ``coord`` on ``axis`` and the fraction [0, 1] across it.

    On a uniform axis (every grid a DEM gives) the index is arithmetic, a few times faster than the
    binary search a non-uniform axis needs; a point on a node may fall on either side of it, which
    changes nothing (the fraction is then 0 or 1 and the surface continuous)."""
    step = (axis[-1] - axis[0]) / (len(axis) - 1)
    if np.allclose(np.diff(axis), step, rtol=0.0, atol=1e-9 * max(abs(step), 1.0)):
        idx = np.clip(np.floor((coord - axis[0]) / step).astype(np.int64), 0, len(axis) - 2)
    else:
        idx = np.clip(np.searchsorted(axis, coord, side="right") - 1, 0, len(axis) - 2)
    frac = np.clip((coord - axis[idx]) / (axis[idx + 1] - axis[idx]), 0.0, 1.0)
    return idx, frac
