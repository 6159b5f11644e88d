"""Prefect's run loggers without the traceback of an error dtnplan names, and without Prefect's lines
about its own run states unless asked for.

A stage that raises a :class:`~terrain.errors.DtnplanError` (a full disk, an input found bad inside a
stage) fails its task and flow run, and Prefect logs each failure with its traceback: forty lines
around the one the ``dtnplan`` command prints. The filter keeps Prefect's line (which run failed, with
the error's message) and drops the traceback; any other exception is a bug and keeps it.

Prefect also logs every task and flow run's state at INFO ("Finished in state Completed()",
"Beginning flow run ..."): a quarter of a run's console. :class:`WithoutStateLines` drops those
(never a warning or an error: a failed state stays) unless ``DTNPLAN_VERBOSE`` is set or
:func:`show_state_lines` asked for them (``dtnplan run --verbose``).
"""

from __future__ import annotations

import logging
import os

from terrain.errors import DtnplanError

#: Prefect's loggers that report a failed task or flow run
RUN_LOGGERS = ("prefect.task_runs", "prefect.flow_runs")


class NamedErrorsWithoutTraceback(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        if record.exc_info and isinstance(record.exc_info[1], DtnplanError):
            record.exc_info = None
            record.exc_text = None
        return True


#: how Prefect's INFO lines about its own run states begin
STATE_LINES = ("Finished in state", "Beginning flow run", "Beginning subflow run", "Created task run",
               "Created flow run", "Created subflow run", "Executing ", "View at ")

_show_state_lines = False


def show_state_lines(show: bool = True) -> None:
    """Let Prefect's run-state lines through (``dtnplan run --verbose``)."""
    global _show_state_lines
    _show_state_lines = show


class WithoutStateLines(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        if _show_state_lines or os.environ.get("DTNPLAN_VERBOSE") or record.levelno >= logging.WARNING:
            return True
        return not str(record.msg).startswith(STATE_LINES)


def install() -> None:
    """Add the filters to Prefect's run loggers (once)."""
    for name in RUN_LOGGERS:
        logger = logging.getLogger(name)
        for kind in (NamedErrorsWithoutTraceback, WithoutStateLines):
            if not any(isinstance(f, kind) for f in logger.filters):
                logger.addFilter(kind())
