"""One time budget for every phase of a solve, with the progress lines a user watches.

The user's time limit is a promise: the strategy's phases (mission bound, starts, completions,
probes, the final solve) all draw on one :class:`Budget`, each phase asks for at most what is left,
and the seconds each phase used are recorded. Progress lines name the phase and the seconds since the
solve began; a long phase prints a line at least every ``every_s`` seconds (:meth:`Budget.tick`).
"""

from __future__ import annotations

import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass

from planner.model import progress
from planner.model.clock import clock, now


@dataclass
class _Said:
    """The last line a budget (or one of its sub-budgets) printed: when (the budget's clock, since
    its start) and what; :meth:`Budget.tick` decides by ``at_s``, the heartbeat shows ``message``."""
    at_s: float = -1e9
    message: str | None = None
    wall: float = 0.0  # time.perf_counter() when it was said (a work clock's at_s stands still in HiGHS)


class Budget:
    """Seconds left of a time limit that started at ``started_at`` (planner.model.clock.now(): wall
    seconds, or work seconds in deterministic mode)."""

    def __init__(self, time_limit_s: float, started_at: float | None = None, progress: bool = False,
                 every_s: float = 10.0, out=None):
        self.time_limit_s = float(time_limit_s)
        self.t0 = now() if started_at is None else float(started_at)
        self.deadline = self.t0 + self.time_limit_s
        self.created = self.t0
        self.progress = progress
        self.every_s = every_s
        self.out = out or sys.stdout
        self.phases: dict[str, float] = {}
        self.best: str | None = None  # one line on the best plan so far, shown by tick()
        self.bound: str | None = None  # the whole problem's bound, once known (shown by the heartbeat)
        self._phase: str | None = None
        self._said = _Said()  # the last line printed (shared with sub-budgets)
        self.on_tick = None  # called by every tick(), where set (shared with sub-budgets made later)

    def elapsed(self) -> float:
        return now() - self.t0

    def left(self) -> float:
        """Seconds left; none once a deterministic solve ran past its promise (planner.model.clock)."""
        return 0.0 if clock().past_promise() else self.deadline - now()

    def elapsed_share(self) -> float:
        """The share of this budget (from its start or, for a sub-budget, its creation) spent."""
        span = self.deadline - self.created
        return 1.0 if span <= 0 else (now() - self.created) / span

    def expired(self, reserve_s: float = 0.0) -> bool:
        return self.left() <= reserve_s

    def allow(self, wanted_s: float, reserve_s: float = 0.0) -> float:
        """At most ``wanted_s`` seconds, and no more than is left after ``reserve_s`` (never below 0)."""
        return max(0.0, min(float(wanted_s), self.left() - reserve_s))

    def sub(self, wanted_s: float) -> "Budget":
        """A budget ending ``wanted_s`` from now, or with this one if that is sooner: one part of a
        phase. It prints this budget's lines (same clock, same phase)."""
        child = Budget(self.time_limit_s, self.t0, self.progress, self.every_s, self.out)
        child.created = now()
        child.deadline = min(self.deadline, child.created + max(0.0, wanted_s))
        child.best, child.bound, child._phase, child._said = self.best, self.bound, self._phase, self._said
        child.on_tick = self.on_tick
        return child

    def extend(self, seconds: float) -> None:
        """Let this (sub-)budget end ``seconds`` from now instead."""
        self.created = now()
        self.deadline = self.created + max(0.0, seconds)

    @property
    def last_message(self) -> str | None:
        return self._said.message

    @property
    def last_said_s(self) -> float:
        return self._said.at_s

    def say(self, message: str) -> None:
        self._said.at_s, self._said.message, self._said.wall = self.elapsed(), message, time.perf_counter()
        if self.progress:
            print(f"  {self._said.at_s:7.1f} s  {message}", file=self.out, flush=True)
            progress.report(message, self._said.at_s, self.time_limit_s)

    def tick(self, detail: str = "") -> None:
        """A line if none was printed for ``every_s`` seconds: the phase, what it is doing, the best so
        far; first ``on_tick`` where set (work done elsewhere taken in while a phase runs)."""
        if self.on_tick is not None:
            self.on_tick()
        if self.elapsed() - self._said.at_s >= self.every_s:
            parts = [p for p in (self._phase, detail, self.best and f"best: {self.best}") if p]
            self.say("; ".join(parts) or "working")

    @contextmanager
    def phase(self, name: str):
        """Time a phase; its seconds are added to ``phases[name]``."""
        outer, self._phase = self._phase, name
        start = now()
        try:
            yield self
        finally:
            self.phases[name] = self.phases.get(name, 0.0) + now() - start
            self._phase = outer

    def shares(self) -> dict[str, float]:
        """Each phase's seconds as a share of the time limit."""
        return {k: v / self.time_limit_s for k, v in self.phases.items()}
