"""A lower bound on the objective J = J_acc + gamma eta (58)-(60) from a relaxation of the model.

HiGHS's own bound on J_acc stays near zero: the LP relaxation lets a vehicle visit a waypoint by a
fraction at many steps, and then it need never turn. This module bounds what turning must cost.

Block averages. Let a vehicle visit points at steps s_1 < s_2 < ... and land at step L, where v_L = 0
(6). Between two visits s_{k-1} < s_k its mean velocity is a_k = (x_{s_k} - x_{s_{k-1}}) / ((s_k -
s_{k-1}) dt), the mean of v_{s_{k-1}} ... v_{s_k - 1}. Per axis d the piecewise-linear interpolation
of v_0 ... v_L takes the value a_{k,d} somewhere on block k (it lies between the block's least and
largest value), at instants that increase with k, and the value 0 at L. Its total variation is that
of the sequence, so

    sum_i |v_{i+1,d} - v_{i,d}| >= sum_k |a_{k+1,d} - a_{k,d}| + |a_{last,d}|                  (A1)

(velocities exist for steps 0 ... N - 1 only, so a landing at step N drops the last term; v_0 is
free, so the first leg's mean costs nothing by itself).

and J_acc (7) of the vehicle is at least sum_d r_d times the right-hand side. Each x_s lies in its
waypoint cube (25)-(30) (the start is exact, the landing in its cube (32)); the cubes are relaxed per
leg, so a_k lies in a box of centre c_k and half-sides rho_k and the turn between legs costs at least
sum_d r_d max(0, |c_{k+1,d} - c_{k,d}| - rho_{k,d} - rho_{k+1,d}). Dropping a visit from the sequence
leaves a valid bound, so two visits at one step are merged.

Over the visit steps, every interleaving of the vehicle's tasks that keeps each task's order (35),
legs no shorter than the speed limit allows ((L1) of planner.bounds.mission) and landing by a deadline,
the least of (A1) is a shortest path over states (tasks' progress, last two points, steps of the last
leg, step), pruned by the mission bound's least steps to landing. Over every assignment of tasks
(41)-(42) and every order of the landings t_separation apart (40), the least sum over vehicles is a
lower bound on J_acc for a mission of eta steps; min over eta of gamma eta plus it bounds J.

Terrain. (A1) holds for any partition of the steps into blocks, per axis. Where the terrain forces a
leg higher than the straight line between its boxes at some step j (planner.bounds.leg_floor: the least TIN
height over the positions the vehicle can reach then, plus d_TIN), its z axis is split there: the
first block climbs at least (F - z_a) / (j dt), the second descends at least (F - z_b) / ((tau - j)
dt), and the turn between them is inside the leg. The two blocks' bounds meet the neighbouring legs
one by one, so each vehicle's bound is the larger of the search with split legs and without.
Minimum speed, collision and communication are relaxed, never tightened. Where a vehicle's search
would pass ``MAX_STATES`` states its bound is taken as 0, which is always valid.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass

import numpy as np

from planner.bounds.leg_floor import LegFloor
from planner.bounds.mission import EXACT_STATES, assignment_bounds, progress_states, route_dp, tasks_of
from planner.model.clock import BOUND_STATE_WORK_S, clock, now
from planner.model.data import PlannerData

#: states one vehicle's search may visit for one deadline before its bound falls back to 0
MAX_STATES = 200_000
#: wall seconds a bound's searches may take by default before they fall back (valid, weaker)
SEARCH_S = 5.0
_INF = float("inf")


@dataclass(frozen=True)
class ObjectiveBound:
    objective: float            # lower bound on J over every plan (gamma eta + J_acc)
    eta_steps: int              # the mission length that attains it
    acceleration: float         # the J_acc lower bound at that mission length
    exact: bool                 # False where some vehicle's search fell back to 0 (still valid)
    seconds: float


class _SearchOverLimit(Exception):
    pass


@dataclass(frozen=True)
class Leg:
    """The mean velocities [m/s] of one leg: ``head`` / ``tail`` (lo, hi) per axis bound the means of
    its first and last block, which meet the legs before and after it; ``inner`` is the least weighted
    turn inside it. Without a terrain split the leg is one block (head = tail, inner = 0)."""

    head_lo: np.ndarray
    head_hi: np.ndarray
    tail_lo: np.ndarray
    tail_hi: np.ndarray
    inner: float = 0.0


class TurnSearch:
    """Vehicle p's least (A1) for each set of tasks and landing deadline (memoised), over legs split
    in z where the terrain forces a climb (``terrain``; planner.bounds.leg_floor). A search that
    would pass ``max_states`` states, or run past ``stop_at`` (a reading of the solve's clock,
    planner.model.clock: wall seconds, or work seconds in deterministic mode, where each state is
    charged BOUND_STATE_WORK_S), falls back to the
    largest bound over the sets with one task fewer (dropping a task's visits leaves a valid bound),
    and to 0 for a single task."""

    def __init__(self, data: PlannerData, p: int, max_states: int = MAX_STATES, stop_at: float = _INF,
                 terrain: bool = True):
        s = data.scenario
        self.dp = route_dp(data, p)
        self.legs = self.dp.legs
        self.weights = np.asarray(s.vehicles[p].acceleration_weights, dtype=float)
        self.dt = s.dt_s
        self.n = data.n
        self.data = data
        self.p = p
        self.floor = LegFloor(data, p) if terrain else None
        self._plain = None  # the same search with one-block legs (``bound``), made when first needed
        self.max_states = max_states
        self.stop_at = stop_at
        self._leg: dict = {}
        self._memo: dict = {}
        self._go_memo: dict = {}
        self._states = 0
        self._charged_wall: float | None = None  # when states were last charged (the ledger's wall seconds)
        self.exact = True

    def plain(self) -> "TurnSearch":
        """This search with one-block legs (no terrain split)."""
        if self._plain is None:
            self._plain = TurnSearch(self.data, self.p, self.max_states, self.stop_at, terrain=False)
        return self._plain

    def leg(self, a, b, tau: int) -> Leg:
        """The mean velocities over a leg of ``tau`` steps from a to b (A1), with its height split at
        the step whose terrain floor (planner.bounds.leg_floor) forces the steepest climb and descent."""
        key = (a, b, tau)
        if key not in self._leg:
            (a_lo, a_hi), (b_lo, b_hi) = self.legs.boxes[a], self.legs.boxes[b]
            span = tau * self.dt
            lo, hi = (b_lo - a_hi) / span, (b_hi - a_lo) / span
            if self.floor is not None and self.late():  # past the search's time: no new floors (a leg
                self.exact = False  # into the landing alone tried every tau to N = 360, each with its floors)
                return Leg(lo, hi, lo, hi)  # the one-block leg, valid and weaker; not memoised
            self._leg[key] = self._split(a, b, tau, lo, hi) or Leg(lo, hi, lo, hi)
        return self._leg[key]

    def _split(self, a, b, tau: int, lo: np.ndarray, hi: np.ndarray) -> Leg | None:
        """The leg as two blocks in z, split at step j where it must be at least F high: the first
        block climbs at least (F - z_a) / (j dt), the second descends at least (F - z_b) / ((tau - j)
        dt), and (A1) over the finer blocks holds too. None where no floor rises above the straight
        line between the boxes (the one-block leg is then at least as strong)."""
        if self.floor is None or tau < 2:
            return None
        (_, a_hi), (_, b_hi) = self.legs.boxes[a], self.legs.boxes[b]
        floor = self.floor.floors_m(self.legs.boxes[a], self.legs.boxes[b], tau)
        j = np.arange(1, tau)
        climb = (floor - a_hi[2]) / (j * self.dt)           # least mean vz before step j
        descent = (b_hi[2] - floor) / ((tau - j) * self.dt)  # largest mean vz after it
        k = int(np.argmax(climb - descent))
        if not (climb[k] > hi[2] and descent[k] < lo[2]):
            return None
        head_lo, head_hi, tail_lo, tail_hi = lo.copy(), hi.copy(), lo.copy(), hi.copy()
        head_lo[2], head_hi[2], tail_lo[2], tail_hi[2] = climb[k], _INF, -_INF, descent[k]
        return Leg(head_lo, head_hi, tail_lo, tail_hi, float(self.weights[2] * (climb[k] - descent[k])))

    def turn(self, first: Leg | None, second: Leg) -> float:
        """Least weighted |a_{k+1} - a_k| from the last block of ``first`` into ``second`` (A1), plus
        the turn inside ``second``; ``first`` None for the first leg (v_0 is free)."""
        if first is None:
            return second.inner
        gap = np.maximum(second.head_lo - first.tail_hi, first.tail_lo - second.head_hi)
        return float(self.weights @ np.maximum(gap, 0.0)) + second.inner

    def stop(self, leg: Leg, landing_step: int) -> float:
        """Least weighted |a_last| of the leg into the landing at ``landing_step``: v = 0 once landed
        (6), but velocities exist for steps 0 ... N - 1 only, so a landing at step N costs no stop."""
        if landing_step >= self.n:
            return 0.0
        return float(self.weights @ np.maximum(np.maximum(leg.tail_lo, -leg.tail_hi), 0.0))

    def timing(self, points: list, landing_step: int) -> tuple[float, tuple[int, ...]] | None:
        """The visit steps that turn least (A1) for one fixed sequence of ``points`` (waypoint indices)
        from the start, landing at exactly ``landing_step``: (cost, steps of each point and of the
        landing), each leg at least its speed limit's least steps and one step; None where none fit
        or the search passes ``max_states`` states or ``stop_at``."""
        names = ["start", *points, "land"]
        least = [max(self.legs.steps(a, b), 1) for a, b in zip(names, names[1:])]
        after = np.concatenate([np.cumsum(least[::-1])[::-1], [0]])  # least steps from leg k on
        memo: dict = {}

        def go(k: int, tau_in: int, t: int):
            key = (k, tau_in, t)
            if key in memo:
                return memo[key]
            if len(memo) > self.max_states or (len(memo) % 1024 == 1023 and self.late()):
                raise _SearchOverLimit
            into = self.leg(names[k - 1], names[k], tau_in) if k > 0 else None
            best = (_INF, ())
            final = k == len(names) - 2
            for tau in ([landing_step - t] if final else range(least[k], landing_step - t - int(after[k + 1]) + 1)):
                if tau < least[k]:
                    continue
                out = self.leg(names[k], names[k + 1], tau)
                cost = self.turn(into, out)
                if final:
                    best = min(best, (cost + self.stop(out, t + tau), (t + tau,)))
                else:
                    rest, steps = go(k + 1, tau, t + tau)
                    best = min(best, (cost + rest, (t + tau, *steps)))
            memo[key] = best
            return best

        try:
            cost, steps = go(0, 0, 0)
        except _SearchOverLimit:
            return None
        return None if not np.isfinite(cost) else (cost, steps)

    def late(self) -> bool:
        """Past ``stop_at`` on the solve's clock (in deterministic mode the states' work: the same
        states on any machine)."""
        return clock().peek() > self.stop_at or clock().past_promise()

    def bound(self, mask: int, deadline: int) -> float:
        """Least (A1) for serving the tasks of ``mask`` and landing by step ``deadline`` [weighted
        m/s]; inf where the speed limit cannot fit them."""
        key = (mask, deadline)
        if key in self._memo:
            return self._memo[key]
        tasks = tasks_of(mask)
        progress, last = self.dp.start(tasks)
        if progress_states(self.data, tasks) > EXACT_STATES or self.late():  # as the mission bound does
            value = self._fallback(mask, tasks, deadline)
        elif self.dp.to_land(progress, last) > deadline:
            value = _INF
        else:
            self._states = 0
            self._go_memo = {}
            try:
                value = self._go(progress, None, last, 0, deadline)
            except _SearchOverLimit:
                value = self._fallback(mask, tasks, deadline)
            finally:
                self._charge_states(self._states % 1024)  # the states past the last charge
            self._go_memo = {}
        if self.floor is not None:  # a split can lose at the legs' ends what it gains inside (its
            plain = self.plain()      # blocks' bounds are taken one by one): the larger of the two
            value = max(value, plain.bound(mask, deadline))
            self.exact = self.exact and plain.exact
        self._memo[key] = value
        return value

    def _fallback(self, mask: int, tasks, deadline: int) -> float:
        """The bound without the search (not exact): the largest over the sets with one task fewer
        (dropping a task's visits leaves a valid bound), 0 for a single task."""
        self.exact = False
        return max(self.bound(mask & ~(1 << t), deadline) for t in tasks) if len(tasks) > 1 else 0.0

    def _charge_states(self, states: int) -> None:
        """Charge ``states`` states' work to the clock (deterministic mode; the ledger's "bound-search")."""
        wall, last = time.perf_counter(), self._charged_wall
        self._charged_wall = wall
        clock().charge(states * BOUND_STATE_WORK_S, "bound-search", None if last is None else min(wall - last, 1.0),
                       states=states)

    def _go(self, progress, into_key, last, t: int, deadline: int) -> float:
        """Least (A1) from visiting ``last`` at step t, arrived by the leg ``into_key`` ((from, to,
        steps), None at the start), to the landing. A visit merged into the one before it keeps that
        leg: its blocks end where the leg's own do, so the partition stays one (A1) bounds."""
        key = (progress, into_key, last, t)
        memo = self._go_memo
        if key in memo:
            return memo[key]
        self._states += 1
        if self._states % 1024 == 0:
            self._charge_states(1024)
        if self.late():  # every state: over a TIN of thousands of triangles one state's leg floors can
            raise _SearchOverLimit  # take 0.3 s, and 1 024 of them ran minutes past the search's time
        if self._states > self.max_states:
            raise _SearchOverLimit
        into = self.leg(*into_key) if into_key is not None else None
        best = _INF
        after = self.dp.after(progress, last)
        # every waypoint visited: a leg of tau steps into the landing cube, then v = 0 (or land now)
        least = self.legs.steps(last, "land", at_least=1 if last == "start" else 0)
        for tau in (range(least, deadline - t + 1) if not after else ()):
            if tau == 0:
                cost = self.stop(into, t)
            else:
                down = self.leg(last, "land", tau)
                cost = self.stop(down, t + tau) + self.turn(into, down)
            best = min(best, cost)
        for (nxt_progress, nxt), least in after:
            rest = self.dp.to_land(nxt_progress, nxt)
            for tau in range(least, deadline - t - rest + 1):
                if tau == 0:  # visited at the same step: merged with ``last`` (a valid relaxation)
                    cost = self._go(nxt_progress, into_key, nxt, t, deadline)
                else:
                    out = self.leg(last, nxt, tau)
                    cost = self.turn(into, out) + self._go(nxt_progress, (last, nxt, tau), nxt, t + tau, deadline)
                best = min(best, cost)
        memo[key] = best
        return best


def _deadlines(eta_steps: int, n_vehicles: int, separation_steps: int) -> list[int]:
    """Landing deadlines in landing order: the k-th from last lands by eta - k t_separation (40)."""
    return [eta_steps - (n_vehicles - 1 - k) * separation_steps for k in range(n_vehicles)]


def acceleration_lower_bound(data: PlannerData, eta_steps: int, searches=None,
                             seconds: float = SEARCH_S) -> tuple[float, bool]:
    """A lower bound on J_acc (7) [weighted m/s] over every plan whose vehicles all land by step
    ``eta_steps``, and whether every vehicle's search was exact; inf where no assignment fits. Past
    the mission bound's MAX_ASSIGNMENTS it is 0 (valid, not exact). New searches stop after about
    ``seconds`` (wall seconds; state caps only in deterministic mode), falling back as TurnSearch does."""
    exact_bounds = data.derived.setdefault("acceleration_bound", {})  # eta -> exact bound, shared by
    if eta_steps in exact_bounds:  # the model's cut, the strategy's floor and the raised cut
        return exact_bounds[eta_steps], True
    s = data.scenario
    P = len(data.vehicles)
    searches = searches or [TurnSearch(data, p, stop_at=now() + seconds) for p in data.vehicles]
    ranking = assignment_bounds(data)
    if not ranking.exhaustive:
        return 0.0, False
    masks = ranking.masks_up_to(eta_steps)
    if len(masks) == 0:
        return _INF, True
    deadlines = _deadlines(eta_steps, P, s.t_separation_steps)
    # cost[p][a, k]: vehicle p's bound for assignment row a when it lands k-th
    cost = []
    for p in range(P):
        unique, inverse = np.unique(masks[:, p], return_inverse=True)
        table = np.array([[searches[p].bound(int(mask), L) for L in deadlines] for mask in unique])
        cost.append(table[inverse.ravel()])
    best = _INF
    for order in itertools.permutations(range(P)):
        total = sum(cost[p][:, k] for p, k in zip(range(P), order))
        best = min(best, float(total.min()))
    exact = all(sr.exact for sr in searches)
    if exact:
        exact_bounds[eta_steps] = best
    return best, exact


def objective_lower_bound(data: PlannerData, least_eta_steps: int | None = None, seconds: float = SEARCH_S) -> ObjectiveBound:
    """min over eta >= ``least_eta_steps`` (the mission bound's by default) of gamma eta plus the J_acc
    bound for eta (see the module docstring), within about ``seconds``; computed once per ``data``
    and least eta (kept in ``data.derived``)."""
    ranking = assignment_bounds(data)
    least = max(ranking.least_eta_steps, least_eta_steps or 0)
    cache = data.derived.setdefault("objective_bound", {})
    if least in cache:
        return cache[least]
    t0 = time.perf_counter()
    gamma = data.scenario.gamma_finish
    searches = [TurnSearch(data, p, stop_at=now() + seconds) for p in data.vehicles]
    best, best_eta, best_acc, exact = _INF, least, 0.0, True
    for eta in range(least, data.n + 1):
        if gamma * eta >= best:
            break
        acc, ok = acceleration_lower_bound(data, eta, searches)
        exact = exact and ok
        if gamma * eta + acc < best:
            best, best_eta, best_acc = gamma * eta + acc, eta, acc
        if searches[0].late():  # the later missions get J_acc >= 0 only
            exact = False
            if eta < data.n and gamma * (eta + 1) < best:
                best, best_eta, best_acc = gamma * (eta + 1), eta + 1, 0.0
            break
    if not np.isfinite(best):  # no mission fits the horizon: the eta bound alone
        best, best_eta, best_acc = gamma * least, least, 0.0
    out = ObjectiveBound(best, best_eta, best_acc, exact, time.perf_counter() - t0)
    cache[least] = out
    return out
