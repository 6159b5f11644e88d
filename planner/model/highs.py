"""Solve the MILP with HiGHS (highspy, through Pyomo's persistent interface).

Time limit, relative gap (default 1 %, as the paper's CPLEX run), threads and seed are options. At
the time limit the best plan comes back with its bound and gap, marked as not proven optimal; no plan
at all is a status, not an exception. A MIP start (values for the model's variables, e.g. a previous
plan) is accepted. Progress lines show the elapsed time, incumbent, bound and gap while solving, and
the incumbent and bound over time are kept as a trace.
"""

from __future__ import annotations

import math
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import highspy
import numpy as np
import pyomo.environ as pyo
from pyomo.contrib.appsi.base import TerminationCondition

from planner.errors import SolverError
from planner.model import clock as clocks
from planner.model import progress, pyomo_highs
from terrain.atomic import atomic_path

#: statuses of a solve
OPTIMAL = "optimal"              # proven within the requested gap
FEASIBLE = "feasible"            # a plan, not proven (time limit, interrupted)
INFEASIBLE = "infeasible"        # proven: no plan exists
NO_PLAN = "no_plan"              # stopped before any plan was found
ERROR = "error"


class _ModelValues:
    """A MIP start of the values the model's variables hold now (e.g. a completed constructed plan)."""

    def __repr__(self) -> str:
        return "MODEL_VALUES"


#: ``start=MODEL_VALUES``: warm-start from the model's current values
MODEL_VALUES = _ModelValues()

#: seconds of a time limit kept back from HiGHS for the late stop of its presolve
PRESOLVE_LAG_S = 4.0


@dataclass(frozen=True)
class SolveOptions:
    time_limit_s: float = 120.0
    mip_gap: float = 0.01
    threads: int = 1
    seed: int = 0
    progress: bool = True
    progress_every_s: float = 5.0
    progress_label: str = "solve"     # the first word of each progress line
    clock_offset_s: float = 0.0       # added to the seconds shown (the time since a strategy began)
    highs_options: dict = field(default_factory=dict)
    #: every time limit counted in work, not wall seconds (planner.model.clock): the same plan on every run
    deterministic: bool = False
    #: deterministic mode: wall seconds before the time limit's promise at which this run's HiGHS
    #: stops at the latest (kept for what must follow it: the strategy's finding without a plan)
    wall_reserve_s: float = 0.0
    #: deterministic mode: the run is on the full model (the strategy's final solve), whose
    #: root checks the work meter charges more than linearly (planner.model.clock.FULL_MODEL_CHECK_NONZEROS)
    full_model: bool = False


@dataclass
class SolveResult:
    status: str
    objective: float | None
    bound: float | None
    gap: float | None
    solve_s: float
    first_plan_s: float | None
    trace: list[tuple[float, float | None, float | None]]
    message: str = ""
    wall_s: float | None = None   # wall seconds of the whole solve (solve_s is work in deterministic mode)
    deterministic: bool = False   # counted in work (planner.model.clock) from start to end: reproducible
    #: without a plan: what that means (planner.strategy.no_plan.NoPlanFinding.as_dict), where the
    #: strategy looked
    finding: dict | None = None

    @property
    def has_plan(self) -> bool:
        return self.status in (OPTIMAL, FEASIBLE)

    @property
    def proven_optimal(self) -> bool:
        return self.status == OPTIMAL

    def summary(self) -> dict:
        return {"status": self.status, "objective": self.objective, "bound": self.bound, "gap": self.gap,
                "solve_s": self.solve_s, "first_plan_s": self.first_plan_s, "message": self.message,
                "wall_s": self.wall_s, "deterministic": self.deterministic, "finding": self.finding}


def relative_gap(objective: float | None, bound: float | None) -> float | None:
    if objective is None or bound is None or not math.isfinite(objective) or not math.isfinite(bound):
        return None
    return abs(objective - bound) / max(abs(objective), 1e-9)


