"""Solve strategies that make the paper's scenarios solvable with HiGHS (issue: feasible starts,
tightening, objective phases). Each lever is a named option; see ``planner.strategy.solve``."""
