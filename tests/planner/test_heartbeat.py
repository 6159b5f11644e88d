"""The heartbeat (planner.strategy.heartbeat): a line at least every ``every_s`` wall seconds while a
step runs silent, on the console and to the progress listeners, and no work charged to the clock."""

import io
import time

from planner.model import clock as clocks
from planner.model import progress
from planner.strategy.budget import Budget
from planner.strategy.heartbeat import Heartbeat


def _budget(out, every_s=0.3, limit_s=60.0):
    return Budget(limit_s, progress=True, every_s=every_s, out=out)


def test_a_silent_step_gets_lines_naming_phase_step_best_bound_and_time_left():
    out, heard = io.StringIO(), []
    with progress.listening(lambda line, elapsed_s, total_s: heard.append((line, total_s))):
        budget = _budget(out)
        with Heartbeat(budget) as beat, budget.phase("starts"):
            budget.bound = "J >= 9600.00"
            budget.best = "objective 9975.09 (99 steps)"
            budget.say("start: plan 1 (99 steps): its corridor's model")
            time.sleep(1.3)  # one long step without a word (a corridor's build)
    beats = [line for line in out.getvalue().splitlines() if "still on" in line]
    assert beat.beats >= 2 and len(beats) == beat.beats
    assert all("starts; still on: start: plan 1 (99 steps): its corridor's model (since 0 s)" in b for b in beats)
    assert all("best: objective 9975.09 (99 steps); bound J >= 9600.00" in b and "s left" in b for b in beats)
    # the same lines reach the listeners (the Prefect task's progress), with the solve's limit
    assert sum("still on" in line and total == 60.0 for line, total in heard) == beat.beats


def test_lines_printed_by_others_hold_it_back():
    out = io.StringIO()
    budget = _budget(out, every_s=0.6)
    with Heartbeat(budget) as beat:
        for _ in range(8):  # HiGHS's progress lines, every 0.2 s
            progress.report("solve: incumbent ...", 0.0, 60.0)
            time.sleep(0.2)
    assert beat.beats == 0
    with Heartbeat(budget) as beat:
        time.sleep(1.0)
    assert beat.beats >= 1


def test_it_charges_no_work_and_stops_with_the_block():
    out = io.StringIO()
    with clocks.deterministic_clock() as work:
        budget = _budget(out, every_s=0.2)
        before = work.peek()
        with Heartbeat(budget) as beat:
            time.sleep(0.9)
        assert work.peek() == before  # its readings are peeks: a deterministic solve's work is unchanged
    assert beat.beats >= 2
    printed = out.getvalue()
    time.sleep(0.5)
    assert out.getvalue() == printed  # the thread has stopped


def test_a_quiet_budget_gets_no_thread():
    budget = Budget(60.0, progress=False, every_s=0.1, out=io.StringIO())
    with Heartbeat(budget) as beat:
        time.sleep(0.4)
    assert beat.beats == 0 and beat._thread is None


def test_in_deterministic_mode_its_lines_say_how_long_the_step_has_run_in_wall_seconds():
    """A work clock stands still while HiGHS runs (its work is charged when the run ends): the lines
    of one long step then carry one time; each says how many wall seconds the step has run so far."""
    out = io.StringIO()
    with clocks.deterministic_clock():
        budget = _budget(out, every_s=0.3)
        with Heartbeat(budget) as beat, budget.phase("final"):
            budget.say("final solve of the full model")
            time.sleep(1.4)
    waits = [int(line.rsplit("since 0 s, ", 1)[1].split(" wall s ago")[0])
             for line in out.getvalue().splitlines() if "still on" in line]
    assert beat.beats >= 3 and len(waits) == beat.beats
    assert waits == sorted(waits) and waits[-1] >= 1  # they advance with the wall clock