class _Progress:
    """Collects the incumbent/bound trace from HiGHS callbacks and prints a line now and then."""

    def __init__(self, options: SolveOptions, out=None):
        self.options = options
        self.out = out  # None: sys.stdout as it is when a line is printed (a notebook or a test may replace it)
        self.trace: list[tuple[float, float | None, float | None]] = []
        self.first_plan_s: float | None = None
        self.incumbent: float | None = None
        self.bound: float | None = None
        self._last_print = -1e9
        self.t0 = time.perf_counter()
        self.work = clocks.clock().deterministic  # times from the run's work, not the wall clock
        self.nonzeros = 1  # the model's nonzeros, set by the run (the work of a node)
        #: the run's work meter (deterministic mode): its root checks count as well as its nodes
        self.meter: clocks.WorkMeter | None = None
        self.before_s = 0.0  # the solve's seconds before the run (translation, start): in the lines' times

    def _elapsed(self, event=None) -> float:
        if self.work:  # the node count and the root node's limit checks: what HiGHS's callbacks give
            nodes = 0 if event is None else max(int(event.data_out.mip_node_count), 0)
            root_s = 0.0 if self.meter is None else self.meter.root_work_s()
            return root_s + nodes * self.nonzeros / clocks.NONZERO_NODES_PER_S
        return time.perf_counter() - self.t0

    def on_solution(self, event) -> None:
        value = float(event.data_out.objective_function_value)
        if self.first_plan_s is None:
            self.first_plan_s = self._elapsed(event)
        if self.incumbent is None or value < self.incumbent:
            self.incumbent = value
        self._record(event, force=True)

    def on_interrupt(self, event) -> None:
        self._record(event, force=False)

    def _record(self, event, force: bool) -> None:
        bound = float(event.data_out.mip_dual_bound)
        if math.isfinite(bound):
            self.bound = bound
        now = self._elapsed(event)
        if force or not self.trace or now - self.trace[-1][0] > 0.5:
            self.trace.append((now, self.incumbent, self.bound))
        if self.options.progress and (force or now - self._last_print >= self.options.progress_every_s):
            self._last_print = now
            gap = relative_gap(self.incumbent, self.bound)
            inc = "none" if self.incumbent is None else f"{self.incumbent:.2f}"
            bnd = "-inf" if self.bound is None else f"{self.bound:.2f}"
            since_s = now + self.before_s  # since the solve began (its time limit counts from there)
            left_s = max(float(self.options.time_limit_s) - since_s, 0.0)
            line = (f"{self.options.progress_label}: incumbent {inc:>10}  bound {bnd:>10}  gap "
                    f"{'-' if gap is None else f'{100 * gap:.2f} %':>8}  {left_s:5.0f} s left")
            print(f"  {since_s + self.options.clock_offset_s:7.1f} s  {line}", file=self.out or sys.stdout, flush=True)
            progress.report(line, since_s + self.options.clock_offset_s,
                            self.options.clock_offset_s + float(self.options.time_limit_s))


def apply_start(model, start: dict) -> int:
    """Set variable values from ``start`` (component name -> value); returns how many were set."""
    count = 0
    for var in model.component_data_objects(pyo.Var):
        name = var.name
        if name in start and not var.fixed:
            var.set_value(start[name], skip_validation=True)
            count += 1
    return count


def _quiet_pyomo_on_interrupt() -> None:
    """Pyomo's HiGHS interface logs a warning for HiGHS's interrupt status, which solve_model handles."""
    import logging

    class _Skip(logging.Filter):
        def filter(self, record):
            return "kInterrupt" not in record.getMessage()
    log = logging.getLogger("pyomo.contrib.appsi.solvers.highs")
    if not any(isinstance(f, _Skip) for f in log.filters):
        log.addFilter(_Skip())


def solve_model(model, options: SolveOptions = SolveOptions(), start: dict | _ModelValues | None = None) -> SolveResult:
    """Solve a Pyomo model with HiGHS; variable values are loaded into the model if a plan exists.

    ``start`` is a MIP start: a mapping of variable names to values, or :data:`MODEL_VALUES` for
    the values the model's variables hold now.
    """
    with clocks.deterministic_clock(options.deterministic, options.time_limit_s):
        t0 = clocks.now()
        warm = _use_start(model, start)
        opt, error = _translate(model, t0)
        if error is not None:
            return error
        return _run(opt, options, t0, warm)


