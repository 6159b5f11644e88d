"""The MILP planner of Section 3 in [GJ]: scenarios, constraint groups, solve, plan tables, checker.

A plain library: it knows nothing of Prefect. Its subjects, one package each: ``scenario/`` (input
and checks), ``model/`` (the MILP and its HiGHS session), ``bounds/`` (relaxations), ``strategy/``
(how plans are found within the time limit), ``loop/`` (the radio loop's policy), ``reporting/``
(tables, figures, manifest, exports); ``verify`` is the independent checker, ``planning`` one
build-and-solve. This module lists the public API.

>>> from planner import load_scenario, plan_once
>>> result = plan_once(load_scenario("paper-s0"), tin)  # doctest: +SKIP
"""

from planner.errors import DtnplanError, ExportError, SolverError
from planner.model.build import BuiltModel, build_model, model_size
from planner.model.data import FormulationOptions, PlannerData
from planner.model.highs import SolveOptions, SolveResult, solve_model, write_mps
from planner.model.solution import Plan, extract_plan
from planner.planning import PlanResult, plan_once
from planner.scenario.files import load_scenario
from planner.scenario.schema import Scenario, ScenarioError, parse_scenario
from planner.strategy.options import StrategyOptions
from planner.verify import verify_plan

__all__ = ["BuiltModel", "DtnplanError", "ExportError", "FormulationOptions", "Plan", "PlannerData", "PlanResult",
           "Scenario", "ScenarioError", "SolveOptions", "SolveResult", "SolverError", "StrategyOptions", "build_model",
           "extract_plan", "load_scenario", "model_size", "parse_scenario", "plan_once", "solve_model", "verify_plan",
           "write_mps"]
