"""The solve strategy's options: each lever named, to switch off and measure
(planner.strategy.phases runs them)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class StrategyOptions:
    """bound_guided_start : plans built on the mission bound's routes (planner.strategy.bound_guided):
        each route timed with its least steps per leg, positions and acceleration cost from the
        trajectory LP, the data's way home from planner.strategy.link_search; tried first, least mission first
    bound_guided_time_s : time for building those plans
    bound_guided_first_s : of which first, before the simulated plans where it has none
    constructed_start : simulated plans (planner.strategy.construct), their positions fixed and HiGHS
        completing the binaries and flows; the first that completes is the MIP start
    constructed_time_s : time for simulating them
    compress_constructed : shorten a constructed plan step by step with the trajectory LP
        (planner.strategy.compress) before it is completed
    compress_time_s : time for shortening each constructed plan
    candidates : how many plans of each kind to try, best first
    completion_time_limit_s : time for each completion solve
    final_share : the share of the time limit kept for the final solve of the full model: the
        starts, completions and probes stop when only that is left
    no_probing_above_triangles : the final solve switches HiGHS's presolve probing off (presolve_rule_off
        2^15) over a TIN of more triangles: it probes every terrain binary (vehicles x steps x triangles)
        and notices its time limit late (docs/results.md, 2026-12-16)
    improve_share, improve_above_bound_steps : after the first completed start, shorter plans are
        still built and completed until this share of the time limit, unless the start's mission is
        within ``improve_above_bound_steps`` of the mission bound
    assignment_probes : after the start, prove "no plan lands by step E" for E from the mission bound
        up, one task assignment at a time (planner.strategy.probes); each proof raises the model's
        bound on eta, a probe that finds a plan gives a shorter mission
    terrain_free_probes : each assignment probe is tried first on the model without the terrain rows (a
        relaxation: its infeasibility proves the probe's); a plan found there is re-planned over the
        terrain by the trajectory LP and completed by HiGHS, or else probed again with the rows of the
        steps where it went below the TIN (planner.strategy.probes, planner.strategy.lazy_terrain)
    probes_until_final : the probes may use all the time before the final solve's share
        (``final_share``), and the first probe at each E may take all of it: on the generated
        families the final solve's HiGHS run found none of the 56 final plans (its root gives little
        more than the mission bound there), while the probe at the bound needs 20-60 s (four-010:
        a plan at the bound after 49.9 s, 6.1 % -> 1.0 %); the other assignments at each E share
        half of what is left, at most ``assignment_probes_budget_s``, as before. Off:
        ``first_probe_time_s``, ``assignment_probes_budget_s`` and half of what is left for all,
        as before 2026-12-25 (docs/results.md: the families' figures with it)
    proofs_on_session : the probes other than the first at each E (proofs, one assignment at a
        time) run on the strategy's one HiGHS translation of the model (planner.model.highs.
        HighsSession; holds, the terrain rows left out and eta's cost set for each run), not on a
        translation of their own (3.3 work s each on a four-UAV model); the first at each E, which
        finds the plans at the bound, is translated anew (HiGHS presolves its fixed columns away and
        found plans there sooner: four-010, paper-s2). docs/results.md: the families with it and without
    assignment_probe_time_s : time for each assignment probe
    first_probe_time_s : time for the first probe at each E (the least mission's assignment: where a
        plan at E exists it is most likely there; terrain-free, its plan lifted and completed)
    assignment_probes_budget_s : time for all of them
    wide_gap_steps, wide_gap_probe_share : where the best start's mission is at least
        ``wide_gap_steps`` above the model's bound on eta, the first probe at each E (the least
        mission's assignment, for a plan there) gets up to this share of the time limit, within
        what is left before the final solve's share (docs/results.md, 2026-12-17; at each E, not the
        lowest only, since 2026-12-24)
    wide_gap_improve_share : where the first completed start is that far above the bound, shorter
        starts are sought only until this share of the time limit (None: ``improve_share``), to give
        the probe at the bound more time. Off: it helps some scenarios and costs others a longer
        mission (benchmarks/milp.py --method short-starts; docs/results.md, 2026-12-17)
    fix_proven_eta : once the start's eta equals the bound on eta, solve with eta fixed (the model's
        bound then covers the acceleration cost only; gamma (eta + 1) bounds the longer missions).
        Off: it slowed two of the paper's three scenarios (benchmarks/milp.py --method fix-eta)
    incumbent_reduction : the final solve holds fixed what no plan cheaper than the incumbent can use
        (planner.strategy.reduction): eta's upper bound, the assignments and visit windows of the
        missions short enough
    mission_probes : after the start, solve the model with the horizon N = eta - 1 for feasibility: a
        plan found there is a shorter mission (completed as the new start), a proof of infeasibility
        makes eta optimal; then the full model is solved with eta fixed (acceleration cost only left)
    probe_time_limit_s : time for each probe; the horizon-cut probe is off: it found neither a plan
        nor a proof in its time on the paper's scenarios
    search_on_without_plan : where no start has completed after the simulated plans, the bound-guided
        search goes on, past the least mission + 3 steps up to the horizon, until only the final
        solve's share is left (t_delay may force relays that take many steps more than the bound)
    no_plan_share : where no start completed, the share of what is left when the final solve begins
        that is kept (at least 15 s, within half of it) to find out what "no plan" would mean (planner.strategy.no_plan: relaxations
        left out one at a time, for a proof of infeasibility or the group to relax first); used only
        where the final solve finds no plan either
    corridors, corridor_build_share : where the full model is too large to build in the time limit
        (its terrain and data-flow groups alone would take more than this share of it at the build
        rate), each start is completed, and the best improved, in a model narrowed to a corridor
        around its positions (planner.strategy.corridor); the bound stays the whole problem's

    What each option was measured to do is in docs/results.md, with dates.
    """

    bound_guided_start: bool = True
    bound_guided_time_s: float = 15.0
    bound_guided_first_s: float = 6.0
    constructed_start: bool = True
    constructed_time_s: float = 20.0
    compress_constructed: bool = True
    compress_time_s: float = 5.0
    candidates: int = 4
    completion_time_limit_s: float = 15.0
    final_share: float = 0.2
    no_probing_above_triangles: int = 64
    improve_share: float = 0.35
    improve_above_bound_steps: int = 1
    assignment_probes: bool = True
    terrain_free_probes: bool = True
    probes_until_final: bool = True
    proofs_on_session: bool = True
    assignment_probe_time_s: float = 5.0
    first_probe_time_s: float = 15.0
    assignment_probes_budget_s: float = 40.0
    wide_gap_steps: int = 2
    wide_gap_probe_share: float = 0.5
    wide_gap_improve_share: float | None = None
    fix_proven_eta: bool = False
    incumbent_reduction: bool = True
    mission_probes: bool = False
    probe_time_limit_s: float = 30.0
    search_on_without_plan: bool = True
    no_plan_share: float = 0.25
    corridors: bool = True
    corridor_build_share: float = 0.15

    @classmethod
    def plain(cls) -> "StrategyOptions":
        return cls(bound_guided_start=False, constructed_start=False, compress_constructed=False,
                   assignment_probes=False, fix_proven_eta=False, incumbent_reduction=False, mission_probes=False,
                   no_plan_share=0.0, corridors=False)
