"""The planner's errors under the project's one base, :class:`terrain.errors.DtnplanError`.

:class:`planner.scenario.schema.ScenarioError` (bad scenario input, naming file, field and value) lives with
the scenario schema; the solver's and the exports' errors are here.
"""

from __future__ import annotations

from terrain.errors import DtnplanError


class SolverError(DtnplanError, RuntimeError):
    """HiGHS failed on one of the strategy's own programmes (the MILP's failures are a status, see
    planner.model.highs)."""


class ExportError(DtnplanError, ValueError):
    """An export option or an exported file that cannot be used (the message names the option or file)."""


__all__ = ["DtnplanError", "ExportError", "SolverError"]