class HighsSession:
    """One translation of a Pyomo model into HiGHS, solved again and again: with some variables held
    at given values (their column bounds changed in HiGHS for that run, the Pyomo model untouched),
    and with the bounds of ``sync`` variables copied from the model first (e.g. a raised bound on
    eta). Re-translating a model of 20 000 binaries costs seconds; Pyomo's own persistent update
    took minutes after fixing its positions."""

    def __init__(self, model):
        self.model = model
        self._opt = None

    def add(self, constraint) -> None:
        """A constraint added to the model after the translation, added to HiGHS as well (one row)."""
        if self._opt is not None:
            pyomo_highs.add_constraints(self._opt, [constraint])

    def sync(self, variables) -> None:
        """Copy the variables' bounds (their value where fixed) from the model to HiGHS's columns
        (nothing before the first solve translates the model: it reads the bounds then)."""
        if self._opt is None:
            return
        highs = pyomo_highs.highs_of(self._opt)
        for var in variables:
            lo, hi = (var.value, var.value) if var.fixed else var.bounds
            highs.changeColBounds(pyomo_highs.column_of(self._opt, var), -math.inf if lo is None else lo,
                                  math.inf if hi is None else hi)

    def solve(self, options: SolveOptions, hold=(), sync=(), start: dict | _ModelValues | None = None,
              free_rows=(), costs=None) -> SolveResult:
        """One run: ``hold`` (variable, value) pairs held by their column bounds, ``sync`` variables'
        bounds copied first; ``free_rows`` (ConstraintData) left out of this run (their row bounds
        -inf, inf: a relaxation, as if deactivated); ``costs`` ((variable, cost) pairs) the objective of
        this run in place of the model's (every other cost 0, no offset). All restored after."""
        with clocks.deterministic_clock(options.deterministic, options.time_limit_s):
            with self._altered(free_rows, costs):
                return self._solve(options, hold, sync, start)

    @contextmanager
    def _altered(self, free_rows, costs):
        """The translated model with ``free_rows`` free and ``costs`` as its objective, restored after
        (nothing to alter before the first translation: :meth:`_solve` makes it first)."""
        if not free_rows and costs is None:
            yield
            return
        error = self._translated(clocks.now())
        if error is not None:
            raise SolverError(error.message)
        highs = pyomo_highs.highs_of(self._opt)
        lp = highs.getLp()
        rows = np.array(sorted({pyomo_highs.row_of(self._opt, con) for con in free_rows}), dtype=np.int32)
        lower, upper = np.asarray(lp.row_lower_)[rows], np.asarray(lp.row_upper_)[rows]
        cost, offset = np.asarray(lp.col_cost_, dtype=float), float(lp.offset_)
        try:
            if len(rows):
                highs.changeRowsBounds(len(rows), rows, np.full(len(rows), -highspy.kHighsInf),
                                       np.full(len(rows), highspy.kHighsInf))
            if costs is not None:
                new = np.zeros_like(cost)
                for var, c in costs:
                    new[pyomo_highs.column_of(self._opt, var)] = float(c)
                highs.changeColsCost(len(new), np.arange(len(new), dtype=np.int32), new)
                highs.changeObjectiveOffset(0.0)
            yield
        finally:
            if len(rows):
                highs.changeRowsBounds(len(rows), rows, lower, upper)
            if costs is not None:
                highs.changeColsCost(len(cost), np.arange(len(cost), dtype=np.int32), cost)
                highs.changeObjectiveOffset(offset)

    def _translated(self, t0: float) -> SolveResult | None:
        """The model translated into HiGHS where it is not yet (its time counted from ``t0``): None,
        or the translation's error (nothing kept then)."""
        if self._opt is None:
            self._opt, error = _translate(self.model, t0)
            if error is not None:
                self._opt = None
                return error
        return None

    def _solve(self, options: SolveOptions, hold, sync, start) -> SolveResult:
        t0 = clocks.now()
        warm = _use_start(self.model, start)
        error = self._translated(t0)
        if error is not None:
            return error
        highs = pyomo_highs.highs_of(self._opt)
        self.sync(sync)
        held = [(pyomo_highs.column_of(self._opt, var), var) for var, _ in hold]
        for (col, var), (_, value) in zip(held, hold):
            var.set_value(value, skip_validation=True)
            highs.changeColBounds(col, float(value), float(value))
        try:
            return _run(self._opt, options, t0, warm)
        finally:
            for col, var in held:
                lo, hi = var.bounds
                highs.changeColBounds(col, -math.inf if lo is None else lo, math.inf if hi is None else hi)


