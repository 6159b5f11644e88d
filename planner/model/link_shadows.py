"""Link shadows: regions from which a vehicle's link to one base station cannot carry data.

Over real terrain a base station's coverage has holes: behind a knoll or a ridge the path loss
exceeds L_max however short the link. A shadow is such a region as a vertical prism over a convex
polygon (counter-clockwise x, y [m]) between two heights [m], found by the radio loop from the
station's coverage map (planner.loop.shadows). The model keeps a vehicle out of every shadow of base
b at every step where its link to b carries data (planner.model.constraints.shadows): Section 3.5's
unions of convex sets, made conditional on the link binary of (57).
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from planner.model.prisms import inside_prism, prism_faces


class LinkShadow(BaseModel):
    """A region (a prism over a convex polygon) whose links to ``base`` exceed L_max."""

    model_config = ConfigDict(extra="forbid", frozen=True, use_attribute_docstrings=True)

    base: str
    """the base station's name"""
    polygon_m: list[tuple[float, float]] = Field(min_length=3)
    """a convex polygon, counter-clockwise x, y [m]"""
    z_min_m: float
    """the prism's lowest height [m]"""
    z_max_m: float
    """the prism's highest height [m]: above it the coverage map found the links within L_max"""
    found: dict = Field(default_factory=dict)
    """where the loop found it: iteration, step, vehicle, position [m], loss [dB] (for the audit)"""

    def faces(self) -> list[tuple[np.ndarray, float]]:
        return prism_faces(self.polygon_m, self.z_min_m, self.z_max_m)

    def contains(self, point_m, margin_m: float = 0.0) -> bool:
        """Whether the point (x, y, z) [m] lies inside the prism grown by ``margin_m``."""
        return inside_prism(self.faces(), point_m, margin_m)

    def bounding_box(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) corners [m] of the prism's axis-aligned box."""
        xy = np.asarray(self.polygon_m, dtype=float)
        return (np.array([*xy.min(axis=0), self.z_min_m]), np.array([*xy.max(axis=0), self.z_max_m]))


def shadows_of(shadows, base: str) -> list[LinkShadow]:
    """The shadows of one base station."""
    return [s for s in shadows if s.base == base]
