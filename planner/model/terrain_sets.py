"""Which TIN triangles the anti-grounding constraints (17)-(24) of [GJ] need at each vehicle and step,
and the binary code that chooses one of them.

A vehicle's horizontal position at step i lies in its position bounds' rectangle (PlannerData.position_bounds:
the box (10)-(11), what it can reach from its start and what still reaches the landing cube), so only
the triangles that meet that rectangle can hold it: the model over them alone has the same feasible
positions as the paper's over the whole TIN. Early and late steps of a long mission, and a large TIN,
leave most triangles out.

The choice of one triangle (22) among T_pi of them is coded in ceil(log2 T_pi) binaries (a
logarithmic encoding of the one-hot choice, after Vielma & Nemhauser 2011): the paper's one-hot
weights b_t stay, as continuous variables, and bit j equals the sum of b_t over the triangles whose
code has a 1 in place j. With every bit integral the weights sit on the one triangle of that code
(the codes are distinct), so b is one-hot again; the LP relaxation is the paper's (any b of the
simplex gives bits in [0, 1]). The codes follow a Morton (Z-order) curve of the triangles' centroids,
so the highest bit splits the triangles into two halves in space, the next into quarters: branching
on a bit chooses a region, not one triangle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from terrain.tin import Tin

#: the encodings of the triangle choice: "log" (ceil(log2 T) binaries per vehicle and step) or "one-hot"
#: (the paper's, one binary per triangle, vehicle and step)
ENCODINGS = ("log", "one-hot")


@dataclass(frozen=True)
class TriangleSet:
    """The triangles (indices into the TIN, in Morton order) one vehicle's step needs, their vertices,
    and the bits of each triangle's code (rank in that order), (len(triangles), n_bits) of 0/1."""

    triangles: np.ndarray
    vertices: np.ndarray
    codes: np.ndarray

    @property
    def n_bits(self) -> int:
        return self.codes.shape[1]


def morton_order(tin: Tin) -> np.ndarray:
    """The TIN's triangle indices sorted along the Z-order curve of their centroids."""
    centroid = tin.vertices_m[tin.triangles][:, :, :2].mean(axis=1)
    lo, span = centroid.min(axis=0), np.ptp(centroid, axis=0)
    cells = np.floor((centroid - lo) / np.where(span > 0, span, 1.0) * 65535).astype(np.uint64)
    key = np.zeros(len(centroid), dtype=np.uint64)
    for bit in range(16):
        for axis in range(2):
            key |= ((cells[:, axis] >> np.uint64(bit)) & np.uint64(1)) << np.uint64(2 * bit + axis)
    return np.argsort(key, kind="stable")


def ordered_boxes(tin: Tin, order: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The (lower, upper) xy corners [m] of the bounding boxes of the triangles of ``order``, (T, 2) each."""
    corners = tin.vertices_m[tin.triangles[order]][:, :, :2]
    return corners.min(axis=1), corners.max(axis=1)


def triangles_meeting(tin: Tin, order: np.ndarray, x_lo_m: float, x_hi_m: float, y_lo_m: float,
                      y_hi_m: float, boxes=None) -> np.ndarray:
    """The triangles of ``order`` whose bounding box meets the rectangle (a superset of those that
    meet it, so no position in the rectangle loses its triangle). ``boxes``: :func:`ordered_boxes`,
    where made once for many rectangles (2 160 of them over 8 315 triangles took 7 s made each time)."""
    lo, hi = boxes if boxes is not None else ordered_boxes(tin, order)
    meets = (lo[:, 0] <= x_hi_m) & (hi[:, 0] >= x_lo_m) & (lo[:, 1] <= y_hi_m) & (hi[:, 1] >= y_lo_m)
    return order[meets]


def triangle_set(tin: Tin, triangles: np.ndarray, encoding: str) -> TriangleSet:
    """The set's vertices and codes: ceil(log2 T) bits for "log", none for "one-hot"."""
    n_bits = math.ceil(math.log2(len(triangles))) if encoding == "log" and len(triangles) > 1 else 0
    rank = np.arange(len(triangles))
    codes = ((rank[:, None] >> np.arange(n_bits)[None, :]) & 1).astype(np.int8)
    vertices = np.unique(tin.triangles[triangles].ravel())
    return TriangleSet(triangles=triangles, vertices=vertices, codes=codes)