def _use_start(model, start) -> bool:
    if start is MODEL_VALUES:
        return True
    if not start:
        return False
    wall = time.perf_counter()
    count = apply_start(model, start)
    clocks.clock().charge(clocks.model_io_work_s(len(start)), "model-io", time.perf_counter() - wall, columns=len(start))
    return count > 0


def _translate(model, t0: float):
    """Pyomo's HiGHS interface with the model translated: (interface, None), or (None, an error result)."""
    wall = time.perf_counter()
    try:
        opt = pyomo_highs.translate(model)
        highs = pyomo_highs.highs_of(opt)
        nonzeros, columns = highs.getNumNz(), highs.getNumCol()
        clocks.clock().charge(clocks.translation_work_s(nonzeros, columns), "translate", time.perf_counter() - wall,
                              nonzeros_and_columns=nonzeros + columns)
    except pyomo_highs.PyomoInterfaceError:
        raise
    except Exception as exc:  # a model HiGHS cannot take is reported, not raised
        return None, SolveResult(ERROR, None, None, None, clocks.now() - t0, None, [], f"model rejected: {exc}")
    return opt, None


def _run(opt, options: SolveOptions, t0: float, warm: bool) -> SolveResult:
    """Run HiGHS on a translated model under ``options`` (the time limit counted from ``t0``):
    options and limits set, the callbacks subscribed, the run, and its result read back."""
    progress = _Progress(options)
    progress.before_s = max(clocks.clock().peek() - t0, 0.0)  # the translation's seconds (a peek: no work)
    # Pyomo's interface translated the model; HiGHS is run here directly (Pyomo's own run would
    # capture the progress lines into its logger)
    highs = pyomo_highs.highs_of(opt)
    opt.config.time_limit = options.time_limit_s
    opt.config.mip_gap = options.mip_gap
    opt.config.warmstart = warm
    clock = clocks.clock()
    progress.nonzeros = highs.getNumNz()
    wall_limit_s, meter = _set_options(highs, options, t0, clock)
    progress.meter = meter  # before, a run's lines stood still at 0 s through its root node
    _quiet_pyomo_on_interrupt()
    io_wall = time.perf_counter()
    if warm:
        pyomo_highs.load_warm_start(opt)
    io_wall = time.perf_counter() - io_wall
    raised: list[BaseException] = []
    subscriptions = [(callback, _guarded(fn, raised)) for callback, fn in
                     _limit_callbacks(highs, progress, clock, wall_limit_s, meter)]
    for callback, fn in subscriptions:
        callback.subscribe(fn)
    progress.t0 = time.perf_counter()
    try:
        # HiGHS keeps one thread pool per process, sized by the first run; another HiGHS run in the
        # process (an LP of the strategy) may have sized it differently, and a run asking for other
        # ``threads`` then fails, so the pool is rebuilt for this run
        highspy.Highs.resetGlobalScheduler(True)
        highs.run()
        read_wall = time.perf_counter()
        res = pyomo_highs.read_back(opt)
        io_wall += time.perf_counter() - read_wall
    except Exception as exc:
        return SolveResult(ERROR, None, None, None, clocks.now() - t0, None, progress.trace, str(exc))
    finally:
        for callback, fn in subscriptions:
            callback.unsubscribe(fn)
    if raised:  # HiGHS reads an exception in a callback as its own solve error: the caller gets the exception
        raise raised[0]
    # the start given to HiGHS and the plan read back into the model: work in the model's columns
    columns = highs.getNumCol() * (2 if warm else 1)
    clock.charge(clocks.model_io_work_s(columns), "model-io", io_wall, columns=columns)
    if clock.deterministic:
        if highs.getModelStatus() == highspy.HighsModelStatus.kTimeLimit:  # HiGHS's own check of the safety limit
            clock.break_determinism(f"a HiGHS run hit the wall-clock safety limit of {wall_limit_s:.0f} s")
        info = highs.getInfo()
        # the run's work, its seconds in deterministic mode: the meter's estimate, or its presolve
        # and iterations where more (a run that ended before the meter stopped it)
        elapsed = max(meter.work_s(), clocks.highs_work_s(progress.nonzeros, info.simplex_iteration_count))
        _charge_mip(clock, meter, elapsed, read_wall - progress.t0, info.simplex_iteration_count)
    else:
        elapsed = time.perf_counter() - progress.t0
    return _read_result(opt, highs, res, options, progress, elapsed)


