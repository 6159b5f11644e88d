"""The clock every time limit of a solve is counted on: wall seconds, or work in deterministic mode.

A solve under a wall-clock time limit need not give the same plan twice: how far each phase of the
strategy gets (the searches, the completions, the probes, the final HiGHS run) depends on the
machine's speed and load. In deterministic mode the same phases run on a :class:`WorkClock`, which
counts *work* in seconds' worth of this machine's speed (``work s``) and never reads the wall clock:

- a HiGHS MIP run is stopped by a :class:`WorkMeter` at one of the points where HiGHS checks its
  limits (each root separation round and heuristic, each node: fixed points of its search with one
  thread): HiGHS's callbacks give no iteration count inside a MIP, so the meter estimates the work
  from the checks in the root node and the nodes, scaled by the model's nonzeros, and charges the
  run that estimate (or its presolve and simplex iterations, where more);
- an LP of the strategy (planner.strategy.trajectory) is charged its set-up and simplex iterations;
- building the Pyomo model, translating it into HiGHS, moving a MIP start in and a plan out are
  charged by the model's size, each state of the turn-bound searches (planner.bounds.turns) by a
  fixed cost;
- every reading of the clock costs ``QUERY_WORK_S``, so a Python search that checks its budget now
  and then runs out of it after a fixed number of checks.

The same inputs then take the same path and give the same plan, byte for byte, on any machine, at
any load. The time limit's promise holds as well: a deterministic solve's HiGHS runs are stopped by
``PROMISE_FACTOR`` x its limit + ``PROMISE_MARGIN_S`` wall seconds (and each by
:func:`safety_limit_s`); a solve so stopped is marked as no longer deterministic
(``WorkClock.broken``), and the manifest and ``dtnplan audit`` say so.

The rates are fitted on the development machine (2 cores, one thread) so that a work second takes a
wall second: ``python benchmarks/determinism.py`` solves the example scenarios both ways side by side,
keeps per kind of work (:attr:`WorkClock.ledger`) the work charged, the wall seconds and the features
each rate multiplies, and prints the rates under which each kind's work equals its wall time over
the family. They set how long a work second takes in real time, not what the plan is: changing one
may change the plans deterministic mode gives (the code version, recorded in every manifest, covers
it). Before the fit a deterministic solve used 0.31-0.73 of its limit in wall seconds (the LPs' and
presolves' charges were 20-40 times their wall time), after it docs/running.md gives the figures.
HiGHS stops only at its limit checks, and a root separation round between two of them can take tens
of seconds on a large model: the promise bounds what that costs.
"""

from __future__ import annotations

import contextvars
import math
import time
from contextlib import contextmanager

