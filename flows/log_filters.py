"""Prefect's run loggers without the traceback of an error dtnplan names.

A stage that raises a :class:`~terrain.errors.DtnplanError` (a full disk, an input found bad inside a
stage) fails its task and flow run, and Prefect logs each failure with its traceback: forty lines
around the one the ``dtnplan`` command prints. The filter keeps Prefect's line (which run failed, with
the error's message) and drops the traceback; any other exception is a bug and keeps it.
"""

from __future__ import annotations

import logging

from terrain.errors import DtnplanError

#: Prefect's loggers that report a failed task or flow run
RUN_LOGGERS = ("prefect.task_runs", "prefect.flow_runs")


class NamedErrorsWithoutTraceback(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        if record.exc_info and isinstance(record.exc_info[1], DtnplanError):
            record.exc_info = None
            record.exc_text = None
        return True


def install() -> None:
    """Add the filter to Prefect's run loggers (once)."""
    for name in RUN_LOGGERS:
        logger = logging.getLogger(name)
        if not any(isinstance(f, NamedErrorsWithoutTraceback) for f in logger.filters):
            logger.addFilter(NamedErrorsWithoutTraceback())
