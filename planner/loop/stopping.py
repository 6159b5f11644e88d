"""When the R_con loop (Section 4.1) stops, and with which status.

The loop ends when no data-carrying link exceeds L_max (``converged``), at the iteration limit
(``iteration_limit``), when a radius cannot shrink further (``r_con_exhausted``), when a violation it
had fixed comes back (``oscillating``, with the links that did) or when the MILP has no plan
(``infeasible`` when proven, else ``no_plan``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import pandas as pd

from planner.loop.tightening import reintroduced_violations

STATUSES = ("converged", "iteration_limit", "r_con_exhausted", "oscillating", "infeasible", "no_plan")
#: the statuses of a loop that ended with a plan (the command's exit status 0)
WITH_PLAN = ("converged", "iteration_limit", "r_con_exhausted", "oscillating")


@dataclass(frozen=True)
class LoopDecision:
    status: str | None                 # None: go on with the next iteration
    oscillation: list[dict] = field(default_factory=list)  # the links that came back (planner.loop.tightening)

    @property
    def stop(self) -> bool:
        return self.status is not None


def loop_status(history: list[list[dict]]) -> LoopDecision:
    """The decision after an iteration that gave a plan. ``history`` holds every iteration's R_con
    changes so far (planner.loop.tightening.tighten_r_con's rows as dicts: node_a, node_b, step, exhausted, ...),
    the last one this iteration's."""
    changes = history[-1]
    if not changes:
        return LoopDecision("converged")
    if any(c["exhausted"] for c in changes):
        return LoopDecision("r_con_exhausted")
    # a link that fell in a link shadow is fixed in space, for every step: only R_con's changes can come back
    back = reintroduced_violations([pd.DataFrame([c for c in h if c.get("rule") != "shadow"],
                                                 columns=["node_a", "node_b", "step"]) for h in history])
    if back:
        return LoopDecision("oscillating", back)
    return LoopDecision(None)


def no_plan_status(solver_status: str) -> str:
    """The loop's status when an iteration's solve gave no plan."""
    return "infeasible" if solver_status == "infeasible" else "no_plan"