#: nonzeros x simplex iterations per work second: an LP iteration's cost grows with the model's
#: nonzeros (measured: 0.72 ms per iteration at 156 161 nonzeros, three-uav's MIP)
NONZERO_ITERATIONS_PER_S = 1.0e8
#: nonzeros presolved per work second (measured: 2.3 s for paper-s2's 76 430, 5.0 s for 156 161)
NONZEROS_PRESOLVED_PER_S = 1.25e6
#: nonzeros x branch-and-bound nodes per work second, a node's LP iterations included (measured:
#: 131 nodes with 115 396 iterations in 43.9 s, paper-s2's final solve, 76 430 nonzeros)
NONZERO_NODES_PER_S = 2.5e5
#: nonzeros x root-node limit checks per work second (measured: 4e4 in three-uav's root, 156 161
#: nonzeros, 125 checks in 490 s; 1.3e5 in paper-s1's final solve; a completion with the positions
#: held checks far faster, hence the floor below)
NONZERO_ROOT_CHECKS_PER_S = 1.5e5
#: variables and constraints of a Pyomo model built per work second (planner.model.build; measured below)
BUILT_COMPONENTS_PER_S = 2.0e4
#: nonzeros translated from Pyomo into HiGHS per work second (planner.model.pyomo_highs; measured below)
TRANSLATED_NONZEROS_PER_S = 5.0e4
#: the strategy's LPs (planner.strategy.trajectory): nonzeros x simplex iterations per work second ...
LP_NONZERO_ITERATIONS_PER_S = 5.9e8
#: ... and nonzeros set up (the model passed to a fresh HiGHS and presolved) per work second
LP_NONZEROS_SET_UP_PER_S = 1.6e6
#: work seconds of one state of the turn-bound searches (planner.bounds.turns; measured below)
BOUND_STATE_WORK_S = 2.7e-4
#: work seconds of a leg floor's reachable region (one step inside a leg, planner.bounds.leg_floor) and
#: of each of its pairs with a TIN triangle whose boxes meet (measured 2026-12-22: 246 regions and
#: 1 898 pairs in 0.15 s on paper-s1; 1 208 and 162 293 in 2.24 s over the 12 km jacksboro-line's
#: 2 778 triangles, where before they were charged nothing and a 6 work-s turns' bound took 83 s)
LEG_FLOOR_REGION_WORK_S = 6e-4
LEG_FLOOR_PAIR_WORK_S = 1e-5
#: model columns whose values are moved between Pyomo and HiGHS per work second (a MIP start given,
#: a plan read back; measured below)
MODEL_IO_COLUMNS_PER_S = 2.5e6
#: a run on the full model (the final solve): its root checks cost more than linearly in the model's
#: size, each check being a separation round, an LP re-solve whose iterations grow with the model too:
#: a check costs nonzeros / NONZERO_ROOT_CHECKS_PER_S x sqrt(unfixed nonzeros / this) where more
#: than the linear charge. Fitted 2026-12-25 on the root checks of seven full models (one thread, HiGHS's
#: probing off as in the final solve; wall seconds per check / the linear charge): paper-s1 68 498
#: nonzeros 1.1, generated small-000 100 280: 1.8, small-002 138 234: 2.2, small-001 239 975: 2.5,
#: four-014 264 991: 2.8 (warm-started in its strategy; 4.3 cold), four-001 340 011: 3.9, four-011
#: 394 182: 3.7; sqrt(nonzeros / 33 000) gives 1.4, 1.7, 2.0, 2.7, 2.8, 3.2, 3.5. The linear charge let
#: the four-UAV family's final solves run on to the promise. Probes and completions keep the linear
#: charge: their checks ran 1.5-3.7 times faster than it on the small family (docs/results.md)
FULL_MODEL_CHECK_NONZEROS = 33_000
#: a run with no plan yet is not stopped before this many root checks (completions and probes
#: found their plans within 13 on the example scenarios); not the final solve (``full_model``): it has
#: what is left of the budget, and 16 checks of a four-UAV model took it to the promise (four-004)
MIN_ROOT_CHECKS_WITHOUT_PLAN = 16
#: work seconds charged for each reading of the clock (a Python search checking its budget;
#: measured: 1 057 readings in 19 s of three-uav's searches, build and bound)
QUERY_WORK_S = 2.4e-2
#: wall seconds after which a deterministic run is stopped anyway: this many times its work limit ...
SAFETY_FACTOR = 4.0
#: ... plus this many seconds
SAFETY_MARGIN_S = 60.0
#: the promise of a deterministic solve's time limit: it ends within this many times its limit in wall
#: seconds ...
PROMISE_FACTOR = 1.25
#: ... plus this many (a HiGHS run past it is stopped and the solve marked as no longer deterministic)
PROMISE_MARGIN_S = 10.0


class WallClock:
    """Seconds of time.perf_counter(): the default."""

    deterministic = False
    broken: str | None = None

    def now(self) -> float:
        return time.perf_counter()

    def peek(self) -> float:
        """The reading, as :meth:`now` (a wall clock costs nothing to read)."""
        return time.perf_counter()

    def past_promise(self) -> bool:
        """A wall-clock solve's budgets are wall seconds already: nothing more to keep."""
        return False

    def charge(self, work_s: float, kind: str = "other", wall_s: float | None = None, **features: float) -> None:
        """Work done outside the clock's sight: nothing to add, the wall clock has seen it."""


