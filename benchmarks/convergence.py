"""Does the radio loop converge, run after run and whatever its first plan? The real flow
(flows.plan_flow), repeated on each scenario in a fresh artefacts folder (no cache), as a user runs
`dtnplan run`.

    python benchmarks/convergence.py [--scenario paper-s1 --scenario paper-s2] [--runs 5] [--time-limit 120]
                                     [--max-iterations 6] [--max-allowed 3] [--vary start|time-limit|seed|none]
    python benchmarks/convergence.py --family small --seeds 20 [--first-seed 0] --max-allowed 4 --runs 1

A default run counts work (reproducible), so repeating it repeats its first plan. ``--vary start``
(the default) gives run k of a scenario the k-th of :data:`START_VARIANTS` (levers of the solve
strategy switched off: plans that start from other routes or from HiGHS alone), so each loop starts
from another first plan; ``--vary time-limit`` gives the runs of a scenario time limits spread from half to one and a
half times ``--time-limit`` (0.5, 0.75, 1, 1.25, 1.5 for five runs), so each starts the loop from
the first plan that budget found; ``--vary seed`` gives run k HiGHS's random seed k
(``solver.seed``; on the paper's scenarios the starts find the same first plan whatever the seed);
``--vary none`` repeats the scenario as written. ``--family``
runs the loop once on each scenario of a generated family (planner.scenario.generator; the seeds
``--first-seed`` on), over the built-in terrain and sample:jacksboro as the family draws them.

Per run: status, iterations, the first plan's objective, the mission of each iteration, the links
it tightened (R_con rule) and those it found in a base station's shadow, the last iteration's
violated data-carrying links, and what the loop's stop says kept failing. The summary per scenario
(and per family): runs converged, within ``--max-allowed`` iterations, the final missions. Exit
status 1 when any run did not converge within ``--max-allowed`` iterations: a guard to run before
every change of the strategy or the loop.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def seeded_file(name: str, seed: int, directory: Path) -> Path:
    """Scenario ``name`` with HiGHS's random seed ``seed``, as a file (its terrain and name kept)."""
    from planner import load_scenario

    data = load_scenario(name).model_dump(mode="json")
    data["solver"]["seed"] = seed
    path = directory / f"{data['name']}-seed{seed}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def one_run(scenario: str, label: str, run_id: str, time_limit_s: float, max_iterations: int,
            strategy: dict | None = None) -> dict:
    from flows.plan_flow import plan_flow

    result = plan_flow(scenario=scenario, max_iterations=max_iterations, time_limit_s=time_limit_s, run_id=run_id,
                       strategy=strategy or None)
    m = json.loads((Path(result["run_dir"]) / "manifest.json").read_text())
    its = m["iterations"]
    return {"scenario": label, "run": run_id, "status": m["status"], "iterations": len(its),
            "first_objective": its[0].get("objective") if its else None,
            "missions_s": [it.get("mission_s") for it in its], "gaps": [it.get("gap") for it in its],
            "rcon_changes": [it.get("n_rcon_changes") for it in its],
            "shadow_links": [it.get("n_shadow_links", 0) for it in its],
            "last_violated": its[-1].get("n_violated_links") if its else None,
            "time_limit_s": time_limit_s, "strategy": strategy or {}, "kept_failing": m.get("kept_failing")}


#: the strategy's levers switched off for run k of a scenario (``--vary start``), cyclically. Each gives
#: a first plan on the paper's scenarios; without the simulated starts (constructed_start False)
#: paper-s1 gets no plan in 120 s, so no variant drops them (2026-12-22)
START_VARIANTS: tuple[dict, ...] = (
    {},                                                                    # the default strategy
    {"bound_guided_start": False, "compress_constructed": False},          # simulated starts, not shortened
    {"bound_guided_start": False, "candidates": 1},                        # the first simulated start alone
    {"compress_constructed": False, "candidates": 1},                      # fewer, unshortened starts
    {"assignment_probes": False, "improve_share": 0.0},                    # the first completed start kept
)


def time_limits(base_s: float, runs: int, vary: str) -> list[float]:
    """Each run's time limit [s]: spread over [0.5, 1.5] x ``base_s`` with ``vary`` time-limit."""
    if vary != "time-limit" or runs == 1:
        return [base_s] * runs
    return [round(base_s * (0.5 + k / (runs - 1)), 1) for k in range(runs)]


def runs_wanted(args, directory: Path) -> list[tuple[str, str, float]]:
    """(scenario file or name, label, time limit [s]) of every run."""
    if args.family:
        from planner.scenario.generator import GenerationError, generate

        out = []
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            try:
                made = generate(args.family, seed, directory / args.family, dem_directory=directory / "dem")
            except GenerationError as exc:
                print(f"seed {seed}: {exc}", flush=True)
                continue
            out += [(str(made.path), made.name, t) for t in time_limits(args.time_limit, args.runs, args.vary)]
        return out
    out = []
    for name in args.scenario or ("paper-s1", "paper-s2"):
        for k, t in enumerate(time_limits(args.time_limit, args.runs, args.vary)):
            out.append((str(seeded_file(name, k, directory)) if args.vary == "seed" else name, name, t))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", action="append")
    parser.add_argument("--family")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--vary", choices=("start", "time-limit", "seed", "none"), default="start")
    parser.add_argument("--time-limit", type=float, default=120.0)
    parser.add_argument("--max-iterations", type=int, default=6)
    parser.add_argument("--max-allowed", type=int, default=3)
    args = parser.parse_args()
    rows = []
    runs_of: dict = defaultdict(int)  # runs so far per scenario
    with tempfile.TemporaryDirectory() as files:
        for k, (scenario, label, limit_s) in enumerate(runs_wanted(args, Path(files))):
            with tempfile.TemporaryDirectory() as tmp:
                os.environ["DTNPLAN_ARTIFACTS"] = tmp
                variant = START_VARIANTS[runs_of[label] % len(START_VARIANTS)] if args.vary == "start" else {}
                runs_of[label] += 1
                row = one_run(scenario, label, f"{label}-{k}", limit_s, args.max_iterations, variant)
            rows.append(row)
            print(json.dumps(row), flush=True)
    failed = 0
    print()
    for name in dict.fromkeys(r["scenario"] for r in rows):
        mine = [r for r in rows if r["scenario"] == name]
        ok = [r for r in mine if r["status"] == "converged" and r["iterations"] <= args.max_allowed]
        failed += len(mine) - len(ok)
        print(f"{name}: converged within {args.max_allowed} iterations in {len(ok)} of {len(mine)} runs; iterations "
              f"{[r['iterations'] for r in mine]}; first objectives {[r['first_objective'] for r in mine]}; final "
              f"missions {[r['missions_s'][-1] if r['missions_s'] else None for r in mine]} s; statuses "
              f"{[r['status'] for r in mine]}")
    ok = sum(r["status"] == "converged" and r["iterations"] <= args.max_allowed for r in rows)
    planned = [r for r in rows if r["first_objective"] is not None]  # a first plan, whatever became of the loop
    print(f"all: {ok} of {len(rows)} runs converged within {args.max_allowed} iterations"
          + (f" ({ok} of {len(planned)} with a first plan)" if len(planned) != len(rows) else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
