"""How the MILP gets plans within its time limit, one module per job (each lever a named option of
``planner.strategy.options.StrategyOptions``):

budget (one time budget, progress lines) · routing (assignments, least mission first) · timing
(visit steps, reference tracks, reading a plan's timing back) · trajectory (the LP for positions) ·
relays (the data's way home for n UAVs and several bases) · bound_guided (plans on the mission
bound's routes) · construct (the step simulation, a fallback) · compress (shorter plans) · repair
(a plan for a tighter R_con) · probes (proofs that raise the bound on eta) · completion (HiGHS
completes a candidate's positions) · polish, smoothing (a plan's acceleration cost lowered) ·
reduction (what no plan cheaper than the incumbent uses) · final (the final solve, its result
settled) · options, solve (the levers, the strategy's phases in order) · retime (later iterations of
the R_con loop) · geometry, margins, candidate (what the others share) · ferry (stored data) ·
pair_relays (two UAVs relaying for each other) · link_search (the data's links for a timed plan).
"""
