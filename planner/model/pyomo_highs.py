"""The one place that reaches into Pyomo's HiGHS interface (``pyomo.contrib.appsi.solvers.highs.Highs``).

dtnplan translates a model once with Pyomo's persistent HiGHS interface and then drives the
``highspy.Highs`` object itself: its options, callbacks, column bounds and run, so that progress
lines, deadlines and work limits are its own. Pyomo has no public API for the pieces that needs (the
HiGHS object, the column of a variable, loading a warm start, reading back a run that dtnplan
started), so they are taken here from its private attributes, and nowhere else. The attributes are
those of Pyomo :data:`SUPPORTED` (checked on every translation: another Pyomo that lacks them fails
with a :class:`PyomoInterfaceError` naming the version and what is missing, not deep in a solve);
``tests/planner/test_pyomo_highs.py`` exercises each.
"""

from __future__ import annotations

import highspy
import pyomo
from pyomo.common.timing import HierarchicalTimer
from pyomo.contrib.appsi.solvers.highs import Highs

from planner.errors import SolverError

#: the Pyomo versions whose private HiGHS attributes this module uses (pyproject: pyomo>=6.7,<7)
SUPPORTED = "6.7 - 6.11"
#: what this module reads of the interface
_ATTRIBUTES = ("_solver_model", "_pyomo_var_to_solver_var_map", "_pyomo_con_to_solver_con_map", "_warm_start",
               "_postsolve", "_sol")


class PyomoInterfaceError(SolverError):
    """The installed Pyomo's HiGHS interface lacks what dtnplan drives (names the version and attribute)."""


def translate(model) -> Highs:
    """Pyomo's HiGHS interface with ``model`` translated (no solution loaded automatically)."""
    opt = Highs()
    opt.config.load_solution = False
    opt.config.stream_solver = False
    opt.set_instance(model)
    missing = [a for a in _ATTRIBUTES if not hasattr(opt, a)]
    if missing:
        raise PyomoInterfaceError(f"Pyomo {pyomo.version.version}'s HiGHS interface has no {', '.join(missing)}; "
                                  f"dtnplan drives the interface of Pyomo {SUPPORTED}")
    return opt


def highs_of(opt: Highs) -> highspy.Highs:
    """The HiGHS object the interface translated the model into."""
    return opt._solver_model


def column_of(opt: Highs, var) -> int:
    """The HiGHS column of a Pyomo variable."""
    return opt._pyomo_var_to_solver_var_map[id(var)]


def row_of(opt: Highs, constraint) -> int:
    """The HiGHS row of a Pyomo constraint (one ConstraintData)."""
    return opt._pyomo_con_to_solver_con_map[constraint]


def add_constraints(opt: Highs, constraints) -> None:
    """Constraints added to the model after the translation, added to HiGHS too (public API)."""
    opt.add_constraints(list(constraints))


def load_warm_start(opt: Highs) -> None:
    """Hand the model's current variable values to HiGHS as a MIP start."""
    opt._warm_start()


def read_back(opt: Highs):
    """Pyomo's results object for a HiGHS run started outside Pyomo (termination condition, best
    objective and bound, a solution loader)."""
    return opt._postsolve(HierarchicalTimer())


def has_solution_values(opt: Highs) -> bool:
    """Whether the last run left a valid primal solution (Pyomo does not read an interrupted run's)."""
    return opt._sol is not None and opt._sol.value_valid