class WorkClock:
    """Work seconds: charged work plus ``QUERY_WORK_S`` per reading. No work limit reads the wall
    clock; only the time limit's promise does (:meth:`promise`), and a solve held to it is no longer
    deterministic.

    The :attr:`ledger` keeps, per kind of work (``"mip-root"``, ``"mip-nodes"``, ``"lp"``, ``"build"``,
    ``"translate"``), the work charged and the wall seconds it took: statistics for calibrating the
    rates above (benchmarks/determinism.py), never read by a decision."""

    deterministic = True

    def __init__(self):
        self.work_s = 0.0
        self.queries = 0
        self.broken: str | None = None  # why the run is no longer deterministic (the safety limit hit)
        self.ledger: dict[str, dict[str, float]] = {}  # kind -> work_s, wall_s, count and the features charged
        self.started_wall = time.perf_counter()
        self.wall_deadline: float | None = None  # perf_counter of the time limit's promise (PROMISE_FACTOR)

    def promise(self, limit_s: float | None) -> None:
        """Hold the solve to its time limit's promise: its HiGHS runs stop by PROMISE_FACTOR x ``limit_s``
        + PROMISE_MARGIN_S wall seconds after the clock started (the first limit given counts)."""
        if limit_s is not None and self.wall_deadline is None:
            self.wall_deadline = self.started_wall + PROMISE_FACTOR * float(limit_s) + PROMISE_MARGIN_S

    def wall_left_s(self) -> float:
        """Wall seconds left to the promise (inf where none was given): a HiGHS run's safety limit."""
        return math.inf if self.wall_deadline is None else self.wall_deadline - time.perf_counter()

    def now(self) -> float:
        self.queries += 1
        return self.peek()

    def past_promise(self) -> bool:
        """Whether the solve ran past its time limit's promise in wall seconds (:meth:`promise`): then
        every budget is spent (planner.strategy.budget), and the solve is no longer deterministic."""
        if self.wall_deadline is not None and time.perf_counter() > self.wall_deadline:
            self.break_determinism("the solve ran past its time limit's promise in wall seconds")
            return True
        return False

    def peek(self) -> float:
        """The reading without counting as one (a search that charges its own work checks its budget so)."""
        return self.work_s + self.queries * QUERY_WORK_S

    def charge(self, work_s: float, kind: str = "other", wall_s: float | None = None, **features: float) -> None:
        """Add ``work_s``; the ledger adds it, ``wall_s`` and the ``features`` (what the rate multiplies:
        nonzeros x iterations, ...) to ``kind``'s sums."""
        work = max(0.0, float(work_s))
        self.work_s += work
        entry = self.ledger.setdefault(kind, {"work_s": 0.0, "wall_s": 0.0, "count": 0})
        entry["work_s"] += work
        entry["wall_s"] += 0.0 if wall_s is None else float(wall_s)
        entry["count"] += 1
        for name, value in features.items():
            entry[name] = entry.get(name, 0.0) + float(value)

    def calibration(self) -> dict:
        """The ledger, and ``"queries"``: the readings' work and the wall seconds no charge accounts
        for (the Python searches between the solver's runs)."""
        out = {kind: dict(entry) for kind, entry in self.ledger.items()}
        charged_wall = sum(e["wall_s"] for e in self.ledger.values())
        out["queries"] = {"work_s": self.queries * QUERY_WORK_S,
                          "wall_s": time.perf_counter() - self.started_wall - charged_wall, "count": self.queries}
        return out

    def break_determinism(self, why: str) -> None:
        self.broken = self.broken or why


_CLOCK: contextvars.ContextVar = contextvars.ContextVar("dtnplan_clock", default=WallClock())


def clock():
    """The clock of the solve running in this context."""
    return _CLOCK.get()


def now() -> float:
    """The current clock's reading: perf_counter seconds, or work seconds in deterministic mode."""
    return _CLOCK.get().now()


@contextmanager
def deterministic_clock(enabled: bool = True, limit_s: float | None = None):
    """Run the block on a fresh :class:`WorkClock`; on the clock in use where ``enabled`` is false or a
    WorkClock already runs (a deterministic solve's phases count on its clock). ``limit_s``: the
    solve's time limit, whose promise (:meth:`WorkClock.promise`) its HiGHS runs keep."""
    if not enabled or clock().deterministic:
        if clock().deterministic:
            clock().promise(limit_s)
        yield clock()
        return
    fresh = WorkClock()
    fresh.promise(limit_s)
    token = _CLOCK.set(fresh)
    try:
        yield _CLOCK.get()
    finally:
        _CLOCK.reset(token)


