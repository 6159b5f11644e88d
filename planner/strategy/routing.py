"""Which vehicle serves which task, in which order: assignments for the starts to try.

Up to planner.bounds.mission.MAX_ASSIGNMENTS every assignment is ranked by its least mission (the
relaxation's, vectorised over all of them). Past that, a local search over assignments gives them:
from the greedy assignment (each task, longest first, to the vehicle whose least landing grows least),
moves of one task to another vehicle and swaps of two tasks, each accepted when it lowers the
(mission, sum of landing steps) of the relaxation; every local optimum met is offered, best first.
Its cost per move is one route-table look-up per vehicle: polynomial in vehicles and tasks.
"""

from __future__ import annotations

import itertools

from planner.bounds.mission import MissionBound, assignment_bounds, landing_spread
from planner.model.data import PlannerData
from planner.strategy.budget import Budget


def ranked_assignments(data: PlannerData, budget: Budget | None = None, limit: int | None = None):
    """Assignments (MissionBound: least mission, tasks per vehicle, least landing per vehicle), least
    mission first; at most ``limit``."""
    ranking = assignment_bounds(data)
    source = iter(ranking) if ranking.exhaustive else local_search_assignments(data, budget)
    return itertools.islice(source, limit)


def _evaluate(tables, sep, per):
    ready = [tb.lower(sum(1 << t for t in tasks)) for tb, tasks in zip(tables, per)]
    return landing_spread(ready, sep), sum(ready), tuple(ready)


def local_search_assignments(data: PlannerData, budget: Budget | None = None, restarts: int = 8):
    """Assignments by local search (module docstring), each local optimum once, best first among
    those found; ``restarts`` perturbed restarts from the best."""
    ranking = assignment_bounds(data)
    tables = ranking.tables
    sep = data.scenario.t_separation_steps
    P = list(data.vehicles)
    T = len(data.scenario.tasks)
    alone = {t: min(tb.lower(1 << t) for tb in tables) for t in range(T)}
    per = [[] for _ in P]
    for t in sorted(range(T), key=lambda t: -alone[t]):
        def grown(p):
            trial = [list(x) for x in per]
            trial[p].append(t)
            return _evaluate(tables, sep, trial)[:2]
        per[min(P, key=grown)].append(t)
    seen, found = set(), []
    current = [tuple(sorted(x)) for x in per]
    for k in range(restarts + 1):
        current = _descend(tables, sep, current, budget)
        key = tuple(current)
        if key not in seen:
            seen.add(key)
            eta, total, ready = _evaluate(tables, sep, current)
            found.append(MissionBound(eta, key, ready))
        if budget is not None and budget.expired():
            break
        current = _perturb(current, k)
    found.sort(key=lambda b: (b.eta_steps, sum(b.route_steps)))
    yield from found


def _descend(tables, sep, per, budget):
    P = range(len(per))
    best = _evaluate(tables, sep, per)[:2]
    improved = True
    while improved and not (budget is not None and budget.expired()):
        improved = False
        moves = [(t, a, b) for a in P for t in per[a] for b in P if b != a]
        swaps = [(t, a, u, b) for a in P for b in P if a < b for t in per[a] for u in per[b]]
        for move in moves + swaps:
            trial = [list(x) for x in per]
            if len(move) == 3:
                t, a, b = move
                trial[a].remove(t)
                trial[b].append(t)
            else:
                t, a, u, b = move
                trial[a].remove(t)
                trial[b].remove(u)
                trial[a].append(u)
                trial[b].append(t)
            value = _evaluate(tables, sep, trial)[:2]
            if value < best:
                best, per, improved = value, [tuple(sorted(x)) for x in trial], True
                break
    return [tuple(sorted(x)) for x in per]


def _perturb(per, k):
    """Move every (k + 2)-th task to the next vehicle: a deterministic kick for the next descent."""
    flat = [(t, p) for p, tasks in enumerate(per) for t in tasks]
    out = [list(x) for x in per]
    for j, (t, p) in enumerate(flat):
        if j % (k + 2) == 0:
            out[p].remove(t)
            out[(p + 1) % len(per)].append(t)
    return [tuple(sorted(x)) for x in out]