def _free_nonzeros(highs) -> int:
    """The nonzeros of the model's columns that are not fixed (lower < upper): what HiGHS's presolve
    leaves of a model whose positions or assignment are held. Recorded in the ledger beside the model's
    nonzeros (the rates' feature) for a fit that tells a held completion from a free search."""
    lp = highs.getLp()
    matrix = lp.a_matrix_
    free = np.asarray(lp.col_lower_) < np.asarray(lp.col_upper_)
    if matrix.format_ == highspy.MatrixFormat.kRowwise:  # the index holds each nonzero's column
        return int(free[np.asarray(matrix.index_, dtype=np.int64)].sum()) if free.size else 0
    return int(np.diff(np.asarray(matrix.start_))[free].sum()) if free.size else 0


def _charge_mip(clock, meter, work_s: float, wall_s: float, iterations: int) -> None:
    """Charge a MIP run's work to the clock, its root node's and its nodes' apart (the ledger's kinds);
    each kind's features with the model's nonzeros and (``free_``) its unfixed columns' nonzeros."""
    root_wall = wall_s if meter.root_wall_s is None else meter.root_wall_s
    free = meter.free_nonzeros
    if meter.work_s() >= work_s:
        clock.charge(meter.root_work_s(), "mip-root", root_wall, nonzero_checks=meter.nonzeros * meter.root_checks,
                     free_nonzero_checks=free * meter.root_checks,
                     scaled_nonzero_checks=meter.root_work_s() * clocks.NONZERO_ROOT_CHECKS_PER_S)
        clock.charge(meter.node_work_s(), "mip-nodes", wall_s - root_wall, nonzero_nodes=meter.nonzeros * meter.nodes,
                     free_nonzero_nodes=free * meter.nodes)
    else:  # ended before the meter's estimate caught up with its presolve and iterations
        clock.charge(work_s, "mip-iterations", wall_s, nonzero_iterations=meter.nonzeros * max(iterations, 0),
                     nonzeros=meter.nonzeros, free_nonzero_iterations=free * max(iterations, 0), free_nonzeros=free)


def _set_options(highs, options: SolveOptions, t0: float, clock):
    """HiGHS's options for a run: its time limit (what is left since ``t0``; in deterministic mode a
    wall-clock safety limit, the work meter doing the stopping), gap, threads, seed and the caller's
    own. Returns (the wall-clock limit [s], the work meter or None)."""
    highs.setOptionValue("output_flag", False)
    # the time limit covers the translation of the model too (seconds for a large one); HiGHS is
    # given a little less, because inside presolve it notices its limit late (seen: 2-7 s on a model
    # with a 127-triangle TIN), and the callbacks stop it at the limit itself anywhere else
    left_s = max(float(options.time_limit_s) - (clocks.now() - t0), 0.0)
    meter = None
    if clock.deterministic:
        # work, not time: the meter stops the run at a limit check; the wall clock only as a safety net
        wall_limit_s = max(min(clocks.safety_limit_s(left_s), clock.wall_left_s() - options.wall_reserve_s), 0.0)
        meter = clocks.WorkMeter(highs.getNumNz(), left_s, free_nonzeros=_free_nonzeros(highs),
                                 full_model=options.full_model)
        highs.setOptionValue("time_limit", wall_limit_s)
    else:
        lag = min(PRESOLVE_LAG_S, 0.1 * float(options.time_limit_s))
        wall_limit_s = left_s
        highs.setOptionValue("time_limit", max(left_s - lag, 0.1))
    highs.setOptionValue("mip_rel_gap", float(options.mip_gap))
    defaults = {"threads": 1, "random_seed": 0, "mip_max_improving_sols": highspy.kHighsIInf,
                "presolve_rule_off": 0}  # a session's earlier run may have set them
    for key, value in {**defaults, "threads": options.threads, "random_seed": options.seed,
                       **options.highs_options}.items():
        highs.setOptionValue(key, value)
    return wall_limit_s, meter


