"""The terrain rows (17)-(24) of a model switched off except at chosen (vehicle, step) pairs: a
relaxation of the model that an assignment probe (planner.strategy.probes) solves first, adding the
rows back only where its plan went below the TIN.

Every row of the terrain group belongs to one vehicle p and step i (its index starts with (p, i)),
and the group has no row across steps, so leaving out the rows of some pairs leaves a model whose
feasible set contains the full model's: where it is infeasible, so is the full model. Where its plan
clears the TIN + d_TIN at every step, the plan's positions satisfy (17)-(24) with the triangle under
each one, so HiGHS's completion on the full model (positions held) is a check, not a search.

Why lazily: on the generated small-024 the model without any terrain found a 14-step plan (the
mission bound) in 17-23 s, but that plan flew through the hills, the trajectory LP could not lift it
at the same timing, and the full probe needed about 90 s more. Most of a plan's steps clear the
terrain by themselves; the rows at the few that do not cost HiGHS far less than every step's.
"""

from __future__ import annotations

from contextlib import contextmanager

import numpy as np
import pyomo.environ as pyo

#: metres below the TIN + d_TIN a probe's position may lie and still count as clear (HiGHS's
#: feasibility tolerance on (24) is 1e-6 of the row; the completion on the full model checks it)
BELOW_GROUND_TOLERANCE_M = 1e-3
#: steps on either side of a position below the TIN whose rows are added with it (the plan pushed up
#: at one step tends to dip at its neighbours instead; one round each way saves a probe)
NEIGHBOUR_STEPS = 1


class LazyTerrain:
    """The terrain rows of ``built``'s model, by (vehicle, step), to be switched off and on."""

    def __init__(self, built):
        self.built = built
        self.rows: dict[tuple[int, int], list] = {}
        for con in built.model.component_objects(pyo.Constraint, active=True):
            if con.name.startswith("terrain__"):
                for index, row in con.items():
                    self.rows.setdefault(tuple(index[:2]), []).append(row)

    def rows_outside(self, pairs) -> list:
        """The active terrain rows of every (vehicle, step) outside ``pairs``: those a relaxed probe
        leaves out (:func:`deactivated`, or freed in HiGHS alone by planner.model.highs.HighsSession's
        ``free_rows``)."""
        return [row for key, rows in self.rows.items() if key not in pairs for row in rows if row.active]

    def below_ground(self) -> set[tuple[int, int]]:
        """The (vehicle, step) pairs whose position in the model lies below the TIN + d_TIN (24)."""
        m, data = self.built.model, self.built.data
        keys = sorted(self.rows)
        if not keys:
            return set()
        pos = np.array([[m.vehicle__pos[p, i, d].value or 0.0 for d in range(3)] for p, i in keys])
        ground_m = data.tin.height_at(pos[:, 0], pos[:, 1]) + data.scenario.terrain_clearance_m
        return {key for key, z, g in zip(keys, pos[:, 2], ground_m) if z < g - BELOW_GROUND_TOLERANCE_M}

    def widened(self, pairs) -> set[tuple[int, int]]:
        """``pairs`` with their NEIGHBOUR_STEPS neighbours of the same vehicle (those that have rows)."""
        out = set()
        for p, i in pairs:
            out.update(key for k in range(-NEIGHBOUR_STEPS, NEIGHBOUR_STEPS + 1) if (key := (p, i + k)) in self.rows)
        return out


def lazy_terrain(built) -> LazyTerrain | None:
    """``built``'s terrain rows (:class:`LazyTerrain`), or None where its model has no terrain group."""
    if "terrain" not in built.groups:
        return None
    return LazyTerrain(built)


@contextmanager
def deactivated(rows):
    """The model with the constraint ``rows`` deactivated; active again after (also on an exception)."""
    for row in rows:
        row.deactivate()
    try:
        yield
    finally:
        for row in rows:
            row.activate()
