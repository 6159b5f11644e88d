"""The solver's callbacks (planner.model.highs): progress lines go to the sys.stdout of the moment (a
notebook, a test's capture or a redirect may replace it after import), and an exception in a callback
reaches the caller instead of ending the run as HiGHS's "solve error" (a no-plan in disguise)."""

import io
import sys

import numpy as np
import pyomo.environ as pyo
import pytest

from planner.model import highs as solver

#: presolve off so that HiGHS's branch and bound, and with it the callbacks, run on a small model
SEARCH = {"presolve": "off"}


def knapsack(n=25, seed=3):
    """A 0-1 knapsack (minimising the negated value) whose search finds several improving plans."""
    rng = np.random.default_rng(seed)
    weight, value = rng.integers(5, 40, n), rng.integers(5, 60, n)
    m = pyo.ConcreteModel()
    m.i = pyo.RangeSet(0, n - 1)
    m.x = pyo.Var(m.i, domain=pyo.Binary)
    m.cap = pyo.Constraint(expr=sum(int(weight[i]) * m.x[i] for i in m.i) <= int(weight.sum() // 3))
    m.obj = pyo.Objective(expr=-sum(int(value[i]) * m.x[i] for i in m.i))
    return m


def test_progress_goes_to_the_stdout_of_the_moment_not_the_one_at_import(monkeypatch):
    closed = io.StringIO()
    monkeypatch.setattr(sys, "stdout", closed)
    closed.close()  # the stream a first test (or cell) had: gone
    now = io.StringIO()
    monkeypatch.setattr(sys, "stdout", now)
    result = solver.solve_model(knapsack(), solver.SolveOptions(time_limit_s=20, mip_gap=0.0, progress=True,
                                                                progress_every_s=0.0, highs_options=SEARCH))
    assert result.status == solver.OPTIMAL and result.objective is not None
    assert "solve: incumbent" in now.getvalue()


def test_an_exception_in_a_callback_is_raised_not_read_as_a_solve_error(monkeypatch):
    class Broken(Exception):
        pass

    def on_solution(self, event):
        raise Broken("a bug in a callback")
    monkeypatch.setattr(solver._Progress, "on_solution", on_solution)
    with pytest.raises(Broken, match="a bug in a callback"):
        solver.solve_model(knapsack(), solver.SolveOptions(time_limit_s=20, progress=False, highs_options=SEARCH))


def test_progress_lines_reach_the_listeners_of_the_context_and_only_those():
    from planner.model import progress

    heard = []
    options = solver.SolveOptions(time_limit_s=20, mip_gap=0.0, progress=True, progress_every_s=0.0,
                                  highs_options=SEARCH)
    with progress.listening(lambda line, elapsed_s, total_s: heard.append((line, elapsed_s, total_s))):
        solver.solve_model(knapsack(), options)
    assert heard and all(line.startswith("solve: incumbent") and line.endswith("s left") for line, _, _ in heard)
    assert all(0.0 <= elapsed <= total == 20.0 for _, elapsed, total in heard)
    count = len(heard)
    solver.solve_model(knapsack(), options)  # outside the block: nobody listens
    assert len(heard) == count


def test_the_task_progress_listener_does_nothing_outside_a_prefect_task_run():
    from tasks.stages import task_progress

    assert task_progress()("a line", 1.0, 10.0) is None  # no run context: no artefact, no API call


def test_progress_lines_count_the_translation_before_the_run():
    """A line's time is the seconds since the solve began, translation included, and its time left
    what the limit leaves of that (a corridor's 22 s translation went unseen in the lines before)."""
    from planner.model import clock as clocks
    from planner.model import progress

    heard = []
    options = solver.SolveOptions(time_limit_s=20, mip_gap=0.0, progress=True, progress_every_s=0.0,
                                  highs_options=SEARCH, deterministic=True)
    with clocks.deterministic_clock() as work, \
            progress.listening(lambda line, elapsed_s, total_s: heard.append((line, elapsed_s))):
        solver.solve_model(knapsack(), options)
        translated_s = work.ledger["translate"]["work_s"]
    assert translated_s > 0 and heard
    assert all(elapsed >= translated_s for _, elapsed in heard)
    for line, elapsed in heard:
        left = float(line.rsplit("s left", 1)[0].split()[-1])
        assert left == pytest.approx(max(20.0 - elapsed, 0.0), abs=0.51)


def test_in_deterministic_mode_a_run_s_times_count_its_root_node():
    """A deterministic run's lines and trace are timed by its work: the root node's limit checks count,
    not only the nodes (before, a run stood at 0 s through its root: its lines stopped, and a plan the
    root found came at 0 s)."""
    from planner.model import clock as clocks

    options = solver.SolveOptions(time_limit_s=20, mip_gap=0.0, deterministic=True)
    with clocks.deterministic_clock() as work:
        result = solver.solve_model(knapsack(60), options)
        charged_s = sum(work.ledger.get(kind, {}).get("work_s", 0.0) for kind in ("mip-root", "mip-nodes"))
    assert result.has_plan and work.ledger["mip-root"]["count"] == 1
    assert 0.0 < result.first_plan_s <= charged_s + 1e-12
    assert all(0.0 <= t <= charged_s + 1e-12 for t, _, _ in result.trace)


def test_the_ledger_counts_the_nonzeros_of_the_unfixed_columns_beside_the_model_s():
    """A run's ledger features carry the nonzeros of its free columns too (statistics for the rates'
    fit): a session run holding half a knapsack's items (their column bounds, as a completion holds
    positions) counts the model's nonzeros in full and the free half apart."""
    from planner.model import clock as clocks

    model = knapsack(40)
    hold = [(var, 0) for var in list(model.x.values())[:20]]
    with clocks.deterministic_clock() as work:
        solver.HighsSession(model).solve(solver.SolveOptions(time_limit_s=20, mip_gap=0.0, deterministic=True),
                                         hold=hold)
    kind = next(k for k in ("mip-root", "mip-iterations") if k in work.ledger)
    entry = work.ledger[kind]
    full, free = (("nonzero_checks", "free_nonzero_checks") if kind == "mip-root"
                  else ("nonzeros", "free_nonzeros"))
    assert entry[free] == pytest.approx(entry[full] / 2)
