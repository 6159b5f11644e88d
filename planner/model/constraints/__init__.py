"""Constraint groups of the MILP, one module each; ``planner.model.build`` calls them in a listed order.

Component names are ``<group>__<name>`` with indices ``[vehicle, step, ...]``, so that solutions and
infeasibility reports map back to the group of equations (see :func:`group_of`).
"""


def group_of(component_name: str) -> str:
    """The constraint group of a component (``"terrain__clearance[0,5]"`` -> ``"terrain"``)."""
    return component_name.split("__", 1)[0]