def _guarded(fn, raised: list):
    """``fn`` as a HiGHS callback that stops the run at its first exception and keeps it in ``raised``
    (HiGHS would end the run as kSolveError, and the exception's cause would be lost)."""
    def callback(event) -> None:
        if raised:
            event.interrupt()
            return
        try:
            fn(event)
        except BaseException as exc:  # noqa: BLE001 - re-raised by the run once HiGHS has stopped
            raised.append(exc)
            event.interrupt()
    return callback


def _limit_callbacks(highs, progress: _Progress, clock, wall_limit_s: float, meter) -> list:
    """(callback, function) pairs for a run: the progress trace, the wall-clock deadline and, in
    deterministic mode, the work meter's stop."""
    # HiGHS checks its time limit only now and then (seen: 10 s late inside a large root LP); the
    # LP and MIP callbacks stop it at the wall-clock deadline
    deadline = time.perf_counter() + wall_limit_s

    def stop_at_deadline(event) -> None:
        if time.perf_counter() > deadline:
            if clock.deterministic:
                clock.break_determinism(f"a HiGHS run hit the wall-clock safety limit of {wall_limit_s:.0f} s")
            event.interrupt()

    def stop_on_work(event) -> None:
        out = event.data_out
        if meter.over(out.mip_node_count, math.isfinite(out.mip_primal_bound)):
            event.interrupt()

    def clear_interrupt(event) -> None:
        # HiGHS keeps the interrupt flag of its callback input from one run to the next: a session's
        # run after an interrupted one stopped at its first check (seen: a final solve after a
        # completion stopped at its limit); each check starts uninterrupted
        event.interrupt(False)
    subscriptions = [(highs.cbMipInterrupt, clear_interrupt), (highs.cbSimplexInterrupt, clear_interrupt),
                     (highs.cbMipImprovingSolution, progress.on_solution), (highs.cbMipInterrupt, progress.on_interrupt),
                     (highs.cbSimplexInterrupt, stop_at_deadline), (highs.cbMipInterrupt, stop_at_deadline)]
    if meter is not None:
        subscriptions.append((highs.cbMipInterrupt, stop_on_work))
    return subscriptions


def _read_result(opt, highs, res, options: SolveOptions, progress: _Progress, elapsed: float) -> SolveResult:
    """The run's status, objective, bound and trace (an interrupted run read as stopped at its limit),
    the plan's values loaded into the model where there is one."""
    tc = res.termination_condition
    if highs.getModelStatus() == highspy.HighsModelStatus.kInterrupt:  # stopped at the deadline (callback)
        tc = TerminationCondition.maxTimeLimit
        info = highs.getInfo()
        if pyomo_highs.has_solution_values(opt):  # Pyomo does not read an interrupted run's plan
            res.best_feasible_objective = info.objective_function_value
        res.best_objective_bound = info.mip_dual_bound if info.mip_node_count >= 0 else None
    objective = res.best_feasible_objective
    bound = res.best_objective_bound
    objective = None if objective is None or not math.isfinite(objective) else float(objective)
    bound = None if bound is None or not math.isfinite(bound) else float(bound)
    if objective is not None:
        res.solution_loader.load_vars()
    if tc == TerminationCondition.optimal and objective is not None:
        status, message = OPTIMAL, f"proven within the {100 * options.mip_gap:g} % gap"
    elif tc == TerminationCondition.infeasible:
        status, message = INFEASIBLE, "HiGHS proved that no plan satisfies the constraints"
    elif objective is not None:
        status, message = FEASIBLE, f"stopped ({tc.name}) with a plan that is not proven optimal"
    else:
        status, message = NO_PLAN, f"stopped ({tc.name}) before any plan was found"
    first = progress.first_plan_s if progress.first_plan_s is not None else (elapsed if objective is not None else None)
    progress.trace.append((elapsed, objective, bound))
    return SolveResult(status, objective, bound, relative_gap(objective, bound), elapsed, first, progress.trace, message)


def write_mps(model, path: str | Path) -> Path:
    """Write the model as a (free) MPS file with readable names, so any solver can be tried on it."""
    path = Path(path)
    with atomic_path(path, suffix=".mps") as tmp:
        model.write(str(tmp), format="mps", io_options={"symbolic_solver_labels": True})
    return path
