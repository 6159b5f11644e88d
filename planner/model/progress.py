"""Listeners of a solve's progress lines, for whoever shows them beside the console (the Prefect
task's progress artefact, tasks.stages): each line the solver or the strategy prints is also handed,
with the seconds since the solve began and the solve's whole time limit, to every listener of the
current context. The library prints as before; it knows nothing of who listens."""

from __future__ import annotations

from contextlib import contextmanager
from contextvars import ContextVar
from typing import Callable

#: (line, seconds since the solve began, the solve's time limit [s]) -> None
Listener = Callable[[str, float, float], None]

_LISTENERS: ContextVar[tuple] = ContextVar("dtnplan_progress_listeners", default=())


@contextmanager
def listening(listener: Listener):
    """Hand every progress line of the solves run inside the block to ``listener`` too."""
    token = _LISTENERS.set(_LISTENERS.get() + (listener,))
    try:
        yield listener
    finally:
        _LISTENERS.reset(token)


def report(line: str, elapsed_s: float, total_s: float) -> None:
    """One progress line to the listeners (none: nothing happens)."""
    for listener in _LISTENERS.get():
        listener(line, float(elapsed_s), float(total_s))
