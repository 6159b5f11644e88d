"""Position constraints, eqs. (10)-(12) in [GJ], Section 3.5.

The box is imposed as variable bounds on the positions (see ``vehicle__pos``), tightened further by the
reachable sets when that option is on; this group adds the check that the bounds are not empty.
"""

from __future__ import annotations

import numpy as np

from planner.scenario.schema import ScenarioError


def add_box(m, data) -> None:
    b = data.position_bounds
    bad = (b[..., 0] > b[..., 1] + 1e-9)
    if bad.any():
        p, i, d = (int(v) for v in np.argwhere(bad)[0])
        raise ScenarioError(f"vehicle {data.scenario.vehicles[p].name!r} cannot satisfy the box (10)-(12) on axis "
                            f"{'xyz'[d]} at step {i}: it cannot reach the box or the landing site in time",
                            field=f"vehicles[{p}].initial_position_m", value=data.scenario.vehicles[p].initial_position_m)
