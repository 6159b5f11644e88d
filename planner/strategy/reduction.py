"""The incumbent's reduction: what no plan better than the incumbent can use, held fixed in the final
solve (an optimality cut: it removes only plans that cost at least the incumbent's J).

A plan of mission eta costs J >= gamma eta + A(eta), A the turns' bound on J_acc
(planner.bounds.turns; 0 where it is not known yet). So a plan cheaper than the incumbent J*
has eta <= E, the largest mission with gamma E + A(E) <= J*. Its tasks are then served under an
assignment whose least mission (planner.bounds.mission) is at most E, and under that assignment each
visit lies in its window (``visit_windows``, as the assignment probes use them). Held fixed in the
final solve:

- tasks__btask[p, t] = 0 where no such assignment gives task t to vehicle p (1 where all do),
- tasks__bwp[p, i, w] = 0 outside the union of vehicle p's windows for w over those assignments,
- tasks__bland[p, i] = 0 before the earliest landing, 1 from step E on, and eta <= E.

The incumbent satisfies all of it, so the final solve keeps it as its start, and HiGHS's bound over
the reduced model is a bound over every plan: those it removed cost at least J*. On mixed-fleet the
incumbent's 21-step mission leaves one assignment of 243.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass

from planner.bounds.mission import assignment_bounds, bounds_hold, visit_windows
from planner.bounds.turns import acceleration_lower_bound
from planner.model.clock import now
from planner.model.data import PlannerData
from planner.strategy.probes import window_holds

#: assignments past which the visit windows are not worked out (the assignment holds still apply)
MAX_WINDOW_ASSIGNMENTS = 64
#: wall seconds the turns' bound may take for all the missions not known yet (then its fallback,
#: still valid)
TURNS_S = 1.0


@dataclass
class Reduction:
    hold: list            # (Pyomo variable, value) pairs held for the final solve
    eta_max_steps: int    # E: no plan cheaper than the incumbent has a longer mission
    assignments: int      # assignments whose least mission is at most E

    def describe(self) -> str:
        return (f"incumbent's reduction: eta <= {self.eta_max_steps}, {self.assignments} assignment"
                f"{'s' if self.assignments != 1 else ''}, {len(self.hold)} binaries held")


def longest_useful_mission(data: PlannerData, incumbent: float, least_steps: int,
                           seconds: float = TURNS_S) -> int | None:
    """E: the largest mission of at least ``least_steps`` with gamma E + A(E) <= ``incumbent``; None
    where none has (the incumbent is below every plan's cost: a wrong input)."""
    gamma = data.scenario.gamma_finish
    stop_at = now() + seconds  # for all the missions together (the solve's clock); then only known bounds
    turns_bound = data.options.turn_bound_cut and bounds_hold(data)  # the turns' bound: no bound elsewhere
    best = None
    for eta in range(least_steps, data.n + 1):
        if gamma * eta > incumbent:
            break
        turns = 0.0  # J_acc >= 0 always
        if turns_bound:
            turns, _ = acceleration_lower_bound(data, eta, seconds=max(stop_at - now(), 0.0))
        if gamma * eta + turns <= incumbent:
            best = eta
    return best


def incumbent_reduction(built, incumbent: float) -> Reduction | None:
    """The holds for the final solve given the incumbent's objective (loaded in the model), or None
    where the mission bound is no bound here, nothing would be held, or the loaded plan breaks a hold
    (it never should: then nothing is held)."""
    m, data = built.model, built.data
    ranking = assignment_bounds(data)
    if not ranking.exhaustive or not bounds_hold(data):
        return None
    N = data.n
    least = max(int(m.tasks__eta.lb), ranking.least_eta_steps)
    E = longest_useful_mission(data, incumbent, least)
    if E is None:
        return None
    masks = ranking.masks_up_to(E)
    if len(masks) == 0:
        return None
    T = len(data.scenario.tasks)
    hold: dict = {}
    for p in data.vehicles:
        column = [int(mask) for mask in masks[:, p]]
        for t in range(T):
            served = [bool(mask >> t & 1) for mask in column]
            if not any(served):
                _put(hold, m.tasks__btask[p, t], 0)
            elif all(served):
                _put(hold, m.tasks__btask[p, t], 1)
        if len(masks) <= MAX_WINDOW_ASSIGNMENTS:
            windows = [visit_windows(data, p, tuple(t for t in range(T) if mask >> t & 1), E) for mask in set(column)]
            windows = [w for w in windows if w is not None]
            if not windows:
                return None
            for var, value in window_holds(m, data, p, _union(windows), E):  # as a probe holds them
                _put(hold, var, value)
        for i in range(E, N + 1):
            _put(hold, m.tasks__bland[p, i], 1)
    held = [(var, value) for var, value in hold.values() if not var.fixed]
    if not held or any(var.value is None or abs(var.value - value) > 1e-6 for var, value in held):
        return None
    return Reduction(held, E, len(masks))


def _union(windows: list[dict]) -> dict:
    """One window per waypoint (and "land") spanning each of ``windows``' (visit_windows' form)."""
    keys = {k for win in windows for k in win}
    return {k: (min(win[k][0] for win in windows if k in win), max(win[k][1] for win in windows if k in win))
            for k in keys}


def _put(hold: dict, var, value: int) -> None:
    hold[id(var)] = (var, value)  # Pyomo's variables do not hash: keyed by identity


@contextmanager
def holding_eta(m, reduction: Reduction):
    """eta's upper bound lowered to the reduction's E while the block runs (restored after)."""
    ub = m.tasks__eta.ub
    m.tasks__eta.setub(reduction.eta_max_steps if ub is None else min(reduction.eta_max_steps, ub))
    try:
        yield
    finally:
        m.tasks__eta.setub(ub)
