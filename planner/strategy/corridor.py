"""Long missions in a corridor: route first, then time and link the whole mission with the MILP
restricted to a corridor around a start's positions (issue 30).

The paper's model grows with the TIN's triangles per vehicle and step (17)-(24) and with N x t_delay
messages (46)-(56): the 12 km example (3 UAVs, N = 120, 2 778 triangles) has 1.26 million continuous
variables and 764 000 constraints; Pyomo builds it in 45 s and translates it into HiGHS in about
100 s, which no 120 s limit holds. Where the full model is that large (:func:`applies`), the
starts are built from the data alone (the mission bound's routes, the trajectory LP, the data's way
home), and each is completed by HiGHS in a model whose position bounds are a corridor around the
start's own positions (:func:`corridor_around`): at step i the box spanned by the start's positions at
steps i - k .. i + k, widened by ``corridor_m`` (PlannerData.corridor_m). A corridor only narrows the
bounds, so each of its plans is a plan of the whole model, and the independent checker sees the
scenario, not the corridor. The best completed start is then improved for what is left of the time
limit by HiGHS on its corridor's model: a neighbourhood of the start, where it may fly other
positions, turn less, and land up to k steps earlier.

The bound is the whole problem's, never HiGHS's bound on the corridor (that one holds for the
corridor's plans only): gamma times the mission bound (planner.bounds.mission) raised by the turns'
bound (planner.bounds.turns), both over every plan of the scenario (planner.strategy.final.objective_floor).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from planner.model.build import build_model
from planner.model.clock import BUILT_COMPONENTS_PER_S, translation_work_s
from planner.model.constraints.dataflow import message_windows
from planner.model.data import PlannerData
from planner.model.highs import FEASIBLE, NO_PLAN, SolveResult, relative_gap

#: the corridor's half-width [m] around the start's positions (each axis)
CORRIDOR_M = 50.0
#: the corridor at step i spans the start's positions at steps i - k .. i + k (k steps of retiming)
CORRIDOR_STEPS = 1


def growing_components(data: PlannerData) -> int:
    """Variables and constraints of the groups that grow with the TIN and with N x t_delay: the
    terrain's weights and vertex rows (17)-(24) (per vehicle, step and triangle or vertex of its set)
    and the data flow's rates and stores with their rows (46)-(56). Counted from the index sets, before
    anything is built."""
    terrain = sum(len(t.triangles) + 2 * len(t.vertices) for t in data.terrain_sets.values())
    flows = 0
    if data.scenario.communication is not None:
        store, rate = message_windows(data)
        flows = 2 * (len(store) + len(rate))
    return terrain + flows


def applies(data: PlannerData, time_limit_s: float, strategy) -> bool:
    """Whether ``strategy`` (StrategyOptions) solves ``data`` in corridors: its ``corridors`` on, and
    the full model too large to build within its ``corridor_build_share`` of the time limit."""
    return strategy.corridors and \
        growing_components(data) / BUILT_COMPONENTS_PER_S > strategy.corridor_build_share * time_limit_s


def corridor_around(positions_m: np.ndarray, steps: int = CORRIDOR_STEPS,
                    half_width_m: float = CORRIDOR_M) -> np.ndarray:
    """(vehicles, N + 1, 3, 2) lower and upper limits [m]: at step i the box of the positions at steps
    i - ``steps`` .. i + ``steps`` (within the horizon), ``half_width_m`` wider on each side."""
    n = positions_m.shape[1]
    lo, hi = positions_m.copy(), positions_m.copy()
    for k in range(1, steps + 1):
        lo[:, k:] = np.minimum(lo[:, k:], positions_m[:, :-k])
        hi[:, k:] = np.maximum(hi[:, k:], positions_m[:, :-k])
        lo[:, : n - k] = np.minimum(lo[:, : n - k], positions_m[:, k:])
        hi[:, : n - k] = np.maximum(hi[:, : n - k], positions_m[:, k:])
    return np.stack([lo - half_width_m, hi + half_width_m], axis=-1)


def corridor_data(data: PlannerData, positions_m: np.ndarray, steps: int = CORRIDOR_STEPS,
                  half_width_m: float = CORRIDOR_M) -> PlannerData:
    """``data`` with its position bounds narrowed to the corridor around ``positions_m``. It shares
    ``data.derived`` (the bounds' and routes' memos depend on the scenario and TIN, not on position
    bounds), and its model has no turns' cut: that cut only helps HiGHS's bound, and the corridor's
    bound is not the one reported (:func:`as_whole_problem`); over the 12 km example its search took
    13.6 s of a corridor's 25 s build. It prunes by its bounds (FormulationOptions.prune_by_bounds):
    the vehicle pairs a corridor keeps apart need no collision rows, and the links it puts out of
    reach no rows of (57)."""
    return PlannerData(data.scenario, data.tin, r_con_m=data.r_con_m, link_shadows=data.link_shadows,
                       options=replace(data.options, turn_bound_cut=False, prune_by_bounds=True), derived=data.derived,
                       corridor_m=corridor_around(positions_m, steps, half_width_m))


#: a corridor model's translation into HiGHS [s] per the work clock's rate, times this (measured on
#: jacksboro-line's corridor: 10.6 wall s for 4.8 work s), with about this many nonzeros per row
TRANSLATION_WALL_FACTOR = 2.5
NONZEROS_PER_ROW = 4


def translation_s(size: dict) -> float:
    """Seconds a corridor model of ``size`` (BuiltModel.size()) is expected to take to translate into
    HiGHS: that translation cannot be stopped, so a completion starts only where it fits."""
    columns = size["binaries"] + size["continuous"]
    return TRANSLATION_WALL_FACTOR * translation_work_s(NONZEROS_PER_ROW * size["constraints"], columns)


def build_corridor(data: PlannerData, candidate):
    """The model (BuiltModel) of the corridor around ``candidate``'s positions."""
    return build_model(corridor_data(data, candidate.positions))


def as_whole_problem(result: SolveResult, floor: float, mip_gap: float) -> SolveResult:
    """A corridor solve's result with the whole problem's bound ``floor`` in place of HiGHS's (valid
    for the corridor's plans only), in the result and at every point of its trace (the floor is
    known since the bound phase, before any plan); optimal only within ``mip_gap`` of it."""
    result.trace = [(t, inc, floor) for t, inc, _ in result.trace]  # known since the bound phase
    if not result.has_plan:
        return result
    gap = relative_gap(result.objective, floor)
    status = result.status if gap is not None and gap <= mip_gap else FEASIBLE
    return replace(result, bound=floor, gap=gap, status=status)


def no_corridor_plan(tried: int, solve_s: float) -> SolveResult:
    """No start completed: undecided, and why the whole model was not tried."""
    return SolveResult(NO_PLAN, None, None, None, solve_s, None, [],
                       f"no plan: {tried} start(s) tried, none completed in its corridor; the whole model is too "
                       "large to build within the time limit, so feasibility is undecided")


