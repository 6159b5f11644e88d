"""The TIN's triangle budget a scenario needs: every start, waypoint and landing must clear the
conservative TIN by d_TIN (24) (planner.scenario.clearance), and the TIN lies the closer to the ground the more
triangles it has, at the MILP's cost of ceil(log2 T) binaries and about 1.5 T continuous variables per
vehicle and step (planner.model.terrain_sets).

``tin.max_triangles = "auto"`` takes the smallest budget of :data:`TIN_BUDGETS` whose TIN every such
point clears with AUTO_ROOM_M to spare (else the smallest that every point clears at all); where none
clears (a large or rugged box, a line flown low above the ground), it halves
the error target from the last budget's error, with no budget, until every point clears (a TIN of
about as many triangles as the relief needs, however large the box), at most down to
``tin.max_error_m`` and AUTO_MAX_TRIANGLES. With ``tin.max_above_m`` it goes on until the TIN also
lies at most that far above the DEM in its focus (``tin.focus_m``, planner.scenario.tin_focus). A fixed budget whose TIN fails the check is refused with
the smallest budget that would do (or with the check's reason alone where none would).
"""

from __future__ import annotations

from typing import Callable

from planner.model.data import PlannerData
from planner.scenario.clearance import check_clearance
from planner.scenario.schema import Scenario, ScenarioError
from planner.strategy.margins import LP_CUBE_MARGIN_M, LP_TERRAIN_MARGIN_M
from terrain.tin import Tin

#: the budgets "auto" tries, in order (the binaries grow with them; 256 triangles x 2 UAVs x 32 steps
#: are 16 384 terrain binaries)
TIN_BUDGETS = (32, 48, 64, 96, 128, 192, 256)
#: "auto" beyond the ladder builds no TIN of more triangles than this (the model's continuous variables
#: grow with it: about 1.5 per triangle, vehicle and step that the position bounds meet)
AUTO_MAX_TRIANGLES = 20_000
#: how far "auto" wants every point above the clearance it needs, on the ladder [m]: the trajectory
#: LP's own margins inside the cube and above TIN + d_TIN (planner.strategy.margins), so that the
#: constructed plans can visit it. A generated waypoint that cleared the 96-triangle TIN by 0.0 m (at
#: one corner of its cube) made every timing of four-018 infeasible; where no budget of the ladder
#: gives this room, the first that clears at all is kept
AUTO_ROOM_M = LP_CUBE_MARGIN_M + LP_TERRAIN_MARGIN_M


def clearance_problem(scenario: Scenario, tin: Tin, room_m: float = 0.0) -> ScenarioError | None:
    """The clearance check's error for this TIN, or None where every point clears it (by ``room_m``
    more)."""
    try:
        check_clearance(PlannerData(scenario, tin), room_m)
    except ScenarioError as exc:
        return exc
    return None


def scenario_tin(scenario: Scenario, build: Callable[..., Tin]) -> Tin:
    """The scenario's TIN, ``build(budget)`` making one of ``budget`` triangles at most (its error
    target the scenario's), ``build(None, max_error_m)`` one that stops at that error: the scenario's
    own budget, or for "auto" the smallest of TIN_BUDGETS that clears, else the first of the halved
    error targets that clears (module docstring). A TIN that fails the clearance check is returned as
    it is (the model build refuses it with the check's reason), unless a larger budget clears: then
    ScenarioError names that budget."""
    wanted = scenario.tin.max_triangles
    if wanted == "auto":
        tin, cleared = None, None  # cleared: the first of the ladder that clears, without AUTO_ROOM_M
        for budget in TIN_BUDGETS:
            tin = build(budget)
            if tin.stop_reason != "max_triangles":
                return tin  # more triangles would not change it
            if not _close_enough(scenario, tin):
                continue
            if clearance_problem(scenario, tin, AUTO_ROOM_M) is None:
                return tin
            if cleared is None and clearance_problem(scenario, tin) is None:
                cleared = tin
        return cleared or _halving(scenario, build, tin)
    tin = build(wanted)
    problem = clearance_problem(scenario, tin)
    if problem is None or tin.stop_reason != "max_triangles":
        return tin
    for budget in (b for b in TIN_BUDGETS if b > wanted):
        larger = build(budget)
        if clearance_problem(scenario, larger) is None:
            raise ScenarioError(f"{problem.message}. A TIN of {larger.n_triangles} triangles (lift up to "
                                f"{larger.max_lift_m:.0f} m) clears every point: set tin.max_triangles = {budget}, "
                                f"or \"auto\"", field=problem.field, value=problem.value)
        if larger.stop_reason != "max_triangles":
            break
    return tin


def _close_enough(scenario: Scenario, tin: Tin) -> bool:
    """Whether the TIN lies within ``tin.max_above_m`` of the DEM in its focus (always, without the option)."""
    limit = scenario.tin.max_above_m
    return limit is None or tin.summary()["max_above_focus_m"] <= limit


def _halving(scenario: Scenario, build: Callable[..., Tin], tin: Tin) -> Tin:
    """"auto" past the ladder: the error target halved from ``tin``'s error, with no budget, until
    every point clears and the TIN is close enough (:func:`_close_enough`), at most down to
    ``tin.max_error_m`` and AUTO_MAX_TRIANGLES."""
    error_m = tin.max_error_m / 2
    while error_m >= scenario.tin.max_error_m and tin.n_triangles < AUTO_MAX_TRIANGLES:
        tin = build(None, error_m)
        if clearance_problem(scenario, tin) is None and _close_enough(scenario, tin):
            break
        error_m /= 2
    return tin
