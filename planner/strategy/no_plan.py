"""What a solve that found no plan means: the scenario proved infeasible (and by what), or undecided
within the time limit; and which constraint group to relax first.

A plan of the model is a plan of every relaxation of it. So a relaxation that HiGHS proves infeasible
proves the scenario infeasible, and a relaxation with a plan names a constraint group that stands
between the scenario and a plan: the one to relax first. The units are those of
planner.model.diagnose (each one group, or a bundle of groups that depend on each other), left out
one at a time in :data:`ORDER` within the time the strategy kept for this
(:attr:`StrategyOptions.no_plan_share <planner.strategy.options.StrategyOptions>`), each by the
strategy's starts and HiGHS until its first plan.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace

from planner.model.clock import clock, now
from planner.model.data import PlannerData
from planner.model.highs import INFEASIBLE, SolveOptions
from planner.strategy.budget import Budget
from planner.strategy.options import StrategyOptions

#: the order in which units are left out: communication first (the data's deadline t_delay, the
#: links' reach and rates: what a scenario tightened on purpose most often misses), then its links
#: alone, the separation of the vehicles, the terrain, the no-fly zones, the loop's link shadows,
#: the speed limits
ORDER = ("communication", "connectivity", "collision", "terrain", "nofly", "shadows", "speed")
#: the least seconds one relaxation is given (none is tried with less left)
MIN_RELAXATION_S = 3.0
#: a relaxation's solve stops at its first plan: no shorter starts, no probes, no reduction (and no
#: explanation of its own)
FIRST_PLAN = StrategyOptions(improve_share=0.0, assignment_probes=False, incumbent_reduction=False, no_plan_share=0.0)


@dataclass
class NoPlanFinding:
    """``verdict``: "infeasible" (proved) or "undecided" (neither a plan nor a proof in the time);
    ``proved_by``: the model HiGHS proved infeasible (the whole one or a relaxation of it);
    ``relax_first``: the unit whose removal gave a plan (None if none did in its time), with its
    ``equations`` and the scenario's ``inputs`` (field = value) that shape it; ``attempted``: what the
    solve itself tried; ``tried``: per relaxation its unit, equations, outcome (plan, infeasible,
    undecided) and seconds."""

    verdict: str
    proved_by: str | None = None
    relax_first: str | None = None
    equations: str | None = None
    inputs: list[str] = field(default_factory=list)
    attempted: str = ""
    tried: list[dict] = field(default_factory=list)

    def as_dict(self) -> dict:
        return asdict(self)

    def lines(self) -> list[str]:
        """The finding in words, for the console and the report."""
        out = [f"infeasible, proved by {self.proved_by}" if self.verdict == "infeasible" else
               f"undecided within the time limit: {self.attempted}"]
        if self.relax_first is not None:
            out.append(f"relax first: {self.relax_first} {self.equations} (a plan exists without it); inputs: "
                       + "; ".join(self.inputs))
        if self.tried:
            out.append("relaxations tried: " + "; ".join(
                f"without {t['group']} {t['equations']}: {t['outcome']} ({t['seconds']:.1f} s)" for t in self.tried))
        elif self.verdict == "undecided":
            out.append("no relaxation tried: no time was left")
        return out


def explain_no_plan(data: PlannerData, status: str, budget: Budget, options: SolveOptions,
                    attempted: str, floor_s: float = 0.0) -> NoPlanFinding:
    """Leave the units out in :data:`ORDER` within what ``budget`` has left (each at least
    :data:`MIN_RELAXATION_S`, and half of what is left but for the last: the likeliest units first),
    until one gives a plan. ``status`` is the whole solve's (infeasible where HiGHS proved it);
    ``attempted`` says what the solve tried. In deterministic mode at least ``floor_s`` work seconds
    (the share kept for this: the work meter sees little of a root node without a plan, so the final
    solve may have overrun its work), within the time limit's promise in wall seconds."""
    from planner.model.diagnose import droppable_units, outcome, solve_without, unit_inputs  # it solves by the strategy

    finding = NoPlanFinding("infeasible" if status == INFEASIBLE else "undecided", attempted=attempted,
                            proved_by="HiGHS on the whole model (branch and bound)" if status == INFEASIBLE else None)
    units = list(droppable_units(data, ORDER))
    deadline = now() + max(budget.left(), floor_s if clock().deterministic else 0.0)
    for i, (label, groups, equations) in enumerate(units):
        left = 0.0 if clock().past_promise() else deadline - now()
        if left < MIN_RELAXATION_S:
            break
        seconds = left if i == len(units) - 1 else max(MIN_RELAXATION_S, 0.5 * left)
        budget.say(f"no plan: solving without {label} {equations} ({seconds:.0f} s)")
        t0 = now()
        relaxed = replace(options, time_limit_s=seconds, mip_gap=1.0, progress=False,
                          highs_options={**options.highs_options, "mip_max_improving_sols": 1})
        result = solve_without(data, label, groups, relaxed, FIRST_PLAN)
        feasible = outcome(result.status)
        finding.tried.append({"group": label, "equations": equations, "seconds": round(now() - t0, 2),
                              "outcome": {True: "plan", False: "infeasible", None: "undecided"}[feasible]})
        if feasible is False and finding.proved_by is None:
            # a relaxation without a plan: neither has the whole model
            finding.verdict, finding.proved_by = "infeasible", f"HiGHS on the model without {label} {equations} (a relaxation)"
        if feasible is True:
            finding.relax_first, finding.equations = label, equations
            finding.inputs = unit_inputs(label, data.scenario)
            break
    for line in finding.lines():
        budget.say(f"no plan: {line}")
    return finding
