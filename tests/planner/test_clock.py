"""Deterministic mode (planner.model.clock): work, not wall seconds, and the same plan on every run."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pyomo.environ as pyo
import pytest

from planner import SolveOptions, plan_once, solve_model
from planner.model import clock as clocks
from planner.strategy.budget import Budget

from .tiny import flat_grid, flat_tin, relay_scenario

ROOT = Path(__file__).resolve().parents[2]


def test_the_work_clock_never_reads_the_wall_clock_and_counts_what_it_is_charged():
    with clocks.deterministic_clock() as work:
        assert clocks.clock() is work and work.deterministic
        first = clocks.now()
        time.sleep(0.05)  # wall time passes; work does not
        second = clocks.now()
        assert second - first == pytest.approx(clocks.QUERY_WORK_S, abs=1e-12)
        work.charge(2.5)
        assert clocks.now() - second == pytest.approx(2.5 + clocks.QUERY_WORK_S, abs=1e-12)
        with clocks.deterministic_clock(False) as inner:  # nested: the same clock
            assert inner is work
        with clocks.deterministic_clock() as inner:  # a deterministic phase inside: counts on the same clock
            assert inner is work
    assert not clocks.clock().deterministic


def test_a_budget_on_the_work_clock_runs_out_after_a_fixed_number_of_checks():
    def checks_until_expired():
        with clocks.deterministic_clock():
            budget = Budget(1.0)
            n = 0
            while not budget.expired():
                n += 1
            return n
    assert checks_until_expired() == checks_until_expired() == int(round(1.0 / clocks.QUERY_WORK_S)) - 1


def knapsack(n=60):
    """A MIP that takes HiGHS many nodes: 0/1 knapsack with correlated weights and values."""
    m = pyo.ConcreteModel()
    m.x = pyo.Var(range(n), domain=pyo.Binary)
    w = [37 + (17 * i) % 23 for i in range(n)]
    m.objective = pyo.Objective(expr=-sum((w[i] + 5) * m.x[i] for i in range(n)))
    m.cap = pyo.Constraint(expr=sum(w[i] * m.x[i] for i in range(n)) <= sum(w) // 2 + 0.5)
    m.odd = pyo.Constraint(expr=sum(m.x[i] for i in range(0, n, 2)) <= n // 3)
    return m


def test_a_deterministic_highs_run_is_charged_its_work_and_stops_on_it():
    m = knapsack()
    with clocks.deterministic_clock() as work:
        result = solve_model(m, SolveOptions(time_limit_s=1e-3, mip_gap=0.0, progress=False))
        # the solve's seconds are its translation into HiGHS and the run, both charged as work
        assert set(work.ledger) >= {"translate"} and len(work.ledger) >= 2
        assert result.solve_s > 0 and work.work_s == pytest.approx(sum(e["work_s"] for e in work.ledger.values()))
        assert result.solve_s <= work.work_s + 3 * clocks.QUERY_WORK_S
    assert result.status in ("feasible", "no_plan", "optimal")
    again = solve_model(knapsack(), SolveOptions(time_limit_s=1e-3, mip_gap=0.0, progress=False, deterministic=True))
    assert (again.status, again.objective, again.solve_s) == (result.status, result.objective, result.solve_s)
    full = solve_model(knapsack(), SolveOptions(time_limit_s=60, mip_gap=0.0, progress=False, deterministic=True))
    assert full.status == "optimal" and full.solve_s > result.solve_s


def hard_mip(n=90, m=45):
    """A random multi-dimensional 0/1 knapsack that takes HiGHS far longer than a second."""
    import random

    rng = random.Random(0)
    model = pyo.ConcreteModel()
    model.x = pyo.Var(range(n), domain=pyo.Binary)
    model.objective = pyo.Objective(expr=-sum(rng.uniform(1, 10) * model.x[j] for j in range(n)))
    model.rows = pyo.ConstraintList()
    for _ in range(m):
        a = [rng.uniform(1, 10) for _ in range(n)]
        model.rows.add(sum(a[j] * model.x[j] for j in range(n)) <= sum(a) / 3)
    return model


def test_a_deterministic_solve_keeps_its_time_limits_promise_and_says_it_left_deterministic_mode():
    # the work meter would let this run go on for 10^4 work seconds; the promise (PROMISE_FACTOR x the
    # limit) stops it at the wall clock, and the clock records that the plan is no longer reproducible
    with clocks.deterministic_clock() as work:
        work.wall_deadline = time.perf_counter() + 1.0
        started = time.perf_counter()
        result = solve_model(hard_mip(), SolveOptions(time_limit_s=1e4, mip_gap=0.0, progress=False, deterministic=True))
        assert time.perf_counter() - started < 5.0
    assert result.status != "optimal"
    assert work.broken is not None and "safety limit" in work.broken
    from planner.strategy.budget import Budget

    with clocks.deterministic_clock() as late:  # past the promise every budget of the solve is spent
        budget = Budget(1e4)
        assert budget.left() > 0 and late.broken is None
        late.wall_deadline = time.perf_counter() - 1.0
        assert budget.left() == 0.0 and budget.expired() and late.broken is not None
    with clocks.deterministic_clock(limit_s=100.0) as promised:
        assert 100.0 * clocks.PROMISE_FACTOR < promised.wall_left_s() <= 100.0 * clocks.PROMISE_FACTOR + clocks.PROMISE_MARGIN_S


def test_a_resumed_solve_is_held_to_the_users_limits_promise_not_its_first_phases(monkeypatch):
    """Iteration 2 of a loop resumes from the previous plan with sub-solves of a few seconds; the first
    of them used to make the promise (the first limit given counts), so the final solve of small-014
    got 10 wall seconds of its 44 work seconds and no plan. plan_once gives the user's limit first."""
    import planner.planning as planning

    seen = {}

    def spy(*args, **kwargs):
        work = clocks.clock()
        with clocks.deterministic_clock(True, 2.0):  # a phase's short sub-solve asks for its own limit
            seen["left_s"] = work.wall_left_s()
        raise RuntimeError("stop here")
    monkeypatch.setattr(planning, "_plan_once", spy)
    sc = relay_scenario(0.0)
    with pytest.raises(RuntimeError, match="stop here"):
        plan_once(sc, flat_tin(flat_grid()), solve_options=SolveOptions(time_limit_s=60.0, deterministic=True,
                                                                          progress=False))
    assert seen["left_s"] > 60.0 * clocks.PROMISE_FACTOR  # the user's 60 s, not the phase's 2 s


