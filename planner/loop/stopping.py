"""When the R_con loop (Section 4.1) stops, and with which status.

The loop ends when no data-carrying link exceeds L_max (``converged``), at the iteration limit
(``iteration_limit``), when a radius cannot shrink further (``r_con_exhausted``), when a violation it
had fixed comes back (``oscillating``, with the links that did) or when the MILP has no plan
(``infeasible`` when proven, else ``no_plan``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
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


def kept_failing(history: list[list[dict]], fixed_nodes=()) -> list[dict]:
    """What a loop that stopped without converging kept failing on: per pair whose link was violated
    at the last iteration, the iterations it was violated in, its steps, the rules that handled it
    (paper, itm: R_con; shadow: a base station's link shadow) and the region it failed in, the
    bounding box [m] of the pair's vehicle end(s) at those steps (``position_a_m`` and ``position_b_m``
    of planner.loop.plan_links.tighten_plan_links' changes; ``fixed_nodes``, the base stations, are
    no part of it); most iterations first."""
    last = {(c["node_a"], c["node_b"]) for c in history[-1]} if history else set()
    out = []
    for a, b in sorted(last):
        rows = [(k, c) for k, changes in enumerate(history, start=1) for c in changes
                if (c["node_a"], c["node_b"]) == (a, b)]
        ends = [c[f"position_{e}_m"] for _, c in rows for e in ("a", "b") if c.get(f"position_{e}_m") is not None
                and c[f"node_{e}"] not in fixed_nodes]
        region = None
        if ends:
            arr = np.asarray(ends, dtype=float)
            region = {axis: [round(float(arr[:, i].min()), 1), round(float(arr[:, i].max()), 1)]
                      for i, axis in enumerate(("x_m", "y_m", "z_m"))}
        out.append({"node_a": a, "node_b": b, "iterations": sorted({k for k, _ in rows}),
                    "steps": sorted({int(c["step"]) for _, c in rows}),
                    "rules": sorted({c.get("rule", "paper") for _, c in rows}), "region_m": region})
    return sorted(out, key=lambda r: (-len(r["iterations"]), r["node_a"], r["node_b"]))


def kept_failing_text(rows: list[dict]) -> str:
    """One line: the pair that failed most and where."""
    if not rows:
        return "no link was violated at the last iteration"
    r = rows[0]
    where = ""
    if r["region_m"]:
        g = r["region_m"]
        where = (f" in x {g['x_m'][0]:.0f}..{g['x_m'][1]:.0f} m, y {g['y_m'][0]:.0f}..{g['y_m'][1]:.0f} m, "
                 f"z {g['z_m'][0]:.0f}..{g['z_m'][1]:.0f} m")
    more = f" (and {len(rows) - 1} other pair(s))" if len(rows) > 1 else ""
    return (f"{r['node_a']}-{r['node_b']} kept failing: violated in iteration(s) {r['iterations']} at step(s) "
            f"{r['steps']}{where}, handled by {', '.join(r['rules'])}{more}")


def no_plan_status(solver_status: str) -> str:
    """The loop's status when an iteration's solve gave no plan."""
    return "infeasible" if solver_status == "infeasible" else "no_plan"
