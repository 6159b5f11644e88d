"""A progress line at least every ``Budget.every_s`` wall seconds, whatever the solve is doing.

The strategy's phases print where they decide something (planner.strategy.budget.Budget.say) and
HiGHS prints while it searches (planner.model.highs); in between, one step can run for a minute
without a word: a corridor's model being built or passed to HiGHS (50-67 s and 40-55 s on
``jacksboro-two-lines``), the mission bound over a million assignments. A :class:`Heartbeat` is a
daemon thread that, where no line was printed for ``every_s`` wall seconds, prints one: the phase,
the last thing said and since when, the best plan, the bound and the time left.

It only reads: the clock through ``peek`` (a work clock's ``now`` counts as work, and a thread's
readings would make a deterministic solve's work depend on the wall clock), the budget's phase and
lines, never the ``tick`` state the solve's own lines are decided by. So a deterministic solve does
the same work, and gives the same plan, with or without it.
"""

from __future__ import annotations

import contextvars
import threading
import time

from planner.model import progress
from planner.model.clock import clock

#: how often [s] the thread looks at the time since the last line
POLL_S = 0.5


class Heartbeat:
    """While active (a context manager), a line from ``budget`` whenever ``budget.every_s`` wall
    seconds passed without one (the budget's own lines and HiGHS's progress lines both count)."""

    def __init__(self, budget):
        self.budget = budget
        self.beats = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._last_wall = time.perf_counter()
        self._lock = threading.Lock()

    def heard(self, *_line) -> None:
        """A line was printed (a progress listener: HiGHS's lines and the budget's own)."""
        self._last_wall = time.perf_counter()

    def line(self) -> tuple[float, str]:
        """(seconds since the solve began, the line): phase, last line and since when, best plan,
        bound, seconds left (all on the solve's clock: work seconds in deterministic mode, where the
        wall seconds since the last line are added: HiGHS's work is counted when its run ends)."""
        b = self.budget
        elapsed_s = clock().peek() - b.t0
        phase = b._phase or "working"
        parts = [phase]
        if b.last_message:  # a tick's line names the phase already
            said = b.last_message.removeprefix(f"{phase}; ")
            since = f"since {b.last_said_s:.0f} s"
            if clock().deterministic:  # work seconds stand still while HiGHS runs: say how long it has
                since += f", {time.perf_counter() - b._said.wall:.0f} wall s ago"
            parts.append(f"still on: {said} ({since})")
        parts.append(f"best: {b.best}" if b.best else "no plan yet")
        if b.bound:
            parts.append(f"bound {b.bound}")
        parts.append(f"{max(0.0, b.deadline - clock().peek()):.0f} s left")
        return elapsed_s, "; ".join(parts)

    def _run(self) -> None:
        while not self._stop.wait(min(POLL_S, self.budget.every_s / 4)):
            if time.perf_counter() - self._last_wall < self.budget.every_s:
                continue
            elapsed_s, text = self.line()
            with self._lock:
                if self._stop.is_set():
                    return
                print(f"  {elapsed_s:7.1f} s  {text}", file=self.budget.out, flush=True)
                self.beats += 1
                progress.report(text, elapsed_s, self.budget.time_limit_s)
            self._last_wall = time.perf_counter()

    def __enter__(self) -> "Heartbeat":
        if not self.budget.progress:
            return self
        self._listening = progress.listening(self.heard)
        self._listening.__enter__()
        context = contextvars.copy_context()  # the clock, and the listeners (the Prefect task's progress)
        self._thread = threading.Thread(target=context.run, args=(self._run,), name="dtnplan-heartbeat",
                                        daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        if self._thread is None:
            return
        with self._lock:
            self._stop.set()
        self._thread.join()
        self._listening.__exit__(*exc)
