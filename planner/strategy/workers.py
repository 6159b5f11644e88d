"""One plan on many workers: the strategy's independent work (a start's completion in its corridor,
planner.strategy.long_missions) handed to an executor, while the main process goes on finding starts.

The library knows no cluster: an executor is anything with ``submit(fn, *args)`` returning a future
with ``result()`` (a ``concurrent.futures`` executor, a Dask ``Client`` as flows.workers wraps it, or
:class:`InProcess`), set for a block by :func:`using`. Without one the strategy runs as it always
has, in-process and in order.

With an executor the starts are pipelined: each start's completion is submitted as soon as the start
is found, and its result is taken in (its work charged to the solve's clock, the goal and the best
plan updated) only once the next start has been found, or the starts are over. So the order in
which results are taken in, and the clock each decision reads, are the same for any number of
workers; a job runs on a clock of its own (a fresh context, :func:`run_isolated`), and in
deterministic mode the plan does not depend on the number of workers, nor on whether there are any
beyond the main process (:class:`InProcess`).
"""

from __future__ import annotations

import contextvars
from concurrent.futures import Future
from contextlib import contextmanager

_EXECUTOR: contextvars.ContextVar = contextvars.ContextVar("dtnplan_executor", default=None)


@contextmanager
def using(executor):
    """Hand the strategy's independent work inside the block to ``executor`` (None: none)."""
    token = _EXECUTOR.set(executor)
    try:
        yield executor
    finally:
        _EXECUTOR.reset(token)


def current():
    """The executor of this context, or None."""
    return _EXECUTOR.get()


def run_isolated(fn, *args):
    """``fn(*args)`` in an empty context: its own (wall or work) clock, no progress listeners, as on a
    worker process."""
    return contextvars.Context().run(fn, *args)


class InProcess:
    """An executor that runs each job at once, in this process, isolated (:func:`run_isolated`): the
    pipelined strategy without other workers, the reference the workers' plans are compared with."""

    def submit(self, fn, *args) -> Future:
        future: Future = Future()
        try:
            future.set_result(run_isolated(fn, *args))
        except BaseException as exc:  # the caller's result() raises it
            future.set_exception(exc)
        return future