def test_the_meter_stops_a_run_with_a_plan_at_its_work_and_one_without_after_the_floor():
    nonzeros = int(clocks.NONZERO_ROOT_CHECKS_PER_S)  # one root check is 1 work second
    meter = clocks.WorkMeter(nonzeros=nonzeros, limit_s=1.0)
    assert meter.over(0, has_plan=True)
    starved = clocks.WorkMeter(nonzeros=nonzeros, limit_s=1.0)
    stops = [starved.over(0, has_plan=False) for _ in range(clocks.MIN_ROOT_CHECKS_WITHOUT_PLAN)]
    assert stops[-1] and not any(stops[:-1])


def test_the_full_model_s_root_checks_cost_more_than_linearly_with_its_size():
    """The final solve's meter (full_model) charges a root check sqrt(unfixed nonzeros / the knee) times
    the linear charge above the knee; a completion's held columns and the probes keep the linear one."""
    knee = clocks.FULL_MODEL_CHECK_NONZEROS
    linear = 4 * knee / clocks.NONZERO_ROOT_CHECKS_PER_S
    assert clocks.WorkMeter(4 * knee, 10.0).check_work_s() == pytest.approx(linear)
    assert clocks.WorkMeter(4 * knee, 10.0, full_model=True).check_work_s() == pytest.approx(2 * linear)
    held = clocks.WorkMeter(4 * knee, 10.0, free_nonzeros=knee // 2, full_model=True)
    assert held.check_work_s() == pytest.approx(linear)  # below the knee: linear
    meter = clocks.WorkMeter(4 * knee, 3 * 2 * linear - 1e-9, full_model=True)
    assert [meter.over(0, has_plan=True) for _ in range(3)] == [False, False, True]
    # without a plan the final solve stops at its work too: no floor of root checks
    starved = clocks.WorkMeter(4 * knee, 3 * 2 * linear - 1e-9, full_model=True)
    assert [starved.over(0, has_plan=False) for _ in range(3)] == [False, False, True]


PLAN_SCRIPT = """
import hashlib, json, sys
sys.path.insert(0, {root!r})
from planner import SolveOptions, plan_once
from tests.planner.tiny import flat_grid, flat_tin, relay_scenario
grid = flat_grid()
result = plan_once(relay_scenario(0.0), flat_tin(grid), grid=grid,
                   solve_options=SolveOptions(time_limit_s=8.0, progress=False, deterministic=True))
digest = hashlib.sha256(result.plan.trajectory.to_parquet(index=False) + result.plan.flows.to_parquet(index=False))
print(json.dumps({{"plan": digest.hexdigest(), "objective": result.solve.objective, "solve_s": result.solve.solve_s,
                  "deterministic": result.solve.deterministic, "ok": bool(result.checker_ok)}}))
"""


def test_deterministic_plans_are_identical_across_processes_and_hash_seeds():
    """Two processes (other PYTHONHASHSEEDs, one loaded by a busy loop) give the same plan, bit for bit."""
    def plan(seed: str, busy: bool):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        load = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if busy else None
        try:
            out = subprocess.run([sys.executable, "-c", PLAN_SCRIPT.format(root=str(ROOT))], env=env, cwd=ROOT,
                                 capture_output=True, text=True, timeout=300, check=True)
        finally:
            if load is not None:
                load.kill()
        return json.loads(out.stdout.strip().splitlines()[-1])
    a, b = plan("1", False), plan("2", True)
    assert a == b
    assert a["deterministic"] and a["ok"]


def test_plan_once_in_deterministic_mode_reports_work_and_wall_seconds():
    grid = flat_grid()
    result = plan_once(relay_scenario(0.0), flat_tin(grid), grid=grid,
                       solve_options=SolveOptions(time_limit_s=8.0, progress=False, deterministic=True))
    s = result.solve
    assert s.deterministic and s.wall_s > 0 and s.solve_s > 0
    assert result.checker_ok
    assert s.summary()["deterministic"] is True
    wall = plan_once(relay_scenario(0.0), flat_tin(grid), grid=grid,
                     solve_options=SolveOptions(time_limit_s=8.0, progress=False))
    assert not wall.solve.deterministic and wall.solve.summary()["deterministic"] is False


def test_a_wall_reserve_ends_a_deterministic_run_before_the_promise():
    # the final solve without a plan keeps wall seconds for the finding that follows it: its HiGHS
    # run's wall limit ends that much before the promise (1.25 x 100 + 10 = 135 s)
    import highspy

    from planner.model import clock as clocks
    from planner.model.highs import SolveOptions, _set_options

    with clocks.deterministic_clock(True, 100.0) as c:
        t0 = clocks.now()
        plain, _ = _set_options(highspy.Highs(), SolveOptions(time_limit_s=100.0, deterministic=True), t0, c)
        kept, _ = _set_options(highspy.Highs(), SolveOptions(time_limit_s=100.0, deterministic=True,
                                                             wall_reserve_s=30.0), t0, c)
    assert 134.0 <= plain <= 135.0 and abs(plain - kept - 30.0) < 0.5
