"""Errors and warnings of the terrain stage, and the base of every error dtnplan reports.

:class:`DtnplanError` is the one base of the project's errors (terrain's, propagation's, the
scenario's, the solver's, the exports' and the command line's): the ``dtnplan`` command catches it
and prints its message, while any other exception is a bug and keeps its traceback. It lives here
because the terrain stage is the lowest layer: every other package may import it, it imports none.

Every error subclasses both its stage's base and a builtin exception (ValueError, OSError, ...), so
callers can catch either; each carries the file (where there is one) and says what is wrong with it.
"""

from __future__ import annotations

from pathlib import Path


class DtnplanError(Exception):
    """Base class of every error dtnplan reports to its user (bad input, a file that cannot be read,
    a solve that cannot run): the message says what is wrong and where."""


class DiskFullError(DtnplanError, OSError):
    """A write that the file system refused for want of room (no space left, a file-size limit, a
    quota): names the file and the folder's free space; the partial file was removed."""


class TerrainError(DtnplanError):
    """Base class of every terrain-stage error."""

    def __init__(self, message: str, *, path: str | Path | None = None) -> None:
        self.path = None if path is None else str(path)
        super().__init__(f"{self.path}: {message}" if self.path else message)


class DemReadError(TerrainError, OSError):
    """The DEM file is missing, unreadable or not a raster."""


class DemCrsError(TerrainError, ValueError):
    """The DEM has no usable coordinate reference system."""


class DemCoverageError(TerrainError, ValueError):
    """The requested ENU box is not covered by the DEM.

    ``missing_box_m`` is the ENU bounding box (x_min, x_max, y_min, y_max) [m] of the grid nodes
    that fall outside the raster, ``missing_fraction`` their share of all nodes.
    """

    def __init__(self, message: str, *, path=None, missing_box_m=None, missing_fraction=None):
        self.missing_box_m = missing_box_m
        self.missing_fraction = missing_fraction
        super().__init__(message, path=path)


class DemNodataError(TerrainError, ValueError):
    """The DEM has more nodata inside the box than may be filled.

    ``void_box_m`` is the ENU bounding box [m] of the affected grid nodes, ``void_cells`` the number
    of nodata raster cells that the box needs.
    """

    def __init__(self, message: str, *, path=None, void_box_m=None, void_cells=None):
        self.void_box_m = void_box_m
        self.void_cells = void_cells
        super().__init__(message, path=path)


class TerrainInputError(TerrainError, ValueError):
    """A terrain parameter that cannot be used (an origin off the Earth, an empty box, a cell size or
    TIN budget out of range)."""


class TerrainQueryError(TerrainError, ValueError):
    """A height or profile query asked for points outside the terrain grid."""


class VoidFilledWarning(UserWarning):
    """Some nodata cells inside the box were filled by interpolation (the message says how many)."""
