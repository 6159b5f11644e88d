"""Assignment probes: prove that no plan lands by step E, one task assignment at a time.

Every plan with eta <= E serves the tasks under some assignment (41)-(42), and under it each visit
lies in the window the relaxation of planner.bounds.mission allows (``visit_windows``). So for each
assignment whose least mission is at most E, the model is solved for feasibility with that assignment
fixed, the visit binaries outside their windows fixed to 0 and every vehicle landed from step E on.
If every such probe is infeasible, eta >= E + 1 is a valid inequality; a probe that finds a plan has
found a mission of at most E steps (the values stay in the model as the next start). The communication
constraints stay in, so the probes see what the relaxation cannot: a relay needed where none can be.

A probe asks for feasibility only, so it minimises eta alone (fixed by the landings it holds) instead
of the model's objective: HiGHS finds plans at the bound far sooner so (docs/results.md).

**Terrain-free first** (``terrain_free``, since 2026-12-24): each probe is first solved on the model
without the terrain (17)-(24), a relaxation: where HiGHS proves it infeasible, so is the probe. Where
it finds a plan, the trajectory LP re-plans the plan's positions over the terrain for the same visits,
landings and links (planner.strategy.polish) and HiGHS completes them on the full model: a plan of the
scenario, landed by E. **Lazily** (since 2026-12-24, planner.strategy.lazy_terrain): where that
re-planning fails, the probe is solved again with the terrain rows of the steps where its plan went
below the TIN (and their neighbours), still a relaxation, until a plan clears the terrain or
``LAZY_TERRAIN_ROUNDS`` are spent; on small-024 a 14-step plan (the bound) so took 48.5 s where
the full probe after the terrain-free one took 115 s. Only where none decides does the full probe
get the time that is left.
Without the terrain's binaries HiGHS decides in seconds what it did not in tens: on the generated
small-011 the 23-step plan (the mission bound, so optimal) took 1.8 s + 1.9 s, against 30.7 s for the
full probe (its 120 s solve had stopped at 24 steps, 4.0 %); on small-007 a 23-step plan in 16 s
where the full probe found none in 30 s (the solve had stopped at 28 steps, 18.3 %).
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass

import pyomo.environ as pyo

from planner.bounds.mission import assignment_bounds, bounds_hold, visit_windows
from planner.model.clock import now
from planner.model.highs import SolveOptions, solve_model
from planner.strategy.candidate import candidate_from_values
from planner.strategy.completion import complete_candidate
from planner.strategy.lazy_terrain import deactivated, lazy_terrain
from planner.strategy.polish import polish

#: solves of one probe with terrain rows added where its plan went below the TIN, at most, before the
#: full probe gets the time left (planner.strategy.lazy_terrain)
LAZY_TERRAIN_ROUNDS = 6
#: seconds a probe is started with at least: HiGHS's presolve and root LP run to their first limit
#: check before a work meter can stop them (several seconds on a four-UAV model), and on four-014
#: ten probes given 1.7 s each were charged 3-5 s each after their runs, past the time limit
MIN_PROBE_S = 5.0


@dataclass
class ProbeOutcome:
    mission_steps: int      # E: "no plan lands by E" or "a plan lands by E"
    outcome: str            # "infeasible" (all assignments), "plan", or "unknown"
    probes: int
    seconds: float


def probe_assignment(built, assignment, land_by: int, time_limit_s: float, relaxed=None, on_session: bool = False):
    """Feasibility of ``built``'s model with ``assignment`` fixed and every vehicle landed by step
    ``land_by``: "infeasible", "plan" (loaded into the model) or "unknown". Unfixes after. With
    ``relaxed`` (the model's terrain rows: planner.strategy.lazy_terrain) the probe is solved first
    without the terrain, and again with the rows of the steps its plan went below the TIN, until a
    plan clears it (module docstring). ``on_session``: on the strategy's one translation of the model
    (:func:`_probe`)."""
    if relaxed is None:
        return _probe(built, assignment, land_by, time_limit_s, on_session=on_session)
    before = [(var, var.value) for var in built.model.component_data_objects(pyo.Var)]
    outcome = _lazy_probe(built, assignment, land_by, time_limit_s, relaxed, on_session)
    if outcome != "plan":  # a relaxed plan that did not complete is no start for the full model
        for var, value in before:
            var.set_value(value, skip_validation=True)
    return outcome


def _lazy_probe(built, assignment, land_by, time_limit_s, relaxed, on_session):
    """:func:`probe_assignment` with the terrain rows added lazily."""
    t0 = now()
    held: set = set()  # the (vehicle, step) pairs whose terrain rows are in
    for _ in range(LAZY_TERRAIN_ROUNDS):
        left = time_limit_s - (now() - t0)
        if left < 1.0:
            return "unknown"
        outcome = _probe(built, assignment, land_by, left, leave_out=relaxed.rows_outside(held), on_session=on_session)
        if outcome == "infeasible":  # a relaxation of the probe: the probe is infeasible too
            return "infeasible"
        if outcome != "plan":
            break
        below = relaxed.below_ground()
        if _completed_over_terrain(built, time_limit_s - (now() - t0), clear=not below):
            return "plan"
        if not below - held:
            break  # the rows are all in and its plan still fails the completion: the full probe decides
        held |= relaxed.widened(below)
    left = time_limit_s - (now() - t0)
    return _probe(built, assignment, land_by, left, on_session=on_session) if left >= 1.0 else "unknown"


def _completed_over_terrain(built, time_limit_s: float, clear: bool) -> bool:
    """The plan a relaxed probe left in ``built``'s model, its positions re-planned over the terrain
    by the trajectory LP (its links held, then free), or held as they are where they ``clear`` the
    terrain already, and completed by HiGHS on the full model within ``time_limit_s``: True where that
    gives a plan (loaded into the model)."""
    values = {var.name: var.value for var in built.model.component_data_objects(pyo.Var) if var.value is not None}
    deadline = now() + time_limit_s
    tries = [lambda: candidate_from_values(built.data, values)] if clear else []
    tries += [lambda hold=hold: polish(built.data, values, hold_links=hold) for hold in (True, False)]
    for candidate_of in tries:
        candidate = candidate_of()
        left = deadline - now()
        if candidate is not None and left >= 1.0 and complete_candidate(built, candidate, left).has_plan:
            return True
    return False


def _probe(built, assignment, land_by: int, time_limit_s: float, leave_out=(), on_session: bool = False):
    """:func:`probe_assignment` on one model, the terrain rows ``leave_out`` left out (a relaxation).
    Translated anew with the holds fixed (HiGHS presolves the fixed columns away), or ``on_session``
    on the strategy's HiGHS session (planner.model.highs.HighsSession: the model translated once; the
    holds by column bounds, the rows freed and eta's cost for that run only): no translation, which
    is most of a proof's few seconds on a four-UAV model (module docstring). The model's values are
    kept where no plan is found."""
    m, data = built.model, built.data
    holds: dict[int, tuple] = {}
    for p in data.vehicles:
        windows = visit_windows(data, p, assignment[p], land_by)
        if windows is None:
            return "infeasible"
        pairs = [(m.tasks__btask[p, t], 1 if t in assignment[p] else 0) for t in range(len(data.scenario.tasks))]
        for var, value in pairs + list(window_holds(m, data, p, windows, land_by)):
            if not var.fixed:
                holds.setdefault(id(var), (var, value))
    before = [(var, var.value) for var, _ in holds.values()]
    options = SolveOptions(time_limit_s=time_limit_s, mip_gap=1.0, progress=False,
                           highs_options={"mip_max_improving_sols": 1})
    if on_session:
        result = built.session().solve(options, hold=list(holds.values()), sync=[m.tasks__eta],
                                       free_rows=leave_out, costs=[(m.tasks__eta, 1.0)])
    else:
        result = _translated_probe(m, list(holds.values()), leave_out, options)
    if not result.has_plan:  # the start's values stay for the next solve
        for var, value in before:
            var.set_value(value, skip_validation=True)
    if result.status == "infeasible":
        return "infeasible"
    return "plan" if result.has_plan else "unknown"


def _translated_probe(m, holds, leave_out, options: SolveOptions):
    """A probe's solve on the model translated anew: ``holds`` fixed, ``leave_out`` deactivated, eta
    as the objective; all as before after."""
    for var, value in holds:
        var.fix(value)
    try:
        with deactivated(leave_out), _feasibility_objective(m):
            return solve_model(m, options)
    finally:
        for var, _ in holds:
            var.unfix()


def window_holds(m, data, p: int, windows: dict, land_by: int):
    """(binary, value) pairs no plan landing by ``land_by`` within ``windows`` (``visit_windows``'
    form) can break: vehicle p's visits of each waypoint outside its window held at 0 (every step
    for a waypoint without one), its landing at 0 before the earliest landing step and at 1 from
    ``land_by`` on."""
    N = data.n
    for w in data.waypoints:
        lo, hi = windows.get(w.index, (N + 1, -1))
        for i in range(1, N + 1):
            if not lo <= i <= hi:
                yield m.tasks__bwp[p, i, w.index], 0
    earliest, _ = windows["land"]
    for i in range(1, N + 1):
        if i < earliest:
            yield m.tasks__bland[p, i], 0
        elif i >= land_by:
            yield m.tasks__bland[p, i], 1


@contextmanager
def _feasibility_objective(m):
    """The model minimising eta alone while a probe runs (module docstring); its objective after."""
    m.objective.deactivate()
    m.probes__objective = pyo.Objective(expr=m.tasks__eta, sense=pyo.minimize)
    try:
        yield
    finally:
        m.del_component(m.probes__objective)
        m.objective.activate()


def probe_missions(built, below: int, time_limit_s: float, probe_time_limit_s: float, say=None,
                   first_probe_s: float | None = None, terrain_free: bool = False,
                   others_time_s: float | None = None, proofs_on_session: bool = False):
    """Raise the model's lower bound on eta from the mission bound towards ``below`` (an incumbent's
    eta) by assignment probes, within ``time_limit_s``. Returns the outcomes, one per E tried;
    ``say`` (a callable taking a line) reports each. The first probe at each E (the least mission's
    assignment) may get ``first_probe_s`` instead of ``probe_time_limit_s``: where the incumbent
    is far above the bound, a plan at the bound is worth more than proofs one assignment at a time.
    With ``terrain_free`` each probe is tried without the terrain first (module docstring).
    ``others_time_s`` caps the seconds of the probes other than the first at each E, in all (each
    translates the model anew: several wall seconds on a four-UAV model, most of a 5 s probe), unless
    ``proofs_on_session``: those run on the strategy's one translation (:func:`_probe`)."""
    t0 = now()
    m, data = built.model, built.data
    bounds = assignment_bounds(data)
    outcomes = []
    if not bounds.exhaustive or not bounds_hold(data):
        return outcomes  # too many to prove anything one at a time, or the ranking is no bound here
    E = max(int(m.tasks__eta.lb), bounds.least_eta_steps)
    relaxed = lazy_terrain(built) if terrain_free else None
    others_left_s = float("inf") if others_time_s is None else float(others_time_s)
    while E < below:
        tried, result = 0, "infeasible"
        tE = now()
        for bound in bounds:
            if bound.eta_steps > E:
                break
            first = not tried
            left = time_limit_s - (now() - t0)
            if not first:
                left = min(left, others_left_s)
            if left < min(probe_time_limit_s, MIN_PROBE_S):
                result = "unknown"
                break
            # the first assignment at each E: where the E below it was proved infeasible (often in
            # seconds), the time for a plan at the bound goes to the next E (small-007: 22 proved in 3 s,
            # 23 then had 8 s and no plan)
            each_s = first_probe_s if (first_probe_s is not None and first) else probe_time_limit_s
            tried += 1
            t_probe = now()
            result = probe_assignment(built, bound.assignment, E, min(each_s, left), relaxed,
                                      on_session=proofs_on_session and not first)
            if not first:
                others_left_s -= now() - t_probe
            if result != "infeasible":
                break
        outcomes.append(ProbeOutcome(E, result, tried, now() - tE))
        if say is not None:
            say(f"probes: land by step {E}: {result} ({tried} assignments, {now() - tE:.1f} s)")
        if result != "infeasible":
            break
        m.tasks__eta.setlb(E + 1)  # valid: no plan lands by E
        E += 1
    return outcomes