class WorkMeter:
    """The estimated work of one HiGHS MIP run from its limit checks (cbMipInterrupt): whether to stop."""

    def __init__(self, nonzeros: int, limit_s: float, free_nonzeros: int | None = None, full_model: bool = False):
        self.nonzeros = max(int(nonzeros), 1)
        self.limit_s = float(limit_s)
        self.root_checks = 0
        self.nodes = 0
        self.root_wall_s: float | None = None  # wall seconds to the first node (statistics only)
        #: the nonzeros of the unfixed columns (a completion's held positions are fixed columns)
        self.free_nonzeros = self.nonzeros if free_nonzeros is None else max(int(free_nonzeros), 0)
        self.full_model = full_model  # the final solve's run (FULL_MODEL_CHECK_NONZEROS)
        self._started = time.perf_counter()

    def check_work_s(self) -> float:
        """Work seconds of one root check: linear in the nonzeros; on the full model times
        sqrt(unfixed nonzeros / FULL_MODEL_CHECK_NONZEROS) where that is more than 1."""
        linear = self.nonzeros / NONZERO_ROOT_CHECKS_PER_S
        if not self.full_model:
            return linear
        return linear * max(1.0, math.sqrt(self.free_nonzeros / FULL_MODEL_CHECK_NONZEROS))

    def root_work_s(self) -> float:
        return self.root_checks * self.check_work_s()

    def node_work_s(self) -> float:
        return self.nonzeros * self.nodes / NONZERO_NODES_PER_S

    def work_s(self) -> float:
        return self.root_work_s() + self.node_work_s()

    def over(self, nodes: int, has_plan: bool) -> bool:
        """Called at each limit check with HiGHS's node count: True where the run must stop."""
        self.nodes = max(int(nodes), 0)
        if self.nodes > 0 and self.root_wall_s is None:
            self.root_wall_s = time.perf_counter() - self._started
        if self.nodes == 0:
            self.root_checks += 1
            if not has_plan and not self.full_model and self.root_checks < MIN_ROOT_CHECKS_WITHOUT_PLAN:
                return False
        return self.work_s() >= self.limit_s


def highs_work_s(nonzeros: int, iterations: int) -> float:
    """Work seconds of a HiGHS run on a model of ``nonzeros`` nonzeros: its presolve and its simplex
    ``iterations``."""
    n = max(int(nonzeros), 1)
    return n * max(int(iterations), 0) / NONZERO_ITERATIONS_PER_S + n / NONZEROS_PRESOLVED_PER_S


def lp_work_s(nonzeros: int, iterations: int) -> float:
    """Work seconds of one of the strategy's LPs (planner.strategy.trajectory): a fresh HiGHS set up on
    ``nonzeros`` nonzeros, and its simplex ``iterations``."""
    n = max(int(nonzeros), 1)
    return n * max(int(iterations), 0) / LP_NONZERO_ITERATIONS_PER_S + n / LP_NONZEROS_SET_UP_PER_S


def build_work_s(components: int) -> float:
    """Work seconds of building a Pyomo model of ``components`` variables and constraints."""
    return max(int(components), 0) / BUILT_COMPONENTS_PER_S


def translation_work_s(nonzeros: int, columns: int) -> float:
    """Work seconds of translating a model of ``nonzeros`` nonzeros and ``columns`` columns into HiGHS."""
    return (max(int(nonzeros), 0) + max(int(columns), 0)) / TRANSLATED_NONZEROS_PER_S


def model_io_work_s(columns: int) -> float:
    """Work seconds of moving ``columns`` variable values between Pyomo and HiGHS."""
    return max(int(columns), 0) / MODEL_IO_COLUMNS_PER_S


def safety_limit_s(work_s: float) -> float:
    """The wall-clock limit of a deterministic HiGHS run given ``work_s`` work seconds."""
    return SAFETY_FACTOR * float(work_s) + SAFETY_MARGIN_S
