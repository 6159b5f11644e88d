"""MILP solves of any scenario: the plain formulation and the default strategy side by side, in the
same run. By default the paper's Scenarios 0, 1 and 2 and dtnplan's own example scenarios
(scenarios/*.toml: three and four UAVs, two base stations, a no-fly zone, a mixed fleet, a 60-step
horizon, a real DEM), each over its own terrain (its ``[terrain]`` table; the built-in one by default),
or all over ``--terrain`` (a DEM file or a built-in terrain).

    python benchmarks/milp.py [--scenario NAME-OR-FILE ...] [--method plain] [--time-limit 120] [--threads 1]
                              [--deterministic] [--terrain builtin:headland] [--out DIR]

Methods: plain and strategy (the default pair); no-bound-cut, no-turn-cut, constructed-start and
no-probes are the strategy with one lever off (FormulationOptions.mission_bound_cut and turn_bound_cut,
StrategyOptions.bound_guided_start, StrategyOptions.assignment_probes), to measure it; fix-eta fixes eta
once it is proven (StrategyOptions.fix_proven_eta); no-reduction holds nothing for the incumbent in
the final solve (StrategyOptions.incumbent_reduction); short-starts seeks shorter starts for 0.15 of
the limit where the first is far above the bound (StrategyOptions.wide_gap_improve_share); paper-terrain
is the strategy over the paper's terrain formulation (one binary per triangle, every triangle at every
step; FormulationOptions.terrain_encoding and terrain_local_triangles).

Per scenario and method: binaries, continuous variables, constraints, build seconds, seconds to the
first checked plan, seconds to a 1 % gap, final incumbent, bound, gap, mission time, the checker's
verdict, the seconds from the start of the build to the end of the solve (``total_s``, the time
limit's promise covers it) and its share of the time limit, and the share each phase of the strategy
used (build, bound, starts, probes, final); then the ratios strategy / plain. One JSON line per
scenario and method follows, with the keys scenario, method, binaries, continuous, constraints,
build_s, first_feasible_s, gap_1pct_s, incumbent, bound, gap, mission_s, checker_ok, total_s,
limit_share, phases (null where there is no plan), and deterministic, work_s and plan_sha256 (the first 16
hex digits of the trajectory's Parquet bytes) for ``--deterministic``, in which the time limit counts
work seconds (planner.model.clock) and total_s stays wall seconds; gap_at_120s and gap_at_300s (the gap at 120 and 300 s of
a longer run) and corridors (the full model too large to build in the time limit, so the strategy
solved in corridors: planner.strategy.corridor; the sizes are then the best corridor's model). The
incumbent and bound over time are written to DIR/milp_trace.parquet and DIR/milp_trace.png. With
``--workers N`` the strategy hands its independent work (a long mission's corridor completions,
planner.strategy.workers) to a local Dask cluster of N processes; each row says how many (``workers``).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
import pyarrow as pa  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402

from flows.workers import plan_workers  # noqa: E402
from planner import (  # noqa: E402
    FormulationOptions,
    PlannerData,
    SolveOptions,
    StrategyOptions,
    build_model,
    extract_plan,
    load_scenario,
    verify_plan,
)
from planner.model.build import estimated_binaries  # noqa: E402
from planner.model.clock import deterministic_clock, now  # noqa: E402
from planner.scenario.terrain_setup import scenario_dem, scenario_terrain  # noqa: E402
from planner.strategy.corridor import applies as corridor_applies  # noqa: E402
from planner.strategy.phases import solve_with_strategy  # noqa: E402
from terrain.atomic import atomic_path  # noqa: E402

SCENARIOS = ("paper-s0", "paper-s1", "paper-s2", "three-uav", "four-uav", "two-bases", "no-fly", "mixed-fleet",
             "long-horizon", "ridge-valley", "geo-powerline")
#: plain and strategy run by default; the others switch one lever of the strategy off (--method)
METHODS = {"plain": StrategyOptions.plain(), "strategy": StrategyOptions(),
           "no-bound-cut": StrategyOptions(), "constructed-start": StrategyOptions(bound_guided_start=False),
           "no-probes": StrategyOptions(assignment_probes=False), "no-turn-cut": StrategyOptions(),
           "fix-eta": StrategyOptions(fix_proven_eta=True), "no-reduction": StrategyOptions(incumbent_reduction=False),
           "short-starts": StrategyOptions(wide_gap_improve_share=0.15), "paper-terrain": StrategyOptions()}
#: the plain method is the straightforward formulation: no mission-bound cut either
FORMULATIONS = {"plain": FormulationOptions(mission_bound_cut=False), "no-bound-cut": FormulationOptions(mission_bound_cut=False),
                "no-turn-cut": FormulationOptions(turn_bound_cut=False),
                "paper-terrain": FormulationOptions(terrain_encoding="one-hot", terrain_local_triangles=False)}
DEFAULT_METHODS = ("plain", "strategy")
KEYS = ("scenario", "method", "binaries", "continuous", "constraints", "build_s", "first_feasible_s", "gap_1pct_s",
        "incumbent", "bound", "gap", "mission_s", "checker_ok", "total_s", "limit_share", "phases", "deterministic",
        "work_s", "plan_sha256", "status", "found_by", "corridors", "gap_at_120s", "gap_at_300s", "workers")


def gap_time(trace, target=0.01):
    for t, inc, bnd in trace:
        if inc is not None and bnd is not None and abs(inc - bnd) / max(abs(inc), 1e-9) <= target:
            return t
    return None


def gap_at(trace, at_s: float) -> float | None:
    """The gap of the best plan and the best bound known by ``at_s`` seconds (None: no plan by then)."""
    incumbents = [inc for t, inc, _ in trace if t <= at_s and inc is not None]
    bounds = [bnd for t, _, bnd in trace if t <= at_s and bnd is not None]
    if not incumbents or not bounds:
        return None
    best = min(incumbents)
    return (best - max(bounds)) / max(abs(best), 1e-9)


def run(name, method, time_limit_s, threads, progress, directory, deterministic=False, terrain=None):
    scenario = load_scenario(name)
    grid, tin = scenario_terrain(scenario, *scenario_dem(scenario, directory, terrain))
    data = PlannerData(scenario, tin, options=FORMULATIONS.get(method, FormulationOptions()))
    wall_started = time.perf_counter()
    levers = METHODS[method]
    with deterministic_clock(deterministic) as clock:
        started = now()  # the time limit covers the build too (in deterministic mode: work seconds)
        # as plan_once: a model too large to build in the time limit is solved in corridors (built there)
        whole = not corridor_applies(data, time_limit_s, levers)
        built = build_model(data) if whole else None
        options = SolveOptions(time_limit_s=time_limit_s, mip_gap=scenario.solver.mip_gap,
                               threads=1 if deterministic else threads, seed=scenario.solver.seed, progress=progress,
                               deterministic=deterministic)
        strategy = solve_with_strategy(data, options, levers, built=built, started_at=started)
        built = strategy.built
        size = built.size() if built is not None else dict.fromkeys(("binaries", "continuous", "constraints"), 0)
        work_s = now() - started if deterministic else None
    total_s = time.perf_counter() - wall_started
    result = strategy.solve
    checker_ok = mission_s = plan_sha256 = None
    if result.has_plan:
        plan = extract_plan(built)
        checker_ok = bool(verify_plan(scenario, plan, tin=tin, grid=grid, r_con_m=data.r_con_m).empty)
        mission_s = plan.mission_s
        plan_sha256 = hashlib.sha256(plan.trajectory.to_parquet(index=False)).hexdigest()[:16]
    build_s = built.build_s if whole else 0.0  # in corridors the builds are the starts' (their phase)
    phases = {"build": build_s, **strategy.phases}
    row = {"scenario": scenario.name, "method": method, **size, "build_s": round(build_s, 3), "corridors": not whole,
           "first_feasible_s": result.first_plan_s, "gap_1pct_s": gap_time(result.trace) if result.has_plan else None,
           "gap_at_120s": gap_at(result.trace, 120.0) if result.has_plan else None,
           "gap_at_300s": gap_at(result.trace, 300.0) if result.has_plan else None,
           "incumbent": result.objective, "bound": result.bound, "gap": result.gap, "mission_s": mission_s,
           "checker_ok": checker_ok, "total_s": round(total_s, 2), "limit_share": round(total_s / time_limit_s, 3),
           "phases": {k: round(v / time_limit_s, 3) for k, v in phases.items()},
           "deterministic": deterministic and clock.broken is None, "work_s": None if work_s is None else round(work_s, 2),
           "plan_sha256": plan_sha256, "status": result.status, "found_by": strategy.found_by,
           "estimated_binaries": estimated_binaries(data), "n_steps": data.n, "vehicles": len(scenario.vehicles),
           "tasks": len(scenario.tasks), "calibration": clock.calibration() if deterministic else None,
           # without a plan, what that means (planner.strategy.no_plan)
           "proved_by": (result.finding or {}).get("proved_by"), "relax_first": (result.finding or {}).get("relax_first")}
    if result.status == "optimal" and row["gap_1pct_s"] is None:
        row["gap_1pct_s"] = result.solve_s
    trace = pd.DataFrame(result.trace, columns=["t_s", "incumbent", "bound"]).assign(scenario=scenario.name, method=method)
    return row, trace


def write_trace(traces: pd.DataFrame, out: Path, names: list[str]) -> None:
    """The trace table and one panel per scenario of ``names`` (empty where no method had a plan)."""
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / "milp_trace.parquet") as tmp:
        pq.write_table(pa.Table.from_pandas(traces, preserve_index=False), tmp)
    fig, axes = plt.subplots(1, len(names), figsize=(5 * len(names), 3.6), squeeze=False)
    for ax, name in zip(axes[0], names):
        for method, style in (("plain", "--"), ("strategy", "-")):
            t = traces[(traces.scenario == name) & (traces.method == method)]
            ax.step(t.t_s, t.incumbent, style, where="post", label=f"{method} incumbent")
            ax.step(t.t_s, t.bound, style, where="post", alpha=0.6, label=f"{method} bound")
        ax.set_title(name)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("objective J")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    with atomic_path(out / "milp_trace.png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", action="append", help="a scenario name or file (repeatable; default: all of SCENARIOS)")
    parser.add_argument("--method", choices=tuple(METHODS), action="append", help="run only this method")
    parser.add_argument("--time-limit", type=float, default=120.0, help="seconds per solve (default 120)")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--quiet", action="store_true", help="no progress lines while solving")
    parser.add_argument("--deterministic", action="store_true",
                        help="work limits, not wall seconds (planner.model.clock): the times shown are work seconds, "
                             "total_s stays wall seconds; work_s and the plan's sha256 are reported")
    parser.add_argument("--terrain", help="a DEM file or built-in terrain (builtin:headland) instead of each scenario's")
    parser.add_argument("--out", type=Path, default=Path("artifacts/benchmarks"))
    parser.add_argument("--workers", type=int, help="the strategy's independent work on a local Dask cluster of N "
                                                    "workers (planner.strategy.workers; default: in-process)")
    args = parser.parse_args()
    rows, traces = [], []
    with tempfile.TemporaryDirectory() as tmp, plan_workers(args.workers):
        for name in args.scenario or SCENARIOS:
            for method in args.method or DEFAULT_METHODS:
                print(f"{name} / {method}: solving (time limit {args.time_limit:g} s) ...", flush=True)
                row, trace = run(name, method, args.time_limit, args.threads, not args.quiet, tmp, args.deterministic,
                                 args.terrain)
                rows.append({**row, "workers": args.workers})
                traces.append(trace)
    write_trace(pd.concat(traces, ignore_index=True), args.out, list(dict.fromkeys(r["scenario"] for r in rows)))
    f = lambda v, spec: "-" if v is None else format(v, spec)  # noqa: E731
    print(f"\n{'scenario':13} {'method':8} {'bin':>6} {'cont':>6} {'cons':>6} {'build':>6} {'1st plan':>8} {'1% gap':>7} "
          f"{'incumbent':>9} {'bound':>8} {'gap %':>6} {'mission':>7} {'checker':>7} {'total':>6} {'limit':>6}  phases")
    for r in rows:
        phases = " ".join(f"{k} {100 * v:.0f}%" for k, v in r["phases"].items())
        print(f"{r['scenario']:13} {r['method']:8} {r['binaries']:6d} {r['continuous']:6d} {r['constraints']:6d} "
              f"{r['build_s']:6.2f} {f(r['first_feasible_s'], '8.1f')} {f(r['gap_1pct_s'], '7.1f')} "
              f"{f(r['incumbent'], '9.1f')} {f(r['bound'], '8.1f')} {f(None if r['gap'] is None else 100 * r['gap'], '6.1f')} "
              f"{f(r['mission_s'], '7.0f')} {'-' if r['checker_ok'] is None else ('ok' if r['checker_ok'] else 'FAIL'):>7} "
              f"{r['total_s']:6.1f} {100 * r['limit_share']:5.0f}%  {phases}")
    for r in rows:
        if r["work_s"] is not None:
            print(f"deterministic {r['scenario']} / {r['method']}: work {r['work_s']:.1f} s, wall {r['total_s']:.1f} s "
                  f"({r['total_s'] / max(r['work_s'], 1e-9):.2f} wall s per work s), plan {r['plan_sha256']}"
                  f"{'' if r['deterministic'] else ' (left deterministic mode: safety limit)'}")
    by = {(r["scenario"], r["method"]): r for r in rows}
    for name in dict.fromkeys(r["scenario"] for r in rows):
        a, b = by.get((name, "plain")), by.get((name, "strategy"))
        if a and b:
            first = ("plain found none" if a["first_feasible_s"] is None else
                     f"{a['first_feasible_s'] / b['first_feasible_s']:.1f}x faster" if b["first_feasible_s"] else "-")
            gaps = "-" if a["gap"] is None or b["gap"] is None else f"{b['gap'] / a['gap']:.2f}"
            print(f"ratio {name}: first plan {first}; final gap strategy/plain {gaps}")
    for r in rows:
        print(json.dumps({k: r[k] for k in KEYS}))
    print(f"trace: {args.out / 'milp_trace.parquet'}, {args.out / 'milp_trace.png'}")


if __name__ == "__main__":
    main()
